"""``dancebench check`` and ``dancebench baseline``: CI similarity regression.

``baseline`` writes the similarity and violation measures of a run as a baseline file;
with ``--spread N`` it makes the run N more times with its inputs perturbed at the scale of
round-off and stores the range each measure took, which ``check`` allows. ``check``
compares a run with a baseline (a baseline file, or another run's folder or metrics.json)
and exits 1 if any measure changed beyond max(3x its spread, the tolerance) in either
direction (the baseline is golden: an unexplained improvement is a finding too), listing
what got worse and what got better apart; ``--allow-better`` fails on worse only. Exit 0
otherwise; 2 on a corrupt or foreign file, or a run made from other inputs than the
baseline (another clip, dance, robot, seed or option: the line names them; ``--force``
compares anyway). Other engine or numpy versions are one warning line. Both take an
existing run's folder with ``--run DIR``, or run the job themselves with the same options
as ``run``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from dancebench.commands.options import add_dance_options, add_overwrite_option, writable_file
from dancebench.commands.run import add_engine_options, jobs_option, progress_for
from dancebench.common.errors import DanceBenchError
from dancebench.run.choices import MODE_CHOICES
from dancebench.run.inputs import backend_names, dance_inputs


def register(subparsers) -> None:
    description = __doc__.split("\n\n", 1)[1]
    epilog = ("examples:\n  dancebench check --baseline results/baseline.json\n"
              "  dancebench check --baseline runs/before --run runs/after")  # fmt: skip
    check = subparsers.add_parser("check", help="compare a run with a stored baseline",
                                  description=description, epilog=epilog,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    check.add_argument("--baseline", required=True, metavar="FILE|DIR",
                       help="baseline JSON, or a run's folder or metrics.json")  # fmt: skip
    check.add_argument("--tolerance", type=float, default=None, metavar="REL",
                       help="allowed relative change (default 0.05)")  # fmt: skip
    check.add_argument("--allow-better", action="store_true", help="pass measures that got "
                       "better beyond the tolerance (fail only on worse)")  # fmt: skip
    check.add_argument("--all", action="store_true", help="print every measure, not only "
                       "the regressions")  # fmt: skip
    check.add_argument("--force", action="store_true", help="compare even a run made from "
                       "other inputs than the baseline (clip, dance, robot, seed, options)")
    _run_options(check)
    check.set_defaults(func=run_check)

    epilog = ("examples:\n  dancebench baseline --out results/baseline.json --spread 4\n"
              "  dancebench baseline --run runs/today --out mine.json")  # fmt: skip
    baseline = subparsers.add_parser("baseline", help="write a baseline from a run",
                                     description=description, epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    baseline.add_argument("--out", required=True, metavar="FILE", help="baseline to write")
    baseline.add_argument("--spread", type=int, default=0, metavar="N",
                          help="also make the run N times with its inputs perturbed at the "
                          "scale of round-off and store each measure's range (default 0)")
    add_overwrite_option(baseline, "--out's baseline")
    _run_options(baseline)
    baseline.set_defaults(func=run_baseline)


def _run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", metavar="DIR", help="an existing run's results folder "
                        "(default: run the job now)")  # fmt: skip
    before = len(parser._actions)
    add_dance_options(parser)
    add_engine_options(parser)
    # the options that make a run: with --run (a run already made) they would go unused
    making = [(a.dest, a.default, a.option_strings[-1]) for a in parser._actions[before:]
              if a.dest not in ("quiet", "verbose", "jobs")]  # fmt: skip
    parser.set_defaults(run_making_options=making)


def _check_run_alone(args: argparse.Namespace) -> None:
    """``--run DIR`` compares a run already made: an option that would make one (``--mocap``,
    ``--seed``, ...) is refused rather than silently left unused."""
    given = [option for dest, default, option in args.run_making_options
             if getattr(args, dest) != default]  # fmt: skip
    if args.run and given:
        raise DanceBenchError(f"--run {args.run} compares a run already made; {given[0]} "
                              "would make a new one: give --run or the run's options, not "
                              "both")  # fmt: skip


def _read_run(folder: Path) -> dict:
    from dancebench.run.baseline import read_json, validate_metrics

    path = folder / "metrics.json"
    if not path.exists():
        raise DanceBenchError(f"{path}: no such file (not a complete dancebench run)")
    return validate_metrics(read_json(path, "metrics file"), str(path))


def _planned(args: argparse.Namespace):
    """The inputs, backends and modes of the run the options ask for, checked."""
    return dance_inputs(args), backend_names(args.backends), MODE_CHOICES[args.mode]


def _play(planned, args: argparse.Namespace, roundoff=None, label: str = "") -> dict:
    from dancebench.run.benchmark import run_benchmark

    inputs, names, modes = planned
    progress = progress_for(args)
    if label:
        progress.step(label)
    return run_benchmark(inputs, names, modes, progress=progress, jobs=jobs_option(args),
                         roundoff=roundoff).metrics  # fmt: skip


def _planned_made_from(planned) -> dict:
    """The part of ``made_from`` a run has before it is made: its inputs."""
    from dancebench.run.baseline import inputs_made_from
    from dancebench.run.benchmark import inputs_record

    inputs, names, modes = planned
    return inputs_made_from(inputs_record(inputs, names, modes))


def _golden(path: Path) -> tuple[dict, dict]:
    """``(measures, made_from)`` of ``--baseline``: a baseline file, or a run's folder or
    its metrics.json (compared as if it were a baseline)."""
    from dancebench.run.baseline import load_baseline, make_baseline, read_json, validate_metrics

    if path.is_dir():
        document = make_baseline(_read_run(path))
        return document["measures"], document["made_from"]
    document = read_json(path, "baseline file")
    if isinstance(document, dict) and "backends" in document and "measures" not in document:
        document = make_baseline(validate_metrics(document, str(path)))
    return load_baseline(document, str(path)), (document.get("made_from") or {})


def run_check(args: argparse.Namespace) -> int:
    from dancebench.golden.same_inputs import differences, version_changes
    from dancebench.run.baseline import (
        DEFAULT_RELATIVE,
        SPREAD_FACTOR,
        check,
        extract,
        format_comparisons,
    )
    from dancebench.run.baseline import made_from as made_from_of

    relative = DEFAULT_RELATIVE if args.tolerance is None else args.tolerance
    if not (math.isfinite(relative) and relative >= 0):
        raise DanceBenchError(f"--tolerance must be a finite number >= 0 (a fraction of the "
                              f"baseline's value), got {args.tolerance!r}")  # fmt: skip
    _check_run_alone(args)
    path = Path(args.baseline)
    baseline, golden_from = _golden(path)
    if args.run:
        metrics = _read_run(Path(args.run))
        run_from = made_from_of(metrics)
    else:
        planned = _planned(args)
        run_from = _planned_made_from(planned)
    if golden_from:
        differ = differences(golden_from, run_from)
        if differ and not args.force:
            raise DanceBenchError(f"{path}: the run is made from other inputs than the baseline: "
                                  f"{'; '.join(differ)} (give --force to compare anyway)")
        if differ:
            print(f"warning: compared with --force although made from other inputs: "
                  f"{'; '.join(differ)}", file=sys.stderr)
    started = time.perf_counter()
    if not args.run:
        metrics = _play(planned, args)
    changed = (version_changes(golden_from, {"versions": metrics.get("versions")})
               if golden_from else [])
    if changed:
        print(f"warning: versions differ from the baseline's: {', '.join(changed)} (numbers "
              "may move with them)", file=sys.stderr)
    rows = check(baseline, extract(metrics), relative)
    regressed = [r for r in rows if r.verdict in ("regressed", "missing")]
    improved = [r for r in rows if r.verdict == "improved"]
    table = format_comparisons(rows, everything=args.all)
    if table:
        print(table)
    verdict = "FAILED" if regressed or (improved and not args.allow_better) else "passed"
    spread = sum(1 for m in baseline.values() if m.get("spread"))
    print(f"{verdict}: {len(rows)} measures against {path}: {len(regressed)} worse, "
          f"{len(improved)} better{' (allowed)' if args.allow_better else ''}, tolerance "
          f"{relative:g} relative or {SPREAD_FACTOR:g}x the measured spread ({spread} measures "
          "have one) "
          f"({time.perf_counter() - started:.1f} s)")
    return 1 if verdict == "FAILED" else 0


def run_baseline(args: argparse.Namespace) -> int:
    from dancebench.common.atomic import write_output
    from dancebench.common.ownership import signed_document
    from dancebench.common.roundoff import SIZE, RoundOff
    from dancebench.golden.spread import with_spread
    from dancebench.run.baseline import extract, make_baseline

    if not 0 <= args.spread <= 100:
        raise DanceBenchError(f"--spread must be 0 to 100 repeats, got {args.spread}")
    _check_run_alone(args)
    out = writable_file("--out", args.out, args.overwrite)
    if args.run:
        if args.spread:
            raise DanceBenchError("--spread makes the run again, perturbed: give the run's "
                                  "options instead of --run")  # fmt: skip
        document = make_baseline(_read_run(Path(args.run)))
    else:
        planned = _planned(args)
        document = make_baseline(_play(planned, args))
        repeats = [extract(_play(planned, args, RoundOff(k),
                                 f"spread: repeat {k} of {args.spread}, inputs perturbed by "
                                 f"{SIZE:g}"))
                   for k in range(1, args.spread + 1)]  # fmt: skip
        if repeats:
            document, notes = with_spread(document, repeats)
            document["made_from"]["spread"] = {"repeats": args.spread, "size": SIZE}
            for note in notes:
                print(f"warning: {note}", file=sys.stderr)
    document = signed_document(document)
    write_output(out, json.dumps(document, indent=2) + "\n", option="--out",
                 overwrite=args.overwrite)  # fmt: skip
    spread = f", {args.spread} perturbed repeats" if args.spread else ""
    print(f"wrote {len(document['measures'])} baseline measures{spread} to {args.out}")
    return 0


__all__ = ["register", "run_baseline", "run_check"]
