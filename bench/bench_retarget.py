"""Retargeting throughput: :func:`dancebench.retarget.analytic.nao_angles` on a long trajectory,
against a per-frame loop in the same run.

Run: ``python -m pytest bench/bench_retarget.py -o python_files='bench_*.py' -s``

- Vectorised: one call on 1,000,000 frames (50 repeats of 20,000 random in-limit NAO poses
  from :func:`dancebench.robots.nao.labels.robot_points`; the extraction is data-independent
  in cost, so repeats do not flatter it).
- Loop: the same function called on one frame at a time, as a caller without batching would,
  over 2,000 of those frames. Both must give the same angles.

The issue asks for more than 1,000,000 frames/s on one core; that is asserted on the best of
the rounds (the machine is shared), and the loop ratio is printed and stored in the JSON.
"""

import math
import time

import numpy as np

from dancebench.retarget.analytic import RETARGETED_JOINTS, nao_angles
from dancebench.robots import nao
from dancebench.robots.nao.labels import robot_points

N_FRAMES = 1_000_000
N_DISTINCT = 20_000
N_LOOP = 2_000
TARGET_FRAMES_PER_S = 1e6


def trajectory() -> dict[str, np.ndarray]:
    points = robot_points(nao.sample_configurations(N_DISTINCT, seed=0))
    return {
        k: np.ascontiguousarray(np.tile(v, (N_FRAMES // N_DISTINCT, 1))) for k, v in points.items()
    }


def per_frame(points: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    rows = [nao_angles({k: v[i : i + 1] for k, v in points.items()}) for i in range(n)]
    return {j: np.concatenate([r[j] for r in rows]) for j in RETARGETED_JOINTS}


def test_retarget_throughput(benchmark):
    points = trajectory()
    angles = benchmark.pedantic(nao_angles, args=(points,), rounds=5, iterations=1, warmup_rounds=1)
    vector_s = benchmark.stats.stats.min
    loop_s = math.inf
    for _ in range(2):
        start = time.perf_counter()
        looped = per_frame(points, N_LOOP)
        loop_s = min(loop_s, time.perf_counter() - start)
    for j in RETARGETED_JOINTS:
        np.testing.assert_allclose(looped[j], angles[j][:N_LOOP], rtol=0, atol=1e-12)

    vector_rate, loop_rate = N_FRAMES / vector_s, N_LOOP / loop_s
    benchmark.extra_info.update(
        frames=N_FRAMES,
        vectorised_frames_per_s=vector_rate,
        vectorised_median_frames_per_s=N_FRAMES / benchmark.stats.stats.median,
        loop_frames_per_s=loop_rate,
        speedup=vector_rate / loop_rate,
    )
    print(
        f"\nnao_angles on {N_FRAMES:,} frames: vectorised {vector_rate:12,.0f} frames/s "
        f"(best of 5; median {N_FRAMES / benchmark.stats.stats.median:,.0f})\n"
        f"  per-frame loop {loop_rate:9,.0f} frames/s   speedup {vector_rate / loop_rate:,.0f}x"
    )
    assert vector_rate > TARGET_FRAMES_PER_S
    assert vector_rate / loop_rate > 100
