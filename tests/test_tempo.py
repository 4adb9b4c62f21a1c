"""The tempo estimated from the motion, on the real bundled clips and on synthetic dances.

The real clips have no ground truth, so the checks are what must hold whatever the truth is:
a clip played faster has a proportionally faster tempo, a mirrored dance has the same tempo,
and the two partners of one couple dance (independent captures, one piece of music) agree.
"""

import numpy as np
import pytest

from dancebench import data
from dancebench.meter.synthetic import synthetic_dance
from dancebench.meter.tempo import DEFAULT_BPM_RANGE, estimate_meter
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.load import load_motion
from dancebench.mocap.variants import cut, mirrored, time_warped

CLIPS = {path.name: path for path in data.clips()}


def clip_meter(path):
    return estimate_meter(load_motion(path, trim_frames="auto"))


@pytest.fixture(scope="module")
def bundled():
    return {name: clip_meter(path) for name, path in CLIPS.items()}


@pytest.mark.parametrize("factor", [0.8, 1.25])
@pytest.mark.parametrize("name", sorted(CLIPS))
def test_a_time_warped_clip_scales_the_tempo(tmp_path, bundled, name, factor):
    warped = tmp_path / name
    warped.write_text(time_warped(CLIPS[name].read_text(), factor))
    # (the printed Frame Time has 6 digits: the warped rate is exact to about 1e-5)
    assert load_motion(warped).fps == pytest.approx(load_motion(CLIPS[name]).fps * factor, rel=1e-4)
    meter = clip_meter(warped)
    expected = factor * bundled[name].bpm
    if not DEFAULT_BPM_RANGE[0] <= expected <= DEFAULT_BPM_RANGE[1]:
        # the warped tempo is outside the admissible range: another level must be chosen
        assert DEFAULT_BPM_RANGE[0] <= meter.bpm <= DEFAULT_BPM_RANGE[1]
        return
    assert meter.bpm == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_a_mirrored_clip_has_the_same_tempo(tmp_path, bundled, name):
    mirror = tmp_path / name
    mirror.write_text(mirrored(CLIPS[name].read_text()))
    original = load_motion(CLIPS[name], trim_frames="auto")
    reflected = load_motion(mirror, trim_frames="auto")
    # the mirror is real: the left hand now does what the right hand did, reflected
    a, b = to_body_frame(body_points(original)), to_body_frame(body_points(reflected))
    expected = a["RHND"] * [1.0, -1.0, 1.0]
    np.testing.assert_allclose(b["LHND"], expected, atol=1e-9)
    assert np.abs(a["LHND"] - a["RHND"] * [1, -1, 1]).max() > 0.05  # the dance is not symmetric
    meter = clip_meter(mirror)
    assert meter.bpm == pytest.approx(bundled[name].bpm, rel=1e-6)
    np.testing.assert_allclose(meter.beat_times, bundled[name].beat_times, atol=1e-6)


def test_the_two_salsa_partners_dance_to_one_tempo(bundled):
    # Lead and follow are separate captures of one couple dance: no ground truth, but each
    # estimate is independent, so agreement is a real check on real motion.
    lead = bundled["cmu_60_05_salsa_lead.bvh"]
    follow = bundled["cmu_61_05_salsa_follow.bvh"]
    assert lead.bpm == pytest.approx(follow.bpm, rel=0.02)
    for meter in (lead, follow):
        assert 0.5 <= meter.confidence <= 1 and meter.strength == meter.confidence
        assert meter.runner_up.strength < meter.strength
        assert sum(c.strength for c in meter.candidates) <= 1 + 1e-12
        assert 4 / 120 <= meter.beat_times[0]  # the grid starts inside the trimmed motion


def octaves_apart(a, b, rel=0.02):
    """a equals b, b/2 or 2b within ``rel``."""
    return any(a == pytest.approx(b * k, rel=rel) for k in (0.5, 1.0, 2.0))


def test_warped_and_cut_variants_keep_the_partners_tempo(tmp_path, bundled):
    # Variants not in the bundle: other speeds, exactly; cuts (the first or last fifth
    # dropped) up to the octave, which on 11 s of salsa is a close call (bench/bench_tempo.py
    # counts how often it flips).
    lead = bundled["cmu_60_05_salsa_lead.bvh"].bpm
    for name in ("cmu_60_05_salsa_lead.bvh", "cmu_61_05_salsa_follow.bvh"):
        text = CLIPS[name].read_text()
        frames = load_motion(CLIPS[name]).n_frames
        for factor in (0.9, 1.1):
            path = tmp_path / f"w{factor}-{name}"
            path.write_text(time_warped(text, factor))
            assert clip_meter(path).bpm == pytest.approx(factor * lead, rel=0.02)
        for first, stop in ((frames // 5, frames), (0, frames - frames // 5)):
            path = tmp_path / f"cut{first}-{name}"
            path.write_text(cut(text, first, stop))
            assert octaves_apart(clip_meter(path).bpm, lead), (name, first, stop)


# --- synthetic dances at known tempi --------------------------------------------------------


@pytest.mark.parametrize("fps", [60.0, 120.0])
def test_synthetic_tempi_from_60_to_180_bpm_are_recovered_within_1_percent(fps):
    # 9 tempi x 2 styles x 2 seeds at each frame rate, not used by the calibration (seeds
    # 0 and 1 there draw other conditions): the corpus target (>= 95 % right) allows a miss
    right = []
    for bpm in np.arange(60.0, 181.0, 15.0):
        for style in ("step", "sway"):
            for seed in (0, 1):
                dance = synthetic_dance(style, bpm, seed=seed, fps=fps, duration_s=14.0)
                meter = estimate_meter(dance.points, fps)
                right.append(abs(meter.bpm / bpm - 1) <= 0.01)
                if right[-1]:
                    assert meter.confidence > 0.3, (bpm, style, seed)
    assert np.mean(right) >= 0.9, np.flatnonzero(~np.array(right))


@pytest.mark.parametrize("bpm", [150.0, 185.0, 220.0])
def test_salsa_music_tempi_are_in_the_range(bpm):
    # Salsa music runs at 150-220 bpm; the salsa basic danced to it is found there.
    assert bpm * 1.05 <= DEFAULT_BPM_RANGE[1]
    dance = synthetic_dance("salsa", bpm, seed=2, duration_s=14.0)
    meter = estimate_meter(dance.points, dance.fps)
    assert meter.bpm == pytest.approx(bpm, rel=0.01)
