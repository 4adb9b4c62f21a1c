"""``dancebench sensitivity``: how much each engine's numbers move with its own settings.

Plays the dance (options as ``run``) in dynamic mode at time steps of 0.5, 1 and 2 ms and with
each engine's documented alternative contact setting (MuJoCo: elliptic cones with impratio,
noslip iterations, its implicitfast integrator; PyBullet: solver iterations, contact ERP; DART:
its PGS LCP solver), and writes sensitivity.json and sensitivity.md (measure x engine x
setting, with the spread, and which cross-engine differences persist across settings) to the
results folder.
"""

from __future__ import annotations

import argparse
import json

from dancebench.commands.options import add_dance_options, add_overwrite_option, writable_folder
from dancebench.commands.run import add_engine_options, default_out_dir, jobs_option, progress_for
from dancebench.common.errors import DanceBenchError
from dancebench.run.inputs import backend_names, dance_inputs


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sensitivity",
        help="play the dance under each engine's alternative settings and time steps",
        description=__doc__.split("\n\n", 1)[1],
    )
    add_dance_options(parser)
    add_engine_options(parser)
    parser.add_argument("--out", metavar="DIR", help="results folder (default: a new one "
                        "under ./results/); an earlier sensitivity result there needs "
                        "--overwrite")  # fmt: skip
    add_overwrite_option(parser, "--out's sensitivity result")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import contextlib

    from dancebench.common.atomic import folder_replacing, reserved_folder, write_text
    from dancebench.common.ownership import check_output_folder
    from dancebench.report.markdown import render_markdown
    from dancebench.report.sensitivity import sensitivity_blocks
    from dancebench.run.sensitivity import run_sensitivity

    if args.mode == "kinematic":
        raise DanceBenchError("--mode: sensitivity plays dynamic mode (engine settings do not "
                              "change kinematic mode); use dynamic or both")  # fmt: skip
    inputs = dance_inputs(args)
    names = backend_names(args.backends)
    jobs = jobs_option(args)
    if args.out:
        out, made = writable_folder("--out", args.out), False
        check_output_folder(out, "--out", args.overwrite, "sensitivity")
    else:
        made_here = default_out_dir(inputs.mocap, inputs.seed)
        out, made = made_here.with_name(made_here.name + "-sensitivity"), True
        made_here.rmdir()
    try:
        with reserved_folder(out, kind="sensitivity", overwrite=args.overwrite) as run_id:
            document = run_sensitivity(inputs, names, progress=progress_for(args),
                                       jobs=jobs)  # fmt: skip
            with folder_replacing(out, kind="sensitivity", overwrite=args.overwrite,
                                  run_id=run_id) as staging:  # fmt: skip
                write_text(staging / "sensitivity.md",
                           render_markdown(sensitivity_blocks(document)))  # fmt: skip
                write_text(staging / "sensitivity.json",
                           json.dumps(document, indent=2, allow_nan=False) + "\n")  # fmt: skip
    except BaseException:
        if made:  # ./results/ too, if this run made it (empty)
            with contextlib.suppress(OSError):
                out.parent.rmdir()
        raise
    print(f"results: {out}")
    for p in document["persisting"]:
        print(f"  persists: {p['measure']} {p['engines'][0]} vs {p['engines'][1]}")
    if not document["persisting"]:
        print("  no cross-engine difference persists across the settings")
    return 0


__all__ = ["register", "run"]
