"""Command-line options shared by the commands that build a dance (keyposes, run, sweep)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from core.errors import DanceBenchError
from core.pipeline import RETARGET_METHODS, DanceInputs, MeterOptions


def add_dance_options(parser: argparse.ArgumentParser, *, mocap: bool = True) -> None:
    """``--mocap``, the meter options, ``--fps``, ``--seed``, ``--variability`` and
    ``--retarget``."""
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
    meter.add_argument(
        "--offset", type=float, metavar="S", help="time of a downbeat [s], with --bpm (default 0)"
    )
    meter.add_argument(
        "--beats-per-bar", type=int, default=2, metavar="N", help="beats in a bar (default 2)"
    )
    parser.add_argument("--fps", type=float, help="frame rate [1/s] overriding the file's")
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the key-pose synthesis (default 0)"
    )
    parser.add_argument(
        "--variability", type=float, default=1.0,
        help="TGA sphere radius in RMS spreads (default 1)",
    )  # fmt: skip
    parser.add_argument(
        "--retarget", choices=RETARGET_METHODS, default="analytic",
        help="joint angles the trajectory uses: the paper's analytic extraction (eqs. 6-15) "
        "or the similarity-optimised ones (default analytic)",
    )  # fmt: skip
    parser.add_argument(
        "--balance", action="store_true",
        help="balance-safe key-poses: both soles flat on the floor, CoM and ZMP inside the "
        "support polygon, then self-collisions repaired (arms)",
    )  # fmt: skip
    parser.add_argument(
        "--repair-collisions", action="store_true",
        help="move self-colliding key-poses (and transitions) to the nearest collision-free "
        "ones (implied by --balance)",
    )  # fmt: skip


def dance_inputs(args: argparse.Namespace, mocap: str | None = None) -> DanceInputs:
    """The :class:`DanceInputs` the parsed options ask for, checked before any work."""
    from core.data import default_clip

    path = Path(mocap or getattr(args, "mocap", None) or default_clip())
    if not path.is_file():
        raise DanceBenchError(f"{path}: no such motion-capture file")
    for name in ("bpm", "fps"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise DanceBenchError(f"--{name} must be a positive number, got {value!r}")
    if args.offset is not None and not math.isfinite(args.offset):
        raise DanceBenchError(f"--offset must be a finite number of seconds, got {args.offset!r}")
    if args.seed < 0:
        raise DanceBenchError(f"--seed must be >= 0, got {args.seed}")
    if args.beats_per_bar < 1:
        raise DanceBenchError(f"--beats-per-bar must be at least 1, got {args.beats_per_bar}")
    if not (math.isfinite(args.variability) and args.variability >= 0):
        raise DanceBenchError(f"--variability must be >= 0, got {args.variability!r}")
    if args.beats is not None and not Path(args.beats).is_file():
        raise DanceBenchError(f"{args.beats}: no such beat file")
    return DanceInputs(
        mocap=path,
        fps=args.fps,
        meter=MeterOptions(args.beats, args.bpm, args.offset, args.beats_per_bar),
        seed=args.seed,
        variability=args.variability,
        retarget=getattr(args, "retarget", "analytic"),
        balance=getattr(args, "balance", False),
        repair_collisions=getattr(args, "repair_collisions", False),
    )
