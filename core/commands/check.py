"""``dancebench check`` and ``dancebench baseline``: CI similarity regression.

``baseline`` writes the similarity and violation measures of a run as a baseline file;
``check`` compares a run with one and exits 1 if any measure changed beyond the tolerance in
either direction (the baseline is golden: an unexplained improvement is a finding too),
listing what got worse and what got better apart; ``--allow-better`` fails on worse only.
Exit 0 otherwise; 2 on a corrupt or foreign file. Both take an existing run's folder with
``--run DIR``, or run the job themselves with the same options as ``run``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from dancebench.commands.options import add_dance_options, add_overwrite_option, writable_file
from dancebench.commands.run import add_engine_options, jobs_option
from dancebench.common.errors import DanceBenchError
from dancebench.run.benchmark import MODE_CHOICES
from dancebench.run.inputs import backend_names, dance_inputs


def register(subparsers) -> None:
    description = __doc__.split("\n\n", 1)[1]
    check = subparsers.add_parser("check", help="compare a run with a stored baseline",
                                  description=description)  # fmt: skip
    check.add_argument("--baseline", required=True, metavar="FILE", help="baseline JSON")
    check.add_argument("--tolerance", type=float, default=None, metavar="REL",
                       help="allowed relative change (default 0.05)")  # fmt: skip
    check.add_argument("--allow-better", action="store_true", help="pass measures that got "
                       "better beyond the tolerance (fail only on worse)")  # fmt: skip
    check.add_argument("--all", action="store_true", help="print every measure, not only "
                       "the regressions")  # fmt: skip
    _run_options(check)
    check.set_defaults(func=run_check)

    baseline = subparsers.add_parser("baseline", help="write a baseline from a run",
                                     description=description)  # fmt: skip
    baseline.add_argument("--out", required=True, metavar="FILE", help="baseline to write")
    add_overwrite_option(baseline, "--out's baseline")
    _run_options(baseline)
    baseline.set_defaults(func=run_baseline)


def _run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", metavar="DIR", help="an existing run's results folder "
                        "(default: run the job now)")  # fmt: skip
    add_dance_options(parser)
    add_engine_options(parser)


def _metrics(args: argparse.Namespace) -> dict:
    """The metrics.json of ``--run DIR``, or of a run made now with the given options."""
    from dancebench.run.baseline import read_json, validate_metrics

    if args.run:
        path = Path(args.run) / "metrics.json"
        if not path.is_file():
            raise DanceBenchError(f"{path}: no such file (not a complete dancebench run)")
        return validate_metrics(read_json(path, "metrics file"), str(path))
    from dancebench.common.progress import Progress
    from dancebench.run.benchmark import run_benchmark

    inputs = dance_inputs(args)
    names = backend_names(args.backends)
    result = run_benchmark(inputs, names, MODE_CHOICES[args.mode],
                           progress=Progress(quiet=args.quiet), jobs=jobs_option(args))  # fmt: skip
    return result.metrics


def run_check(args: argparse.Namespace) -> int:
    from dancebench.run.baseline import (
        DEFAULT_RELATIVE,
        check,
        extract,
        format_comparisons,
        load_baseline,
        read_json,
    )

    path = Path(args.baseline)
    baseline = load_baseline(read_json(path, "baseline file"), str(path))
    relative = DEFAULT_RELATIVE if args.tolerance is None else args.tolerance
    if not relative >= 0:
        raise DanceBenchError(f"--tolerance must be >= 0, got {args.tolerance!r}")
    started = time.perf_counter()
    rows = check(baseline, extract(_metrics(args)), relative)
    regressed = [r for r in rows if r.verdict in ("regressed", "missing")]
    improved = [r for r in rows if r.verdict == "improved"]
    table = format_comparisons(rows, everything=args.all)
    if table:
        print(table)
    verdict = "FAILED" if regressed or (improved and not args.allow_better) else "passed"
    print(f"{verdict}: {len(rows)} measures against {path}: {len(regressed)} worse, "
          f"{len(improved)} better{' (allowed)' if args.allow_better else ''}, tolerance "
          f"{relative:g} relative ({time.perf_counter() - started:.1f} s)")
    return 1 if verdict == "FAILED" else 0


def run_baseline(args: argparse.Namespace) -> int:
    from dancebench.common.atomic import write_output
    from dancebench.common.ownership import signed_document
    from dancebench.run.baseline import make_baseline

    out = writable_file("--out", args.out, args.overwrite)
    document = signed_document(make_baseline(_metrics(args)))
    write_output(out, json.dumps(document, indent=2) + "\n", option="--out",
                 overwrite=args.overwrite)  # fmt: skip
    print(f"wrote {len(document['measures'])} baseline measures to {args.out}")
    return 0


__all__ = ["register", "run_baseline", "run_check"]
