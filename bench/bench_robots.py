"""A sweep over the three robots: each robot's time against the NAO-only sweep's.

Run: ``python -m pytest bench/bench_robots.py -o python_files='bench_*.py' -s
--benchmark-json results/benchmarks/robots.json`` (results/benchmarks/ is git-ignored).

Workload (issue 24's): every bundled clip x two seeds, all three engines in both modes, on
the local pool's 2 workers (the machine's cores), once with NAO alone and once with OP3 and
G1; each case's wall time is its own (the case's ``timings.wall_s``), so a robot's time is
the sum over its cases whatever ran beside it. The target: each robot's sweep time within
3x NAO's, measured in the same run (the machine is shared; absolute times are printed, never
asserted).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from dancebench.data import clips
from dancebench.run.benchmark import MODE_CHOICES
from dancebench.run.pipeline import DanceInputs
from dancebench.sweep.definition import SweepDefinition
from dancebench.sweep.run import run_sweep

SEEDS = (0, 1)
WORKERS = 2
TARGET = 3.0  #: a robot's sweep time over NAO's


def definition(robots: tuple[str, ...]) -> SweepDefinition:
    return SweepDefinition(clips=tuple(DanceInputs(p.resolve()) for p in clips()), seeds=SEEDS,
                           variabilities=(1.0,), backends=("pybullet", "mujoco", "dart"),
                           modes=MODE_CHOICES["both"], robots=robots)  # fmt: skip


def case_seconds(out: Path) -> dict[str, float]:
    """{robot: summed wall time [s] of its cases} of a finished sweep folder."""
    totals: dict[str, float] = {}
    for path in out.rglob("metrics.json"):
        metrics = json.loads(path.read_text())
        robot = metrics["inputs"].get("robot", "nao")
        totals[robot] = totals.get(robot, 0.0) + float(metrics["timings"]["wall_s"])
    return totals


def test_each_robot_s_sweep_within_three_times_nao_s(benchmark, tmp_path):
    walls = {}

    def sweep(robots):
        out = tmp_path / "-".join(robots)
        started = time.perf_counter()
        outcome = run_sweep(definition(robots), out, executor="local", workers=WORKERS,
                            summary=False)  # fmt: skip
        walls[robots] = time.perf_counter() - started
        assert outcome.count("ok") == len(definition(robots).cases()), outcome.states
        return out

    nao_out = sweep(("nao",))
    others_out = benchmark.pedantic(sweep, args=(("op3", "g1"),), rounds=1, iterations=1)
    seconds = case_seconds(nao_out) | case_seconds(others_out)
    ratios = {robot: seconds[robot] / seconds["nao"] for robot in ("op3", "g1")}
    benchmark.extra_info.update(case_seconds=seconds, ratios=ratios,
                                sweep_wall_s={"+".join(k): v for k, v in walls.items()})
    times = ", ".join(f"{k} {v:.0f}" for k, v in seconds.items())
    over = ", ".join(f"{k} {v:.2f}" for k, v in ratios.items())
    print(f"\ncases' wall time per robot [s]: {times}; over NAO's: {over} (target <= {TARGET:g})")
    assert all(ratio <= TARGET for ratio in ratios.values()), ratios
