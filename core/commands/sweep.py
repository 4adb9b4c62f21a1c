"""``dancebench sweep``: many dances through the engines, in parallel, resumable.

A case is one clip with one seed and one variability, run through every backend and mode like
``dancebench run``; the sweep is every combination of --clips x --seeds x --variability
(or a --config TOML file, see core/sweep/config.py). Cases run in parallel on local worker
processes (default) or as Ray tasks (--executor ray). Run the same command again to finish
an interrupted sweep: finished cases are skipped, failed and unfinished ones run again.

Exit status: 0 when every case is finished, 1 when some failed, 2 on bad input (nothing
written), 130 when interrupted.
"""

from __future__ import annotations

import argparse

from dancebench.commands.options import add_dance_options, writable_folder
from dancebench.commands.run import add_engine_options, progress_for
from dancebench.common.errors import DanceBenchError

EXIT_FAILED_CASES = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C


def register(subparsers) -> None:
    # "resolve": --seed and --variability of the shared dance options become lists here.
    parser = subparsers.add_parser(
        "sweep",
        help="many clips x seeds x variabilities through the engines, in parallel, resumable",
        description=__doc__.split("\n\n", 1)[1],
        conflict_handler="resolve",
    )
    parser.add_argument("--config", metavar="TOML", help="sweep definition file; options given "
                        "here replace its values")  # fmt: skip
    parser.add_argument("--clips", metavar="LIST", help="comma-separated BVH paths or bundled "
                        "clip names (default: every bundled clip)")  # fmt: skip
    add_dance_options(parser, mocap=False)
    parser.add_argument("--seeds", "--seed", dest="seeds", metavar="LIST",
                        help="seeds, e.g. 0,1,2 or 0-9 (default 0)")  # fmt: skip
    parser.add_argument("--variability", dest="variabilities", metavar="LIST",
                        help="TGA sphere radii in RMS spreads, e.g. 0.5,1 (default 1)")  # fmt: skip
    add_engine_options(parser)
    parser.add_argument(
        "--jobs", type=int, default=1, metavar="N",
        help="engines of a case played at once, one process each (default 1: the sweep runs "
        "cases in parallel instead; --executor local only)",
    )  # fmt: skip
    # None = not given, so a --config file's value stands (the defaults are applied later).
    parser.set_defaults(mode=None, beats_per_bar=None)
    parser.add_argument("--out", metavar="DIR", help="sweep folder (default: results/<config "
                        "name>, or results/sweep-<hash of the definition>)")  # fmt: skip
    parser.add_argument("--overwrite", action="store_true",
                        help="use --out even if it holds a different sweep (its cases are "
                        "replaced one by one as the new ones complete)")  # fmt: skip
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local worker processes (default) or Ray tasks")  # fmt: skip
    parser.add_argument("--address", metavar="ADDR", help="Ray cluster to join ('auto': the one "
                        "this machine is in); default: start a local Ray")  # fmt: skip
    parser.add_argument("--workers", type=int, metavar="N", help="cases at once (default: the "
                        "CPU count; Ray: the cluster's CPUs)")  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench.sweep.config import default_out_dir, sweep_definition
    from dancebench.sweep.run import check_jobs, make_pool, run_sweep

    if args.address is not None and args.executor != "ray":
        raise DanceBenchError("--address is for --executor ray")
    check_jobs(args.executor, args.jobs)
    make_pool(args.executor, args.workers, args.address)  # a missing Ray: an error, now
    definition = sweep_definition(args)
    out = (writable_folder("--out", args.out) if args.out is not None
           else default_out_dir(definition))  # fmt: skip
    outcome = run_sweep(definition, out, executor=args.executor, workers=args.workers,
                        address=args.address, jobs=args.jobs, overwrite=args.overwrite,
                        progress=progress_for(args))  # fmt: skip
    states = outcome.states
    print(f"sweep: {outcome.out_dir}\n  {len(states)} cases: {outcome.count('skipped')} finished "
          f"before, {outcome.count('ok')} ran, {outcome.count('failed')} failed, "
          f"{outcome.count('not run')} not run\n  summary: {outcome.out_dir / 'summary.md'}, "
          f"{outcome.out_dir / 'summary.html'}")  # fmt: skip
    for folder, state in states.items():
        if state == "failed":
            print(f"  failed: {folder}")
    if outcome.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FAILED_CASES if outcome.count("failed") else 0
