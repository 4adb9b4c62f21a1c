"""``dancebench rig FILE``: how a BVH clip's skeleton is read.

Prints the rig map chosen (or the one ``--rig`` names), each label's joint expression, the
rig detected and how sure the mapping is, the units and up axis, the root translation
convention, the reference-pose frames dropped, and the body height found. Nothing is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dancebench.common.files import check_regular


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "rig", help="show how a BVH clip's skeleton is mapped onto the body model"
    )
    parser.add_argument("file", metavar="FILE", help="BVH clip")
    parser.add_argument(
        "--rig", metavar="NAME|FILE.toml",
        help="rig map to use instead of the detected one ('auto': the automatic mapper)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def describe(motion) -> list[str]:
    """The lines ``dancebench rig`` prints for a loaded :class:`~dancebench.mocap.load.Motion`."""
    from dancebench.mocap.labels import LABELS

    rig = motion.rig
    if rig.name == "auto":
        found = f"rig: auto ({rig.description})"
    else:
        where = "" if Path(rig.path).parent.name == "rigs" else f" from {rig.path}"
        share, _ = rig.explains(motion.joint_names)
        found = f"rig: {rig.name}{where} ({rig.description}; explains {share:.0%} of the joints)"
    unit = (f"{motion.unit} ({motion.metres_per_unit:.6g} m per unit)" if motion.unit != "height"
            else f"none declared: normalised to the body height ({motion.metres_per_unit:.6g} "
            "m per unit)")  # fmt: skip
    lines = [
        f"{motion.path}: {len(motion.joint_names)} nodes, "
        f"{motion.n_frames + motion.trimmed_frames} frames at {motion.fps:g} fps",
        found,
        f"units: {unit}",
        f"up axis: {motion.up_axis} (turned to z)",
        f"root translation: {motion.root_translation}"
        + (" (added to the root OFFSET)" if motion.root_translation == "offset"
           else " (the channels are the root's position; its OFFSET is not added)"),
        f"frames dropped: {motion.trimmed_frames} (reference pose in front of the dance)",
        f"body height: {motion.body_height_m:.2f} m",
        f"floor: moved {-motion.ground_shift_m * 1000:+.0f} mm so the lowest sole is on the "
        "floor on median",
    ]
    if motion.restated_offsets:
        lines.append(f"position channels restating the OFFSET (offset not added): "
                     f"{len(motion.restated_offsets)} joints")  # fmt: skip
    lines.append("labels:")
    lines += [f"  {label:<6} {rig.labels[label]}" for label in LABELS]
    return lines


def run(args: argparse.Namespace) -> int:
    from dancebench.mocap.load import load_motion
    from dancebench.mocap.rigs import check_rig_choice

    path = check_regular(args.file, "motion-capture file")
    rig = None if args.rig is None else check_rig_choice(args.rig)
    motion = load_motion(path, trim_frames="auto", rig=rig)
    print("\n".join(describe(motion)))
    return 0
