"""Sweep throughput [cases/s]: the local pool on 2 workers against 1 (parallel efficiency), and
Ray against the local pool on the same machine.

Run: ``python -m pytest bench/bench_sweep.py -o python_files='bench_*.py' -s
--benchmark-json results/benchmarks/sweep.json`` (results/benchmarks/ is git-ignored).

Workload: ``CASES`` cases of the shortest bundled clip (one seed each) through all three
engines in kinematic mode, about 1.4 s each on one core (pipeline ~0.4 s, engines ~0.2 s,
the case's report ~0.6 s, the rest writing), written to a fresh folder every time. A sweep is
timed from the call to the last case written, summary left out (it is the same serial work
for every executor): the local pool's process start-up and imports count, as they do for a
user; a Ray instance is started once beforehand (its start-up, 3-8 s here, is printed, not
counted), but each of its workers imports dancebench on its first task.

The two sweeps compared run alternately, ``ROUNDS`` times, and the best of each is compared
(the machine is shared): the benchmark times the candidate, and its ``setup``, which
pytest-benchmark leaves out of its statistics, runs and times the reference just before.
"""

from __future__ import annotations

import itertools
import resource
import time

import pytest

from dancebench.commands.run import MODE_CHOICES
from dancebench.sweep.config import bundled_clip
from dancebench.sweep.definition import SweepDefinition
from dancebench.sweep.run import run_sweep

CASES = 6
ROUNDS = 3
WORKERS = 2  # the machine's cores
# On the shared 2-core machine this was written on, with the cores otherwise idle: efficiency
# 0.81-0.90 (a second worker's start-up costs ~1.5 s of CPU, 0.25 s a case over 6 cases) and
# Ray at 0.94-1.22x the local pool. While other jobs held a core the efficiency fell to
# 0.36-0.51 with the CPU per case unchanged: the floors hold on an otherwise idle machine only.
EFFICIENCY_FLOOR = 0.7
RAY_OVER_LOCAL_FLOOR = 0.7
_folders = itertools.count()
cpu_per_case: dict[tuple, list[float]] = {}


def definition() -> SweepDefinition:
    from dancebench.run.pipeline import DanceInputs

    clip = bundled_clip("cmu_05_03_modern_dance_cc")
    return SweepDefinition(clips=(DanceInputs(clip),), seeds=tuple(range(CASES)),
                           variabilities=(1.0,), backends=("pybullet", "mujoco", "dart"),
                           modes=MODE_CHOICES["kinematic"])  # fmt: skip


def children_cpu_s() -> float:
    """CPU seconds [s] of this process's finished children (the local pool's workers are
    joined at the end of a sweep; Ray's workers are not our children)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_sweep(tmp_path, executor: str, workers: int | None) -> float:
    """Wall seconds of one sweep of the workload into a fresh folder; the workers' CPU
    seconds per case go to ``cpu_per_case[(executor, workers)]``."""
    out = tmp_path / f"{executor}-{workers}-{next(_folders)}"
    cpu = children_cpu_s()
    started = time.perf_counter()
    outcome = run_sweep(definition(), out, executor=executor, workers=workers, summary=False)
    wall = time.perf_counter() - started
    assert outcome.count("ok") == CASES, outcome.states
    cpu_per_case.setdefault((executor, workers), []).append((children_cpu_s() - cpu) / CASES)
    return wall


def compare(benchmark, tmp_path, candidate: tuple, reference: tuple) -> tuple[float, float]:
    """Best wall seconds of the candidate sweep and of the reference, run alternately."""
    reference_s = []

    def run_reference():
        reference_s.append(timed_sweep(tmp_path, *reference))

    benchmark.pedantic(timed_sweep, args=(tmp_path, *candidate), setup=run_reference,
                       rounds=ROUNDS, iterations=1)  # fmt: skip
    return benchmark.stats.stats.min, min(reference_s)


def test_local_pool_parallel_efficiency_on_two_cores(benchmark, tmp_path):
    two_s, one_s = compare(benchmark, tmp_path, ("local", WORKERS), ("local", 1))
    speedup = one_s / two_s
    efficiency = speedup / WORKERS
    # CPU per case should be about the same for both: if the 2-worker sweep's wall time grows
    # and its CPU does not, the cores were busy with something else (the machine is shared).
    cpu_one, cpu_two = min(cpu_per_case[("local", 1)]), min(cpu_per_case[("local", WORKERS)])
    benchmark.extra_info.update(cases=CASES, one_worker_cases_per_s=CASES / one_s,
                                two_workers_cases_per_s=CASES / two_s, speedup=speedup,
                                parallel_efficiency=efficiency, one_worker_cpu_s_per_case=cpu_one,
                                two_workers_cpu_s_per_case=cpu_two)  # fmt: skip
    print(
        f"\nlocal pool, {CASES} cases: 1 worker {CASES / one_s:.2f} cases/s, {WORKERS} workers "
        f"{CASES / two_s:.2f} cases/s: speedup {speedup:.2f}, efficiency {efficiency:.2f} "
        f"(CPU per case {cpu_one:.2f} s and {cpu_two:.2f} s)"
    )
    assert efficiency >= EFFICIENCY_FLOOR


def test_ray_against_the_local_pool_on_this_machine(benchmark, tmp_path):
    ray = pytest.importorskip("ray")
    started = time.perf_counter()
    ray.init(num_cpus=WORKERS, include_dashboard=False)
    start_s = time.perf_counter() - started
    try:
        ray_s, local_s = compare(benchmark, tmp_path, ("ray", None), ("local", WORKERS))
    finally:
        ray.shutdown()
    ratio = local_s / ray_s  # Ray's cases/s over the local pool's
    benchmark.extra_info.update(cases=CASES, ray_start_s=start_s,
                                ray_cases_per_s=CASES / ray_s, local_cases_per_s=CASES / local_s,
                                ray_over_local=ratio)  # fmt: skip
    print(
        f"\n{CASES} cases on {WORKERS} CPUs: Ray {CASES / ray_s:.2f} cases/s, local pool "
        f"{CASES / local_s:.2f} cases/s: Ray at {ratio:.2f}x (Ray start-up {start_s:.1f} s, "
        "not counted)"
    )
    assert ratio >= RAY_OVER_LOCAL_FLOOR
