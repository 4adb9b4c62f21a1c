"""The robustness corpus (issue 12): every bundled clip x seeds 0-9 x {analytic, optimised,
optimised + balance (seed 0; 0-9 with DANCEBENCH_CORPUS=full, see BALANCE_SEEDS)} through the
pipeline, dances made here from the bundled clips
(time-warped x0.8 and x1.25 by rewriting the Frame Time, mirrored left <-> right, cut to the
first 3 s) too, and a sample of both through all three engines in both modes, as a user runs
them (``dancebench run``): no traceback, no backend failure, no exit 2, no case without a
complete result.

The pipeline cases run two at a time in forked processes (the machine's two cores); each
case is its own test, so a failure names its clip, seed and method. Balance refinement is the
costly method: see BALANCE_SEEDS.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import traceback
from pathlib import Path

import numpy as np
import pytest
from dance_variants import cut, mirrored, time_warped

from dancebench import backends
from dancebench.cli import main
from dancebench.data import clips
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.bvh import read_bvh
from dancebench.mocap.load import load_motion
from dancebench.run.pipeline import DanceInputs, prepare_dance

pytestmark = pytest.mark.slow

CLIPS = {c.stem: c for c in clips()}
SEEDS = range(10)
#: the paper's dance with each retargeting and post-step, and the default refined dance
METHODS = {
    "analytic": {"dance": "paper"},
    "optimised": {"dance": "paper", "retarget": "optimised"},
    "optimised+balance": {"dance": "paper", "retarget": "optimised", "balance": True},
    "refined": {"dance": "refined"},
}
#: the costly methods (5-60 s a case here, against 0.1-2 s for the others)
COSTLY = ("optimised+balance", "refined")
VARIANTS = {
    "x0.8": lambda clip, out: time_warped(clip, 0.8, out),
    "x1.25": lambda clip, out: time_warped(clip, 1.25, out),
    "mirrored": mirrored,
    "first3s": lambda clip, out: cut(clip, 3.0, out),
}
#: pipeline cases that fail because self-collision repair aborts when it cannot reach its
#: clearance (issue 12 item 4, owned by issue 13): (clip or variant, seed, method). Found by
#: the whole matrix (DANCEBENCH_CORPUS=full): "self-collision repair left key-poses [5]
#: colliding (19.0 mm deep)", exit 2. Not strict: when item 4 lands this reads XPASS.
ITEM_4 = {("cmu_61_05_salsa_follow-x1.25", 0, "optimised+balance")}

#: Balance refinement costs 5-60 s a case on this 2-core machine (against 0.1-2 s for the
#: others; the whole matrix took 36 min of CPU, 31 of them balancing): the suite balances
#: seed 0 of every clip and every variant but the time-warped salsas (14-17 s dances); with
#: DANCEBENCH_CORPUS=full it balances all of them, seeds 0-9 (about 15 more minutes).
FULL = os.environ.get("DANCEBENCH_CORPUS") == "full"
BALANCE_SEEDS = SEEDS if FULL else range(1)
LONG_VARIANTS = {f"{clip}-{kind}" for clip in CLIPS if "salsa" in clip
                 for kind in ("x0.8", "x1.25")}  # fmt: skip
BASE_CASES = [(clip, seed, method) for clip in CLIPS for seed in SEEDS for method in METHODS
              if method not in COSTLY or seed in BALANCE_SEEDS]  # fmt: skip
VARIANT_CASES = [(f"{clip}-{kind}", 0, method) for clip in CLIPS for kind in VARIANTS
                 for method in METHODS if FULL or method not in COSTLY
                 or f"{clip}-{kind}" not in LONG_VARIANTS]  # fmt: skip


def _param(case):
    marks = ([pytest.mark.xfail(reason="issue 12 item 4 (issue 13): self-collision repair "
                                "aborts instead of playing the best poses", strict=False)]
             if case in ITEM_4 else [])  # fmt: skip
    return pytest.param(case, id="-".join(map(str, case)), marks=marks)


@pytest.fixture(scope="module")
def variant_files(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("variants")
    return {f"{stem}-{kind}": make(path, folder / f"{stem}-{kind}.bvh")
            for stem, path in CLIPS.items() for kind, make in VARIANTS.items()}  # fmt: skip


def _clip_path(name: str, variant_files) -> Path:
    return CLIPS[name] if name in CLIPS else variant_files[name]


def _prepare(job) -> str | None:
    """A pipeline case in a worker: None, or the traceback of what it raised."""
    path, seed, method = job
    try:
        dance = prepare_dance(DanceInputs(Path(path), seed=seed, **METHODS[method]),
                              with_table=False)  # fmt: skip
        angles = np.stack(list(dance.trajectory.angles.values()))
        if not np.isfinite(angles).all():
            return "non-finite joint angles in the trajectory"
    except Exception:
        return traceback.format_exc()
    return None


@pytest.fixture(scope="module")
def pipeline_outcomes(variant_files) -> dict[tuple, str | None]:
    cases = BASE_CASES + VARIANT_CASES
    jobs = [(str(_clip_path(c, variant_files)), s, m) for c, s, m in cases]
    # Heaviest first (balance), so the two workers finish together.
    order = sorted(range(len(jobs)), key=lambda k: jobs[k][2] not in COSTLY)
    with multiprocessing.get_context("fork").Pool(2) as pool:
        outcomes = pool.map(_prepare, [jobs[k] for k in order], chunksize=1)
    return {cases[k]: outcome for k, outcome in zip(order, outcomes, strict=True)}


@pytest.mark.parametrize("case", [_param(c) for c in BASE_CASES + VARIANT_CASES])
def test_pipeline_gives_a_dance(pipeline_outcomes, case):
    assert pipeline_outcomes[case] is None, pipeline_outcomes[case]


def test_the_variants_are_what_they_say(variant_files):
    """Mirrored: the left hand dances the right hand's path, reflected through the body's
    sagittal plane (y is the hip line); warped: the same frames over a scaled duration; cut:
    the first 3 s of the frames."""
    for stem, path in CLIPS.items():
        original = load_motion(path, trim_frames="auto")
        points = to_body_frame(body_points(original))
        mirror = to_body_frame(body_points(load_motion(variant_files[f"{stem}-mirrored"],
                                                       trim_frames="auto")))  # fmt: skip
        reflect = np.array([1.0, -1.0, 1.0])
        for left, right in (("LHND", "RHND"), ("LFOOT", "RFOOT"), ("LKNEE", "RKNEE")):
            np.testing.assert_allclose(mirror[left], points[right] * reflect, atol=1e-6)
            np.testing.assert_allclose(mirror[right], points[left] * reflect, atol=1e-6)
        for kind, factor in (("x0.8", 0.8), ("x1.25", 1.25)):
            warped = load_motion(variant_files[f"{stem}-{kind}"], trim_frames="auto")
            assert warped.n_frames == original.n_frames
            # the file says 0.016667 s, read as 60 fps; the warped rate is not snapped
            assert warped.duration_s == pytest.approx(original.duration_s * factor, rel=1e-4)
        whole, first = read_bvh(path), read_bvh(variant_files[f"{stem}-first3s"])
        assert len(first.motion) == int(np.floor(3.0 / whole.frame_time)) + 1
        np.testing.assert_allclose(first.motion, whole.motion[: len(first.motion)], atol=1e-6)


#: through all three engines in both modes: a sample of the corpus, short dances mostly
ENGINE_CASES = [
    ("cmu_05_03_modern_dance_cc", 3, "analytic"),
    ("cmu_05_03_modern_dance_cc", 7, "optimised+balance"),
    ("cmu_05_03_modern_dance_cc-x1.25", 0, "optimised"),
    ("cmu_05_03_modern_dance_cc-mirrored", 0, "optimised+balance"),
    ("cmu_05_03_modern_dance_cc-x0.8", 0, "analytic"),
    ("cmu_61_05_salsa_follow-first3s", 0, "optimised"),
    ("cmu_60_05_salsa_lead-first3s", 0, "analytic"),
    ("cmu_61_05_salsa_follow-mirrored", 0, "refined"),
    ("cmu_05_03_modern_dance_cc-x1.25", 0, "refined"),
]


@pytest.mark.parametrize("case", [_param(c) for c in ENGINE_CASES])
def test_engines_give_a_complete_result(variant_files, tmp_path, capsys, case):
    name, seed, method = case
    available = [n for n, reason in backends.available().items() if reason is None]
    assert available == list(backends.NAMES)  # CI installs all three
    options = {"analytic": ["--dance", "paper"],
               "optimised": ["--dance", "paper", "--retarget", "optimised"],
               "optimised+balance": ["--dance", "paper", "--retarget", "optimised", "--balance"],
               "refined": []}[method]  # fmt: skip
    out = tmp_path / "run"
    code = main(["run", "--mocap", str(_clip_path(name, variant_files)), "--seed", str(seed),
                 *options, "--out", str(out), "--quiet", "--jobs", "2"])  # fmt: skip
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    metrics = json.loads((out / "metrics.json").read_text())
    for backend, result in metrics["backends"].items():
        assert result["status"] == "ok", (backend, result["reason"])
        for mode in ("kinematic", "dynamic"):
            block, samples = result[mode], metrics["trajectory"]["samples"]
            stopped = block.get("stopped_after_fall_s")
            if stopped is None:
                assert block["frames"] == samples, (backend, mode)
            else:  # a dynamic replay ends 1 s after a fall: complete, not cut short
                assert mode == "dynamic" and block["balance"]["fell"], (backend, mode)
                assert stopped == pytest.approx(block["balance"]["fall_time_s"] + 1.0, abs=0.02)
                assert block["frames"] < samples, (backend, mode)
    assert {"trajectory.csv", "series.npz", "report.html"} <= {p.name for p in out.iterdir()}
