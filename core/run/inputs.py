"""The run's inputs from the user's options, checked before any work (one-line errors)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from dancebench.common.errors import DanceBenchError
from dancebench.common.files import check_regular
from dancebench.run.choices import DANCES

if TYPE_CHECKING:
    from dancebench.run.pipeline import DanceInputs

# The meter and the pipeline (numpy, scipy) are imported where a dance is made: the command
# line builds its parsers from this module without them.
MAX_BPM = 1000.0  # as dancebench.meter.beats.MAX_BPM (tests/test_cli_conventions.py checks)

MAX_BEATS_PER_BAR = 16


def backend_names(option: str | None) -> list[str]:
    """The backends ``--backends`` names, checked against the registry (unknown: one line)."""
    from dancebench import backends
    if option is None:
        return list(backends.NAMES)
    parts = [n.strip() for n in option.split(",")]
    names = [n for n in parts if n]
    if not names:
        raise DanceBenchError("--backends is empty; known: " + ", ".join(backends.NAMES))
    if len(names) < len(parts):  # "mujoco," or "mujoco,,dart": a name left out by mistake?
        raise DanceBenchError(f"--backends {option!r}: an empty name between commas; give "
                              "names separated by single commas, e.g. pybullet,mujoco")  # fmt: skip
    unknown = [n for n in names if n not in backends.NAMES]
    if unknown:
        raise DanceBenchError(
            f"--backends: unknown backend {', '.join(map(repr, unknown))}; known: "
            + ", ".join(backends.NAMES)
        )
    return list(dict.fromkeys(names))


def dance_inputs(args: argparse.Namespace, mocap: str | None = None) -> DanceInputs:
    """The :class:`DanceInputs` the parsed options ask for, checked before any work."""
    from dancebench.data import default_clip

    given = mocap if mocap is not None else getattr(args, "mocap", None)
    if given is not None and str(given).strip() == "":
        raise DanceBenchError("--mocap is empty; give a BVH file (or leave --mocap out for "
                              "the bundled clip)")  # fmt: skip
    path = Path(given) if given is not None else default_clip()
    if path.is_dir():
        raise DanceBenchError(f"--mocap: {path} is a folder, not a BVH file")
    if not path.exists() and not path.is_symlink():
        path = _bundled(str(given))
    check_regular(path, "motion-capture file")
    for name in ("bpm", "fps"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise DanceBenchError(f"--{name} must be a finite positive number, got {value!r}")
    if args.offset is not None and not math.isfinite(args.offset):
        raise DanceBenchError(f"--offset must be a finite number of seconds, got {args.offset!r}")
    if args.seed < 0:
        raise DanceBenchError(f"--seed must be >= 0, got {args.seed}")
    if args.bpm is not None and args.bpm > MAX_BPM:
        raise DanceBenchError(f"--bpm must be at most {MAX_BPM:g}, got {args.bpm:g}")
    if not 1 <= args.beats_per_bar <= MAX_BEATS_PER_BAR:
        raise DanceBenchError(f"--beats-per-bar must be 1 to {MAX_BEATS_PER_BAR}, got "
                              f"{args.beats_per_bar}")  # fmt: skip
    if not (math.isfinite(args.variability) and args.variability >= 0):
        raise DanceBenchError(f"--variability must be >= 0, got {args.variability!r}")
    dance = getattr(args, "dance", DANCES[0])
    if dance not in DANCES:
        raise DanceBenchError(f"--dance: expected one of {', '.join(DANCES)}, got {dance!r}")
    if dance != "paper" and (getattr(args, "balance", False)
                             or getattr(args, "repair_collisions", False)):  # fmt: skip
        raise DanceBenchError("--balance and --repair-collisions are post-steps of --dance "
                              f"paper; the {dance} dance is balanced and collision-free")
    if args.beats is not None:
        check_regular(args.beats, "beat file")
    audio, audio_offset = getattr(args, "audio", None), getattr(args, "audio_offset", None)
    _check_audio_options(audio, audio_offset)
    bpm_range = parse_bpm_range(getattr(args, "bpm_range", None))
    meter_from = getattr(args, "meter_from", None)
    if meter_from is not None:
        if not Path(meter_from).exists() and not Path(meter_from).is_symlink():
            meter_from = str(_bundled(str(meter_from)))
        check_regular(meter_from, "clip", prefix="--meter-from ")
    if bpm_range is not None and (args.beats is not None or args.bpm is not None
                                  or audio is not None):  # fmt: skip
        from dancebench.run.pipeline import BPM_RANGE_ALONE

        raise DanceBenchError(BPM_RANGE_ALONE)
    from dancebench.run.pipeline import DanceInputs, MeterOptions

    return DanceInputs(
        mocap=path,
        fps=args.fps,
        meter=MeterOptions(args.beats, args.bpm, args.offset, args.beats_per_bar, audio=audio,
                           audio_offset_s=audio_offset, bpm_range=bpm_range,
                           meter_from=meter_from),
        seed=args.seed,
        variability=args.variability,
        retarget=getattr(args, "retarget", "analytic"),
        balance=getattr(args, "balance", False),
        repair_collisions=getattr(args, "repair_collisions", False),
        rig=_rig_choice(getattr(args, "rig", None)),
        dance=dance,
        robot=_robot_choice(getattr(args, "robot", "nao"), dance),
    )


def _robot_choice(name: str, dance: str) -> str:
    """``--robot``, checked before any work: a known robot, and not the paper's dance (eqs.
    6-15 are NAO's) on another."""
    from dancebench.robots.registry import ROBOT_NAMES

    if name not in ROBOT_NAMES:
        raise DanceBenchError(f"--robot: unknown robot {name!r}; known robots: "
                              f"{', '.join(ROBOT_NAMES)} (`dancebench robots` lists them)")
    if name != "nao" and dance == "paper":
        raise DanceBenchError(f"--dance paper is the paper's analytic retargeting (eqs. 6-15: "
                              f"NAO's kinematics); --robot {name} dances refined or standing")
    return name


def _bundled(name: str) -> Path:
    """The bundled clip called ``name``, else the one-line error naming the bundled ones."""
    from dancebench.data import bundled_clip, clip_names

    clip = bundled_clip(name)
    if clip is None:
        raise DanceBenchError(f"{name}: no such motion-capture file, nor a bundled clip "
                              f"({clip_names()})")  # fmt: skip
    return clip


def parse_bpm_range(text: str | None) -> tuple[float, float] | None:
    """``--bpm-range LO-HI`` as (low, high) [beats/min]; None when not given."""
    if text is None:
        return None
    parts = str(text).split("-")
    try:
        low, high = (float(p) for p in parts) if len(parts) == 2 else (math.nan, math.nan)
    except ValueError:
        low = high = math.nan
    if not (math.isfinite(low) and math.isfinite(high)):
        raise DanceBenchError(f"--bpm-range: expected LO-HI in beats per minute, e.g. 80-160, "
                              f"got {text!r}")  # fmt: skip
    if not 0 < low < high <= MAX_BPM:
        raise DanceBenchError(f"--bpm-range {text}: needs 0 < LO < HI <= {MAX_BPM:g}")
    return low, high


def _rig_choice(rig: str | None) -> str | None:
    from dancebench.mocap.rigs import check_rig_choice

    return None if rig is None else check_rig_choice(rig)


def _check_audio_options(audio, offset) -> None:
    """``--audio`` names a file; ``--audio-offset`` is a time >= 0 and needs ``--audio``."""
    from dancebench.run.pipeline import AUDIO_OFFSET_ALONE

    if offset is not None and audio is None:
        raise DanceBenchError(AUDIO_OFFSET_ALONE)
    if offset is not None and not (math.isfinite(offset) and offset >= 0):
        raise DanceBenchError(f"--audio-offset must be a time >= 0 in seconds, got {offset!r}")
    if audio is not None:
        check_regular(audio, "audio file")
