"""Optimised retargeting speed: time per key-pose, and per second of trajectory.

Run: ``python -m pytest bench/bench_optimise.py -o python_files='bench_*.py' -s``

- Per key-pose: :func:`dancebench.refine.optimise.optimise_keyposes` on the default clip's
  eight key-poses (cyclic, velocity limits at its quarter-beat), and mink
  (:mod:`dancebench.refine.ik_peer`) on the same poses in the same run, for scale.
- Per trajectory second: a dance whose every bar has fresh key-poses (seeds 0-15 of the same
  TGA: 128 distinct key-poses, one chain with the velocity limits between neighbours), solved
  in one call. Its key-poses come every quarter-beat, so one trajectory second holds
  ``4 bpm / 60`` of them; the time per trajectory second is the solve's time over the chain's
  duration.

Asserted (ratios within one run): the 128-pose chain costs at most twice as much per pose as
the 8-pose bar, i.e. the one-call solve scales linearly in the poses. Absolute times are
printed and stored in the JSON (measured on a shared 2-core machine: 40-80 ms per key-pose
for the bar, 30-35 ms in the chain, 0.15-0.2 s per trajectory second at 81.5 bpm).
"""

import numpy as np
import pytest

from dancebench.data import default_clip
from dancebench.keyposes.adapt import adapt_to_nao
from dancebench.refine.optimise import keypose_spacing, optimise_keyposes, optimise_points
from dancebench.run.pipeline import DanceInputs, prepare_dance

BARS = 16


@pytest.fixture(scope="module")
def dance():
    return prepare_dance(DanceInputs(default_clip()), with_table=False)


def test_time_per_keypose(benchmark, dance):
    duration = float(dance.motion.times[-1])
    result = benchmark.pedantic(
        optimise_keyposes, args=(dance.keyposes, dance.meter, duration), rounds=5, iterations=1
    )
    per_pose = benchmark.stats.stats.median / result.n_poses
    extra = {"keyposes": result.n_poses, "median_s_per_keypose": per_pose}
    try:
        from dancebench.refine.ik_peer import MinkRetargeter

        peer = MinkRetargeter().retarget(dance.keyposes.points)
        extra["mink_s_per_keypose"] = peer.seconds_per_pose
    except ImportError:
        pass
    benchmark.extra_info.update(extra)
    print(f"\noptimised retargeting: {1e3 * per_pose:.1f} ms per key-pose (median of 5)"
          + (f"; mink {1e3 * extra['mink_s_per_keypose']:.1f} ms" if "mink_s_per_keypose"
             in extra else ""))  # fmt: skip
    assert np.all(np.isfinite(result.eq16_mm["total"]))


def test_time_per_trajectory_second(benchmark, dance):
    poses = [adapt_to_nao(dance.tga, dance.human_lengths, seed).points for seed in range(BARS)]
    chain = {k: np.concatenate([p[k] for p in poses]) for k in poses[0]}
    spacing = float(keypose_spacing(dance.meter, float(dance.motion.times[-1])).min())
    n = len(chain["CHIP"])

    def solve():
        return optimise_points(chain, spacing_s=spacing, cyclic=False)

    result = benchmark.pedantic(solve, rounds=3, iterations=1)
    seconds = benchmark.stats.stats.median
    per_trajectory_second = seconds / (n * spacing)
    one_bar = {k: v[:8] for k, v in chain.items()}
    bars = [optimise_points(one_bar, spacing_s=spacing, cyclic=True) for _ in range(3)]
    bar_per_pose = min(b.seconds_per_pose for b in bars)
    benchmark.extra_info.update(
        keyposes=n,
        trajectory_s=n * spacing,
        s_per_trajectory_second=per_trajectory_second,
        s_per_keypose=seconds / n,
        bar_s_per_keypose=bar_per_pose,
    )
    print(
        f"\n{n} distinct key-poses ({n * spacing:.1f} s of dance at {60 / (4 * spacing):.1f} bpm):"
        f" {seconds:.2f} s, {1e3 * seconds / n:.1f} ms per key-pose, "
        f"{per_trajectory_second:.3f} s per trajectory second; one bar: "
        f"{1e3 * bar_per_pose:.1f} ms per key-pose"
    )
    assert result.n_poses == n and bars[0].n_poses == 8
    assert seconds / n <= 2.0 * bar_per_pose
