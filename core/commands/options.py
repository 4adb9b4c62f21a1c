"""Command-line options shared by the commands that build a dance (keyposes, run, sweep)."""

from __future__ import annotations

import argparse
from pathlib import Path

from dancebench.common.errors import DanceBenchError
from dancebench.run.choices import DANCES, RETARGET_METHODS


def add_dance_options(parser: argparse.ArgumentParser, *, mocap: bool = True) -> None:
    """``--mocap``, the meter options, ``--rig``, ``--fps``, ``--seed``, ``--variability`` and
    ``--dance``, ``--retarget``, ``--balance`` and ``--repair-collisions``."""
    if mocap:
        parser.add_argument(
            "--mocap", metavar="PATH",
            help="BVH clip (default: the bundled cmu_60_05_salsa_lead.bvh)",
        )  # fmt: skip
    meter = parser.add_argument_group("meter (default: estimated from the movement)")
    source = meter.add_mutually_exclusive_group()
    source.add_argument(
        "--beats", metavar="FILE", help="beat annotations: one 'time [bar position]' a line"
    )
    source.add_argument("--bpm", type=float, help="tempo [beats/min] of a regular beat grid")
    source.add_argument("--audio", metavar="FILE", help="the music (WAV, FLAC, OGG, MP3): beats "
                        "tracked with librosa, bars placed by the motion's accents")  # fmt: skip
    source.add_argument(
        "--meter-from", metavar="CLIP", dest="meter_from",
        help="estimate the meter from the motion of another clip of the same recording (a "
        "partner's, captured together: same time origin) and dance this clip to it",
    )  # fmt: skip
    meter.add_argument(
        "--bpm-range", metavar="LO-HI", dest="bpm_range",
        help="admissible tempi [beats/min] of the meter estimated from the motion, for a "
        "style you know, e.g. 150-220 for salsa (default 40-240)",
    )  # fmt: skip
    meter.add_argument(
        "--offset", type=float, metavar="S", help="time of a downbeat [s], with --bpm (default 0)"
    )
    meter.add_argument(
        "--audio-offset", type=float, metavar="S", dest="audio_offset",
        help="where the clip starts in the --audio song [s] (default 0)",
    )  # fmt: skip
    meter.add_argument(
        "--beats-per-bar", type=int, default=2, metavar="N", help="beats in a bar (default 2)"
    )
    parser.add_argument(
        "--rig", metavar="NAME|FILE.toml",
        help="rig map of the clip's skeleton: a bundled one (see 'dancebench rig FILE'), "
        "'auto' for the automatic mapper, or your own map file (default: the map that "
        "explains the skeleton best)",
    )  # fmt: skip
    parser.add_argument("--fps", type=float, help="frame rate [1/s] overriding the file's")
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the key-pose synthesis (default 0)"
    )
    parser.add_argument(
        "--variability", type=float, default=1.0,
        help="TGA sphere radius in RMS spreads (default 1)",
    )  # fmt: skip
    parser.add_argument(
        "--dance", choices=DANCES, default=DANCES[0],
        help="refined: the dance NAO really performs, with its feet (it shifts its weight "
        "and steps at the beat like the dancer, balanced by the ZMP, collision-free); "
        "standing: the refined dance with both feet planted; paper: the seed paper's "
        "retargeting as printed (clamped, no refinement) (default refined)",
    )  # fmt: skip
    add_robot_option(parser)
    parser.add_argument(
        "--retarget", choices=RETARGET_METHODS, default="analytic",
        help="joint angles retargeted from the key-poses: the paper's analytic extraction "
        "(eqs. 6-15) or the similarity-optimised ones; --dance paper plays them, --dance "
        "refined starts from them (default analytic)",
    )  # fmt: skip
    parser.add_argument(
        "--balance", action="store_true",
        help="with --dance paper: balance-safe key-poses (both soles flat on the floor, CoM "
        "and ZMP inside the support polygon at the key-poses), then self-collisions repaired "
        "(arms)",
    )  # fmt: skip
    parser.add_argument(
        "--repair-collisions", action="store_true",
        help="with --dance paper: move self-colliding key-poses (and transitions) to the "
        "nearest collision-free ones (implied by --balance)",
    )  # fmt: skip


def writable_folder(option: str, path: str | Path) -> Path:
    """``path`` as a results folder: an existing folder, or one that can be made, and not a
    place dancebench never writes into (checked before any work, so a bad ``--out`` costs
    nothing). Whether what is there may be replaced is the writer's check
    (:func:`dancebench.common.atomic.reserved_folder`)."""
    from dancebench.common.ownership import refuse_protected

    path = _non_empty(option, path)
    refuse_protected(path, option)  # a symlink is followed (and written through)
    if path.exists() and not path.is_dir():
        raise DanceBenchError(f"{option}: {path} is a file, not a folder")
    _check_creatable(option, path)
    return path


def writable_file(option: str, path: str | Path, overwrite: bool = False) -> Path:
    """``path`` as an output file: not a folder, in a folder that exists or can be made, and
    if it exists, a dancebench file and ``overwrite`` given
    (:func:`dancebench.common.ownership.check_output_file`)."""
    from dancebench.common.ownership import check_output_file

    path = _non_empty(option, path)
    if path.is_dir() and not path.is_symlink():
        raise DanceBenchError(f"{option}: {path} is a folder, not a file")
    check_output_file(path, option, overwrite)
    _check_creatable(option, path.parent)
    return path


def add_overwrite_option(parser, what: str) -> None:
    """``--overwrite``: replace ``what`` if it is dancebench's (README: results are never
    destroyed)."""
    parser.add_argument("--overwrite", action="store_true",
                        help=f"replace {what} if it exists; only a dancebench result or file "
                        "is ever replaced, and only once the new one is complete")  # fmt: skip


def _non_empty(option: str, path: str | Path) -> Path:
    if str(path).strip() == "":
        raise DanceBenchError(f"{option} is empty; give a path")
    return Path(path)


def _check_creatable(option: str, folder: Path) -> None:
    """Try it: make (and remove) a folder in the nearest existing one. Permission bits do not
    tell (root may write anywhere, yet not under /proc or /sys, nor on a read-only mount)."""
    import os
    import tempfile

    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise DanceBenchError(f"{option}: cannot write under {existing}")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".dancebench-probe-", dir=existing))
    except OSError as error:
        raise DanceBenchError(f"{option}: cannot write under {existing} "
                              f"({error.strerror or error})") from None  # fmt: skip


def add_robot_option(parser) -> None:
    """``--robot NAME``: which humanoid (``dancebench robots`` lists them); NAO by default."""
    parser.add_argument("--robot", default="nao", metavar="NAME",
                        help="the humanoid: nao, op3 or g1 (default nao; `dancebench robots` "
                             "lists them). NAO's key-poses are retargeted by the paper's eqs. "
                             "6-15; another robot's are solved from eq. 16")  # fmt: skip


def chosen_robot(args):
    """The :class:`~dancebench.robots.model.RobotModel` ``--robot`` names (a one-line error
    naming the option and the known robots otherwise)."""
    from dancebench.robots.registry import robot

    return robot(args.robot)
