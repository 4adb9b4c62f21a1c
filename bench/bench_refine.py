"""The standing dance (``--dance standing``): its speed against the chain it replaces, and what
it gives, on variants. (The stepping dance, the default refined dance: bench_stepping.py.)

Run: ``python -m pytest bench/bench_refine.py -o python_files='bench_*.py' -s``

- Speed: the optimiser's warm start + :func:`dancebench.refine.dance.refine_dance` (as the
  pipeline runs them) on the bundled 14 s salsa against
  today's chain (``optimise_keyposes`` + ``refine_balance`` + ``repair_collisions`` through
  :func:`dancebench.refine.post_steps.refined_keyposes`), timed in the same run; the ratio is
  printed and stored (the issue's target: <= 3 s on one core for the refinement).
- Figures (printed, stored, not asserted): per bundled clip and seed 0-4, and per variant
  generated here (time-warped 0.8x / 1.25x by rewriting Frame Time, mirrored left-right, cut to
  3 s), the danced eq. 16 total against the paper's analytic adapted total,
  ``legs_motion_ratio``, the shrink the fallback needed and the check's margins.

Asserted: every refined dance passes its own 100 Hz check (``check.ok``), the property the
refinement promises on any input.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dancebench.data import clips
from dancebench.refine.dance import refine_dance
from dancebench.refine.post_steps import refined_keyposes
from dancebench.retarget.leg_motion import legs_motion_ratio
from dancebench.retarget.trajectory import keypose_trajectory
from dancebench.run.pipeline import DanceInputs, prepare_dance

SALSA = next(c for c in clips() if "salsa_lead" in c.name)


def test_refinement_speed_against_the_chain(benchmark):
    dance = prepare_dance(DanceInputs(SALSA, dance="paper", retarget="optimised"),
                          with_table=False)  # fmt: skip
    duration = float(dance.motion.times[-1])
    from dancebench.refine.optimise import optimise_keyposes

    begin = time.perf_counter()
    retargeting = optimise_keyposes(dance.keyposes, dance.meter, duration)
    try:
        refined_keyposes(retargeting.angles, dance.keyposes.points, dance.meter, duration,
                         balance=True)  # fmt: skip
    except Exception as error:  # the old chain's balance step may give up; time it anyway
        print(f"\nold chain: {type(error).__name__}: {error}")
    chain_s = time.perf_counter() - begin
    def refinement():  # what replaces the chain: the optimiser's warm start, then the solve
        warm = optimise_keyposes(dance.keyposes, dance.meter, duration)
        return refine_dance(warm.angles, dance.keyposes.points, dance.meter, duration)

    result = benchmark.pedantic(refinement, rounds=1, iterations=1)
    refine_s = benchmark.stats.stats.median
    benchmark.extra_info.update({"chain_s": chain_s, "refine_s": refine_s,
                                 "solve_s": result.seconds, "ratio": refine_s / chain_s})
    print(f"\noptimise + refine_dance {refine_s:.2f} s (the solve {result.seconds:.2f} s), "
          f"optimise + balance + repair {chain_s:.2f} s, ratio {refine_s / chain_s:.2f}")
    assert result.check.ok


def _warped(path, tmp_path, factor: float):
    text = path.read_text()
    import re

    frame = float(re.search(r"Frame Time:\s*([0-9.eE+-]+)", text).group(1))
    out = tmp_path / f"{path.stem}_warp{factor:g}.bvh"
    out.write_text(re.sub(r"Frame Time:\s*[0-9.eE+-]+", f"Frame Time: {frame * factor:.8f}",
                          text, count=1))  # fmt: skip
    return out


def _cut(path, tmp_path, seconds: float):
    import re

    head, motion = path.read_text().split("MOTION", 1)
    lines = motion.strip().splitlines()
    frame = float(re.search(r"Frame Time:\s*([0-9.eE+-]+)", motion).group(1))
    keep = int(seconds / frame)
    data = [ln for ln in lines[2:]][:keep]
    out = tmp_path / f"{path.stem}_cut.bvh"
    out.write_text(head + "MOTION\n" + f"Frames: {len(data)}\n" + lines[1] + "\n"
                   + "\n".join(data) + "\n")  # fmt: skip
    return out


def _figures(dance) -> dict:
    r = dance.refinement
    paper = np.mean([row["adapted"]["total"] for row in dance.table])
    danced = np.mean([row["danced"]["total"] for row in dance.table])
    ratio = legs_motion_ratio(dance.trajectory.angles, dance.paper_trajectory.angles)
    return {"danced_total_mm": float(danced), "paper_adapted_total_mm": float(paper),
            "legs_motion_ratio": ratio, "shrink": r.shrink, "seconds": r.seconds,
            "zmp_margin_mm": 1e3 * r.check.zmp_margin_m, "ok": r.check.ok}  # fmt: skip


@pytest.mark.parametrize("variant", ["bundle", "warp0.8", "warp1.25", "cut3s"])
def test_refined_figures(benchmark, variant, tmp_path):
    cases = []
    for clip in clips():
        if variant == "bundle":
            cases += [(clip, seed) for seed in range(5)]
        elif variant.startswith("warp"):
            cases.append((_warped(clip, tmp_path, float(variant[4:])), 0))
        else:
            cases.append((_cut(clip, tmp_path, 3.0), 0))

    def run_all():
        return [(c.name, s, _figures(prepare_dance(DanceInputs(c, seed=s, dance="standing"))))
                for c, s in cases]  # fmt: skip

    rows = benchmark.pedantic(run_all, rounds=1, iterations=1)
    benchmark.extra_info["cases"] = [{"clip": n, "seed": s, **f} for n, s, f in rows]
    print()
    for name, seed, f in rows:
        print(f"{variant:8} {name[:28]:28} seed {seed}: danced {f['danced_total_mm']:6.0f} mm "
              f"(paper {f['paper_adapted_total_mm']:6.0f}), legs {f['legs_motion_ratio']:.2f}, "
              f"shrink {f['shrink']:.2f}, ZMP margin {f['zmp_margin_mm']:.1f} mm, "
              f"{f['seconds']:.1f} s")
    assert all(f["ok"] for _, _, f in rows)


def test_trajectory_of_refined_keyposes_is_what_is_played():
    dance = prepare_dance(DanceInputs(SALSA), with_table=False)
    again = keypose_trajectory(dance.refinement.angles, dance.meter, float(dance.motion.times[-1]))
    for name, values in again.angles.items():
        np.testing.assert_array_equal(values, dance.trajectory.angles[name])
