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

from core.commands.options import add_dance_options, dance_inputs

_GROUPS = ("arms", "legs", "total")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "keyposes",
        help="Table 1: how closely NAO reproduces the dance's key-poses (eq. 16, mm)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_dance_options(parser)
    parser.add_argument("--json", metavar="OUT", help="also write the table as JSON to OUT")
    parser.set_defaults(func=run)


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
    from core.pipeline import meter_record, prepare_dance

    dance = prepare_dance(dance_inputs(args))
    motion, meter, rows = dance.motion, dance.meter, dance.table
    print(
        f"{dance.inputs.mocap.name}: {motion.n_frames} frames at {motion.fps:g} fps "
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
