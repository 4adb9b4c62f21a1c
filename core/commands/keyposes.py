"""``dancebench keyposes``: the paper's Table 1 for a motion-capture clip.

For each key-pose (one per metrical class, quarter-beat resolution): eq. 16 between the
adapted synthesised key-pose and NAO in (i) the angles retargeted from it, (ii) the neutral
pose, (iii) the angles retargeted from the key-pose synthesised without adaptation, for
arms, legs and total, in mm (sec. 4.2), and, beyond the paper, (iv) NAO in the
similarity-optimised angles (within joint and velocity limits). Lower is more similar. The
last columns are the normalised similarity 1 - s / s(neutral) of (i) and (iv): 1 identical,
0 no better than standing still. --retarget chooses which of (i) and (iv) the dance starts
from; (v) "danced" is what the trajectory really plays: with --dance refined (default) the
refined key-poses (standing, collision-free, legs dancing), with --dance paper the
retargeted ones. Below the table: what the danced key-poses cost or gained against (i) and
(iv), and the legs' motion against the paper's trajectory.

The clip's leading rest-pose ramp, if any, is trimmed (dancebench.mocap.load, trim_frames="auto").
"""

from __future__ import annotations

import argparse
import json
import sys

from dancebench.commands.options import add_dance_options, add_overwrite_option, writable_file
from dancebench.run.inputs import dance_inputs

_GROUPS = ("arms", "legs", "total")
#: version of the ``--json`` document's layout
KEYPOSES_SCHEMA = 1


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "keyposes",
        help="Table 1: how closely NAO reproduces the dance's key-poses (eq. 16, mm)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_dance_options(parser)
    parser.add_argument("--json", metavar="OUT", help="also write the table as JSON to OUT")
    add_overwrite_option(parser, "--json's file")
    parser.add_argument(
        "--compare-ik", action="store_true",
        help="also solve the key-poses with mink (pip install 'dancebench[ik]') and print "
        "analytic, optimised and mink side by side: mean eq. 16 and time per pose",
    )  # fmt: skip
    parser.set_defaults(func=run)


def format_table(rows: list[dict]) -> list[str]:
    """Table 1 as text lines, one per key-pose plus the mean, mm rounded to integers; with
    the optimised column and its normalised similarity when the rows have them."""
    comparisons = ["adapted", "neutral", "non_adapted"]
    titles = ["s(synthPose,poseAdapted)", "s(synthPose,poseNeutral)", "s(synthPose,poseNormal)"]
    normalised_of = ["adapted"]
    if rows and "adapted" not in rows[0]:  # a robot other than NAO: no analytic columns
        comparisons, titles, normalised_of = ["neutral"], ["s(synthPose,poseNeutral)"], []
    for column, title in (("optimised", "s(synthPose,poseOptimised)"),
                          ("danced", "s(synthPose,poseDanced)")):  # fmt: skip
        if rows and column in rows[0]:
            comparisons.append(column)
            titles.append(title)
            normalised_of.append(column)
    width = 8 * len(_GROUPS)
    lines = [
        "pose " + " | ".join(f"{t:^{width}}" for t in titles) + " | normalised",
        "     "
        + " | ".join("".join(f"{g:>8}" for g in _GROUPS) for _ in titles)
        + " | "
        + " ".join(f"{c[:9]:>9}" for c in normalised_of),
    ]

    def line(label, values):
        cells = " | ".join("".join(f"{values[c][g]:8.0f}" for g in _GROUPS) for c in comparisons)
        normalised = " ".join(
            f"{1.0 - values[c]['total'] / values['neutral']['total']:9.2f}" for c in normalised_of
        )
        return f"{label:>4} {cells} | {normalised}"

    lines.extend(line(row["pose"], row) for row in rows)
    mean = {c: {g: sum(r[c][g] for r in rows) / len(rows) for g in _GROUPS} for c in comparisons}
    lines.append(line("mean", mean))
    return lines


def format_refinement(rows: list[dict], record: dict | None) -> list[str]:
    """What the danced key-poses cost or gained against the adapted and optimised columns
    (mean eq. 16, mm), and what the refinement left."""
    if not rows or "danced" not in rows[0]:
        return []

    def mean(column, group):
        return sum(r[column][group] for r in rows) / len(rows)

    lines = ["danced against      " + "".join(f"{g:>8}" for g in _GROUPS)]
    for column in ("adapted", "optimised"):
        if column in rows[0]:
            cells = "".join(f"{mean('danced', g) - mean(column, g):+8.0f}" for g in _GROUPS)
            lines.append(f"{column + ' [mm]':<20}{cells}")
    if record is not None and record.get("method") == "stepping":
        fallbacks = record.get("fallbacks") or []
        lines.append(
            f"refined with steps: ZMP margin {record['zmp_margin_min_mm']:.1f} mm, clearance "
            f"{record['clearance_min_mm']:.1f} mm, single support "
            f"{100 * record['single_support_fraction']:.0f} %"
            + (f"; gave up: {', '.join(fallbacks)}" if fallbacks else "")
        )
    if record is not None and record.get("method") in ("refined", "standing"):
        left = record["collisions_left"]
        lines.append(
            f"refined: shrink {record['shrink']:g}, ZMP margin {record['zmp_margin_min_mm']:.1f}"
            f" mm, CoM margin {record['com_margin_min_mm']:.1f} mm, clearance "
            f"{record['clearance_min_mm']:.1f} mm"
            + (f"; self-collision left at key-poses {left['keyposes']} ({', '.join(left['pairs'])})"
               if left["pairs"] else "")
        )
    return lines


def format_balance(record: dict) -> list[str]:
    """The balance refinement as text lines: margins and eq. 16 before and after."""
    before, after = record["kinematic_before"], record["kinematic_after"]
    lines = ["balance refinement       before    after"]
    for key, label in (("zmp_margin_min_mm", "ZMP margin min [mm]"),
                       ("com_margin_min_mm", "CoM margin min [mm]"),
                       ("single_support_fraction", "single support")):  # fmt: skip
        lines.append(f"{label:<22}{before[key]:9.2f}{after[key]:9.2f}")
    for g in _GROUPS:
        lines.append(f"{'eq. 16 ' + g + ' [mm]':<22}{record['eq16_before_mm'][g]:9.0f}"
                     f"{record['eq16_after_mm'][g]:9.0f}")  # fmt: skip
    repaired = record.get("collisions_repaired")
    if repaired is not None:
        pairs = ", ".join(repaired["pairs"]) or "none"
        lines.append(
            f"self-collisions repaired at key-poses {repaired['keyposes'] or 'none'}"
            f" ({pairs}); closest pair now {repaired['min_distance_mm']:.1f} mm"
        )
    return lines


def _number(value) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def format_comparison(comparison: dict) -> list[str]:
    """The IK comparison as text lines: mean eq. 16 [mm] and milliseconds per pose."""
    lines = ["method        arms    legs   total   ms/pose"]
    for method, row in comparison.items():
        cells = "".join(f"{row[g]:8.0f}" for g in _GROUPS)
        lines.append(f"{method:<10}{cells}{1e3 * row['seconds_per_pose']:10.2f}")
    return lines


def _compare_ik(dance) -> dict:
    from dancebench.refine.ik_peer import compare
    from dancebench.refine.optimise import keypose_spacing

    spacing = keypose_spacing(dance.meter, float(dance.motion.times[-1]))
    return compare(dance.keyposes.points, spacing)


def run(args: argparse.Namespace) -> int:
    from dancebench.common.atomic import write_output
    from dancebench.common.ownership import signed_document
    from dancebench.run.pipeline import meter_record, prepare_dance

    inputs = dance_inputs(args)
    if args.compare_ik and inputs.robot != "nao":
        from dancebench.common.errors import DanceBenchError

        raise DanceBenchError("--compare-ik compares NAO's retargetings (analytic, optimised, "
                              f"mink); --robot {inputs.robot} has only the eq. 16 solve")
    if args.json:
        writable_file("--json", args.json, args.overwrite)
    dance = prepare_dance(inputs)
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
    from dancebench.run.warnings import dance_warnings, warning_lines

    warnings = dance_warnings(dance)
    for line in warning_lines(warnings):
        print(line, file=sys.stderr)
    # no timings here: the same inputs must print the same text (time it with `compare-ik`)
    if dance.humanoid is not None:
        print(f"robot {dance.model.title}: the key-poses solved from eq. 16, standing "
              "(the paper's analytic retargeting, eqs. 6-15, is NAO's)")
    elif dance.inputs.dance == "paper":
        print(f"dance paper: the trajectory uses the {dance.inputs.retarget} angles")
    else:
        print("dance refined: the trajectory uses the refined key-poses (from the optimised "
              "angles)")
    print("\n".join(format_table(rows)))
    from dancebench.run.benchmark import leg_record, refinement_record

    refinement = refinement_record(dance)
    legs = leg_record(dance)
    print("\n".join(format_refinement(rows, refinement)))
    print(f"legs motion ratio {_number(legs['legs_motion_ratio'])}, single support kept "
          f"{_number(legs['single_support_kept'])}")
    balance = None
    if dance.balance is not None:
        from dancebench.refine.balance import balance_record

        balance = balance_record(dance.balance, dance.collision_repair, meter,
                                 float(motion.times[-1]))  # fmt: skip
        print("\n".join(format_balance(balance)))
    comparison = None
    if args.compare_ik:
        comparison = _compare_ik(dance)
        print("\n".join(format_comparison(comparison)))
    if args.json:
        document = {"schema": KEYPOSES_SCHEMA, "robot": inputs.robot,
                    "meter": meter_record(meter),
                    "warnings": warnings, "keyposes": rows,
                    "dance": dance.inputs.dance, "trajectory": legs,
                    "refinement": refinement}  # fmt: skip
        if comparison is not None:
            document["ik_comparison"] = comparison
        if balance is not None:
            document["balance"] = balance
        write_output(args.json, json.dumps(signed_document(document), indent=2) + "\n",
                     option="--json", overwrite=args.overwrite)  # fmt: skip
        print(f"wrote {args.json}")
    return 0
