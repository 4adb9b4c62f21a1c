"""The stepping dance (the default refined dance): its time against the paper's pipeline, and
what it gives on the bundled clips and on variants generated here.

Run: ``python -m pytest bench/bench_stepping.py -o python_files='bench_*.py' -s``

- Speed: the stepping refinement (:func:`dancebench.stepping.refinement.refine_stepping`: the
  arms, the plan, the whole-body solve, the check, any fallback) on the bundled 14 s salsa
  against the paper's pipeline (``prepare_dance`` with ``--dance paper``: motion capture,
  meter, TGA, key-poses, Table 1, the trajectory), timed in the same run; the ratio is printed,
  stored and asserted (the issue's target: <= 4.5).
- Figures (printed, stored): per bundled clip and seeds 0-2, and per variant (time-warped
  0.8x / 1.25x, mirrored, other seeds), the plan's kept ratio, the danced eq. 16 total against
  the paper's adapted total, ``legs_motion_ratio``, the check's margins and the fallbacks.

Asserted on every case: the stepping dance passes its own check, or it fell back to the
standing dance, whose check passes (valid input always gives a dance that holds).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dancebench.data import clips
from dancebench.mocap.variants import mirrored, time_warped
from dancebench.run.pipeline import DanceInputs, prepare_dance
from dancebench.stepping.refinement import refine_stepping

SALSA = next(c for c in clips() if "salsa_lead" in c.name)


def test_stepping_refinement_against_the_paper_pipeline(benchmark):
    paper_s = []
    for _ in range(3):
        begin = time.perf_counter()
        dance = prepare_dance(DanceInputs(SALSA, dance="paper"))
        paper_s.append(time.perf_counter() - begin)
    duration = float(dance.motion.times[-1])

    def refinement():
        return refine_stepping(dance.retargeting.angles, dance.keyposes, dance.tga,
                               dance.meter, duration)  # fmt: skip

    result = benchmark.pedantic(refinement, rounds=3, iterations=1)
    refine_s = benchmark.stats.stats.median
    ratio = refine_s / float(np.median(paper_s))
    benchmark.extra_info.update({"paper_pipeline_s": float(np.median(paper_s)),
                                 "refinement_s": refine_s, "ratio": ratio,
                                 "fallbacks": list(result.fallbacks)})  # fmt: skip
    print(f"\nstepping refinement {refine_s:.2f} s, paper pipeline "
          f"{np.median(paper_s):.2f} s: ratio {ratio:.2f} (target <= 4.5), fallbacks "
          f"{list(result.fallbacks) or 'none'}")
    assert result.check is not None and result.check.ok
    assert ratio <= 4.5


def _figures(dance) -> dict:
    stepping = dance.stepping
    paper = float(np.mean([row["adapted"]["total"] for row in dance.table]))
    danced = float(np.mean(dance.danced_mm["total"]))
    from dancebench.retarget.leg_motion import legs_motion_ratio

    out = {"danced_total_mm": danced, "paper_adapted_total_mm": paper,
           "legs_motion_ratio": legs_motion_ratio(dance.trajectory.angles,
                                                  dance.paper_trajectory.angles),
           "fallbacks": list(stepping.fallbacks), "seconds": stepping.seconds}  # fmt: skip
    if stepping.dance is None:
        return out | {"ok": dance.refinement.check.ok, "kept_ratio": None, "steps": 0}
    check = stepping.check
    return out | {"ok": check.ok, "kept_ratio": stepping.dance.plan.kept_ratio,
                  "steps": len(stepping.dance.plan.steps),
                  "single_support": check.single_support_fraction,
                  "zmp_margin_mm": 1e3 * check.zmp_margin_m}  # fmt: skip


def _variant(clip, tmp_path, variant):
    text = clip.read_text()
    if variant == "mirrored":
        text = mirrored(text)
    elif variant.startswith("warp"):
        text = time_warped(text, float(variant[4:]))
    path = tmp_path / f"{clip.stem}_{variant}.bvh"
    path.write_text(text)
    return path


@pytest.mark.parametrize("variant", ["bundle", "warp0.8", "warp1.25", "mirrored"])
def test_stepping_figures(benchmark, variant, tmp_path):
    if variant == "bundle":
        cases = [(clip, seed) for clip in clips() for seed in range(3)]
    else:
        cases = [(_variant(clip, tmp_path, variant), 7) for clip in clips()]

    def run_all():
        return [(c.name, s, _figures(prepare_dance(DanceInputs(c, seed=s)))) for c, s in cases]

    rows = benchmark.pedantic(run_all, rounds=1, iterations=1)
    benchmark.extra_info["cases"] = [{"clip": n, "seed": s, **f} for n, s, f in rows]
    print()
    for name, seed, f in rows:
        kept = "-" if f["kept_ratio"] is None else f"{f['kept_ratio']:.2f}"
        print(f"{variant:8} {name[:30]:30} seed {seed}: steps {f['steps']:3d} kept {kept}, "
              f"danced {f['danced_total_mm']:6.0f} mm (paper {f['paper_adapted_total_mm']:6.0f})"
              f", legs {f['legs_motion_ratio']:.2f}, {f['seconds']:.1f} s, fallbacks "
              f"{f['fallbacks'] or 'none'}")
    assert all(f["ok"] for _, _, f in rows)
