"""``dancebench run``: the main job. One dance through every backend, measured and reported.

With no arguments: the bundled CMU salsa lead, meter estimated from the motion, seed 0,
every available backend, kinematic and dynamic mode, results in a new folder under
./results/.
"""

from __future__ import annotations

import argparse
import time
from datetime import UTC, datetime
from pathlib import Path

from dancebench.commands.options import add_dance_options, writable_folder
from dancebench.common.errors import DanceBenchError
from dancebench.run.benchmark import MODE_CHOICES
from dancebench.run.inputs import backend_names, dance_inputs


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "run",
        help="retarget a dance and measure it in every engine (the main job)",
        description=__doc__.split("\n\n", 1)[1],
    )
    add_dance_options(parser)
    add_engine_options(parser)
    parser.add_argument("--out", metavar="DIR", help="results folder (default: a new one "
                        "under ./results/)")  # fmt: skip
    parser.set_defaults(func=run)


def add_engine_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--backends", metavar="LIST",
        help="comma-separated backends (default: pybullet,mujoco,dart)",
    )  # fmt: skip
    parser.add_argument("--mode", choices=tuple(MODE_CHOICES), default="both",
                        help="kinematic, dynamic or both (default both)")  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="engines played at once, one process each (default: the "
                        "number of cores)")  # fmt: skip


def jobs_option(args: argparse.Namespace) -> int:
    """``--jobs``, checked; default the machine's cores."""
    import os

    if args.jobs is None:
        return os.cpu_count() or 1
    if args.jobs < 1:
        raise DanceBenchError(f"--jobs must be at least 1, got {args.jobs}")
    return args.jobs


def default_out_dir(mocap: Path, seed: int) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = Path("results") / f"{mocap.stem}-seed{seed}-{stamp}"
    out, k = base, 1
    while out.exists():
        out, k = Path(f"{base}-{k}"), k + 1
    return out


def run(args: argparse.Namespace) -> int:
    from dancebench.common.progress import Progress
    from dancebench.report.results_folder import write_results
    from dancebench.run.benchmark import run_benchmark

    started = time.perf_counter()
    inputs = dance_inputs(args)
    names = backend_names(args.backends)
    jobs = jobs_option(args)
    out = writable_folder("--out", args.out) if args.out else default_out_dir(
        inputs.mocap, inputs.seed)
    progress = Progress(quiet=args.quiet)
    result = run_benchmark(inputs, names, MODE_CHOICES[args.mode], progress=progress,
                           jobs=jobs)  # fmt: skip
    progress.step(f"writing {out}")
    write_results(result, out, started=started)
    print(summary(result.metrics, out))
    return 0


def summary(metrics: dict, out: Path) -> str:
    """A few lines a person reads at the end of a run."""
    lines = [f"results: {out}"]
    for name, result in metrics["backends"].items():
        if result["status"] != "ok":
            lines.append(f"  {name:<9} {result['status']}: {result['reason']}")
            continue
        parts = []
        for mode in ("kinematic", "dynamic"):
            block = result.get(mode)
            if not block:
                continue
            pose = block["pose"]
            text = f"{mode} eq16 total {pose['eq16_mean_mm']['total']:.1f} mm"
            if mode == "dynamic":
                balance = block["balance"]
                if not balance["fell"]:
                    text += ", stood"
                elif balance["fall_time_s"] == 0.0:
                    text += ", fell while settling into the first pose"
                else:
                    text += f", fell at {balance['fall_time_s']:.2f} s"
            parts.append(text)
        lines.append(f"  {name:<9} ok: " + "; ".join(parts))
    if any(r.get("dynamic", {}).get("balance", {}).get("fell") for r in metrics["backends"].values()
           if r["status"] == "ok") and not metrics["inputs"].get("balance") \
            and metrics["inputs"].get("dance") == "paper":  # fmt: skip
        lines.append("  (the paper leaves balance out of scope; the default --dance refined "
                     "makes the dance balance-safe)")  # fmt: skip
    timings = metrics["timings"]
    if timings.get("wall_over_engine_step"):
        lines.append(f"  wall {timings['wall_s']:.1f} s = {timings['wall_over_engine_step']:.2f}"
                     f" x the engines' own step time ({timings['engine_step_s']:.1f} s)")
    return "\n".join(lines)
