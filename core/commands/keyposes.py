"""``dancebench keyposes``: the paper's Table 1 for a motion-capture clip.

For each key-pose (one per metrical class, quarter-beat resolution): eq. 16 between the
adapted synthesised key-pose and NAO in (i) the angles retargeted from it, (ii) the neutral
pose, (iii) the angles retargeted from the key-pose synthesised without adaptation, for
arms, legs and total, in mm (sec. 4.2). Lower is more similar. The last column is the
normalised similarity of (i), 1 - s(adapted) / s(neutral): 1 identical, 0 no better than
standing still.

The clip's leading rest-pose ramp, if any, is trimmed (core.mocap, trim_frames="auto").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from core.errors import MeterError
from core.meter import Meter

_GROUPS = ("arms", "legs", "total")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "keyposes",
        help="Table 1: how closely NAO reproduces the dance's key-poses (eq. 16, mm)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--mocap", metavar="PATH", help="BVH clip (default: the bundled cmu_60_05_salsa_lead.bvh)"
    )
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
        "--variability",
        type=float,
        default=1.0,
        help="TGA sphere radius in RMS spreads (default 1)",
    )
    parser.add_argument("--json", metavar="OUT", help="also write the table as JSON to OUT")
    parser.set_defaults(func=run)


def meter_for(args: argparse.Namespace, motion) -> Meter:
    """The meter the options ask for: a beat file, a bpm grid, or estimated from ``motion``."""
    from core.meter import estimate_meter, meter_from_beat_file, meter_from_bpm

    if args.offset is not None and args.bpm is None:
        raise MeterError("--offset sets the downbeat of a --bpm grid; give --bpm too")
    if args.beats is not None:
        return meter_from_beat_file(args.beats, motion.duration_s, args.beats_per_bar)
    if args.bpm is not None:
        offset = 0.0 if args.offset is None else args.offset
        return meter_from_bpm(args.bpm, offset, motion.duration_s, args.beats_per_bar)
    return estimate_meter(motion, beats_per_bar=args.beats_per_bar)


def meter_record(meter: Meter) -> dict:
    """The JSON ``meter`` object."""
    return {
        "source": meter.source,
        "bpm": meter.bpm,
        "offset_s": meter.offset_s,
        "beats_per_bar": meter.beats_per_bar,
        "confidence": meter.confidence,
    }


def format_table(rows: list[dict]) -> list[str]:
    """Table 1 as text lines, one per key-pose plus the mean, mm rounded to integers."""
    comparisons = ("adapted", "neutral", "non_adapted")
    titles = ("s(synthPose,poseAdapted)", "s(synthPose,poseNeutral)", "s(synthPose,poseNormal)")
    width = 8 * len(_GROUPS)
    lines = [
        "pose " + " | ".join(f"{t:^{width}}" for t in titles) + " | normalised",
        "     " + " | ".join("".join(f"{g:>8}" for g in _GROUPS) for _ in titles) + " |      total",
    ]

    def line(label, values):
        cells = " | ".join("".join(f"{values[c][g]:8.0f}" for g in _GROUPS) for c in comparisons)
        normalised = 1.0 - values["adapted"]["total"] / values["neutral"]["total"]
        return f"{label:>4} {cells} | {normalised:10.2f}"

    lines.extend(line(row["pose"], row) for row in rows)
    mean = {c: {g: sum(r[c][g] for r in rows) / len(rows) for g in _GROUPS} for c in comparisons}
    lines.append(line("mean", mean))
    return lines


def run(args: argparse.Namespace) -> int:
    from core.atomic import write_text
    from core.body_model import body_points, to_body_frame
    from core.data import default_clip
    from core.keyposes import segment_lengths
    from core.meter import metrical_classes
    from core.mocap import load_motion
    from core.similarity import keypose_table
    from core.tga import build_tga

    path = Path(args.mocap) if args.mocap else default_clip()
    motion = load_motion(path, fps=args.fps, trim_frames="auto")
    body = to_body_frame(body_points(motion))
    meter = meter_for(args, motion)
    classes, n_classes = metrical_classes(meter, motion.times)
    tga = build_tga(body, classes, n_classes, variability=args.variability)
    rows = keypose_table(tga, segment_lengths(body), args.seed)

    print(
        f"{path.name}: {motion.n_frames} frames at {motion.fps:g} fps "
        f"({motion.trimmed_frames} trimmed); meter {meter.source}: {meter.bpm:.2f} bpm, "
        f"downbeat {meter.offset_s:.3f} s, {meter.beats_per_bar} beats/bar, "
        f"confidence {meter.confidence:.2f}"
    )
    print(
        f"seed {args.seed}, variability {args.variability:g}: {len(rows)} key-poses at "
        "quarter-beat resolution; eq. 16 in mm, lower is more similar"
    )
    print("\n".join(format_table(rows)))
    if args.json:
        document = {"meter": meter_record(meter), "keyposes": rows}
        write_text(args.json, json.dumps(document, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
