"""``dancebench run``: the main job. One dance through every backend, measured and reported.

With no arguments: the bundled CMU salsa lead, meter estimated from the motion, seed 0,
every available backend, kinematic and dynamic mode, results in a new folder under
./results/.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from dancebench.commands.options import add_dance_options, add_overwrite_option, writable_folder
from dancebench.common.errors import DanceBenchError
from dancebench.run.choices import MODE_CHOICES
from dancebench.run.inputs import backend_names, dance_inputs


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "run",
        help="retarget a dance and measure it in every engine (the main job)",
        description=__doc__.split("\n\n", 1)[1],
    )
    add_dance_options(parser)
    add_engine_options(parser)
    parser.add_argument("--out", metavar="DIR", help="results folder (default: a new one under "
                        "./results/); an earlier dancebench result there needs --overwrite, "
                        "anything else there is never replaced")  # fmt: skip
    add_overwrite_option(parser, "--out's results folder")
    parser.set_defaults(func=run)


def add_verbosity_options(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet`` (no progress output) and ``-v/--verbose`` (more of it in logs)."""
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    loud.add_argument("-v", "--verbose", action="store_true",
                      help="more progress lines where stderr is not a terminal (every tenth, "
                      "not every quarter)")  # fmt: skip


def progress_for(args: argparse.Namespace):
    """The :class:`dancebench.common.progress.Progress` that ``-q``/``-v`` ask for."""
    from dancebench.common.progress import Progress

    return Progress(quiet=getattr(args, "quiet", False), verbose=getattr(args, "verbose", False))


def add_engine_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--backends", metavar="LIST",
        help="comma-separated backends (default: pybullet,mujoco,dart)",
    )  # fmt: skip
    parser.add_argument("--mode", choices=tuple(MODE_CHOICES), default="both",
                        help="kinematic, dynamic or both (default both)")  # fmt: skip
    add_verbosity_options(parser)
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


def default_out_dir(mocap: Path, seed: int, root: Path = Path("results")) -> Path:
    """A new folder ``<root>/<clip>-seed<N>-<UTC time>[-k]``, made here, empty: making it
    reserves the name, so two runs started in the same second get different folders."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = root / f"{mocap.stem}-seed{seed}-{stamp}"
    root.mkdir(parents=True, exist_ok=True)
    out, k = base, 1
    while True:
        try:
            out.mkdir()
            return out
        except FileExistsError:
            out, k = Path(f"{base}-{k}"), k + 1


def out_folder(args: argparse.Namespace, inputs) -> tuple[Path, bool]:
    """``--out`` checked before any work (refused: empty, not writable, a place dancebench
    never writes into, or what is there may not be replaced: see
    :mod:`dancebench.common.ownership`), or a new default folder; and whether it was made
    here (then an interrupted run removes it again)."""
    from dancebench.common.ownership import check_output_folder

    if args.out is None:
        return default_out_dir(inputs.mocap, inputs.seed), True
    out = writable_folder("--out", args.out)
    check_output_folder(out, "--out", args.overwrite, "run")
    return out, False


def run(args: argparse.Namespace) -> int:
    from dancebench.common.atomic import reserved_folder
    from dancebench.report.results_folder import write_results
    from dancebench.run.benchmark import run_benchmark

    started = time.perf_counter()
    inputs = dance_inputs(args)
    names = backend_names(args.backends)
    jobs = jobs_option(args)
    out, made = out_folder(args, inputs)
    try:
        with reserved_folder(out, kind="run", overwrite=args.overwrite) as run_id:
            progress = progress_for(args)
            result = run_benchmark(inputs, names, MODE_CHOICES[args.mode], progress=progress,
                                   jobs=jobs)  # fmt: skip
            progress.step(f"writing {out}")
            write_results(result, out, started=started, overwrite=args.overwrite,
                          run_id=run_id)  # fmt: skip
    except BaseException:
        if made:  # the reserved default folder, still empty: nothing of this run is left
            with contextlib.suppress(OSError):
                out.rmdir()
                out.parent.rmdir()  # ./results/ too, if this run made it (empty)
        raise
    from dancebench.run.warnings import warning_lines

    for line in warning_lines(result.metrics.get("warnings") or []):
        print(line, file=sys.stderr)  # warnings go to stderr, the summary to stdout
    print(summary(result.metrics, out))
    failed = [n for n, r in result.metrics["backends"].items() if r["status"] == "failed"]
    return EXIT_BACKEND_FAILED if failed else 0


def dynamic_summary(block: dict) -> str:
    """A dynamic run's CoP margin, foot slip, turn and touchdowns, for the summary line."""
    balance, steps = block.get("balance") or {}, block.get("steps") or {}
    parts = []
    if balance.get("cop_margin_min_mm") is not None:
        parts.append(f"CoP margin {balance['cop_margin_min_mm']:.1f} mm")
    slip = [v for v in (balance.get("foot_slip_max_mm") or {}).values() if v is not None]
    if slip:
        parts.append(f"slip {max(slip):.1f} mm")
    if isinstance(balance.get("yaw_drift_deg"), float):
        parts.append(f"turned {balance['yaw_drift_deg']:+.1f} deg")
    if steps.get("touchdowns"):
        parts.append(f"{steps['touchdowns']} touchdowns (timing <= "
                     f"{steps['timing_error_ms_max']:.0f} ms, placement <= "
                     f"{steps['placement_error_mm_max']:.1f} mm)")  # fmt: skip
    return (" (" + ", ".join(parts) + ")") if parts else ""


#: a backend failed: its results so far and the other backends' are written (README: exit codes)
EXIT_BACKEND_FAILED = 1


def summary(metrics: dict, out: Path) -> str:
    """A few lines a person reads at the end of a run (its warnings are printed apart, on
    stderr)."""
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
            pose = block.get("pose")
            text = (f"{mode} eq16 total {pose['eq16_mean_mm']['total']:.1f} mm" if pose
                    else f"{mode}: no upright frame to measure")  # fmt: skip
            if mode == "dynamic":
                balance = block["balance"]
                if not balance["fell"]:
                    text += ", stood"
                elif balance["fall_time_s"] == 0.0:
                    text += ", fell while settling into the first pose"
                else:
                    text += f", fell at {balance['fall_time_s']:.2f} s"
                text += dynamic_summary(block)
            parts.append(text)
        lines.append(f"  {name:<9} ok: " + "; ".join(parts))
    if any(r.get("dynamic", {}).get("balance", {}).get("fell") for r in metrics["backends"].values()
           if r["status"] == "ok") and not metrics["inputs"].get("balance") \
            and metrics["inputs"].get("dance") == "paper":  # fmt: skip
        lines.append("  (the paper leaves balance out of scope; the default --dance refined "
                     "makes the dance balance-safe)")  # fmt: skip
    trajectory = metrics.get("trajectory") or {}
    ratio = trajectory.get("legs_motion_ratio")
    steps = trajectory.get("steps")
    if isinstance(steps, dict):
        kept = steps.get("kept_ratio")
        lines.append(f"  steps: {len(steps.get('list') or [])} planned, "
                     f"{steps['planned']} of the dancer's {steps['human']} support changes kept"
                     + (f" ({100 * kept:.0f} %)" if isinstance(kept, float) else "")
                     + f", {steps['merged']} merged, {steps.get('held', 0)} held")  # fmt: skip
    if metrics["inputs"].get("dance") in ("refined", "standing") and isinstance(ratio, float):
        lines.append(f"  the {metrics['inputs']['dance']} dance's legs move {100 * ratio:.0f} % "
                     "as much as the paper's (legs_motion_ratio)")  # fmt: skip
    timings = metrics["timings"]
    if timings.get("wall_over_engine_step"):
        lines.append(f"  wall {timings['wall_s']:.1f} s = {timings['wall_over_engine_step']:.2f}"
                     f" x the engines' own step time ({timings['engine_step_s']:.1f} s"
                     + (", engines that completed" if timings.get("failed_engine_s") else "")
                     + ")")
    return "\n".join(lines)
