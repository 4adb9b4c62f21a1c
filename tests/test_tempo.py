"""The tempo estimated from the motion, on the real bundled clips and on synthetic dances.

The real clips have no ground truth, so the checks are what must hold whatever the truth is:
a clip played faster has a proportionally faster tempo, a mirrored dance has the same tempo,
and the two partners of one couple dance (independent captures, one piece of music) agree.
"""

import numpy as np
import pytest

from dancebench import data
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
    assert meter.bpm == pytest.approx(factor * bundled[name].bpm, rel=0.02)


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
        assert 0 <= meter.confidence <= 1 and 0 < meter.strength <= 1
        ratio = meter.runner_up.bpm / meter.bpm
        assert ratio == pytest.approx(0.5, rel=0.02) or ratio == pytest.approx(2, rel=0.02)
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


def swaying(bpm, fps, seconds=12.0, first_beat=0.3, seed=0):
    """Points swaying over a 2-beat bar and bouncing every beat: they stop on each beat, and
    the speed peaks twice per beat (its spectrum is strongest at twice the tempo)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fps)) / fps
    u = (t - first_beat) * bpm / 60
    points = np.zeros((t.size, 10, 3))
    points[:, :, 0] = rng.uniform(-0.3, 0.3, 10)
    points[:, :, 1] = rng.uniform(0.02, 0.08, 10) * np.cos(np.pi * u)[:, None]
    points[:, :, 2] = -rng.uniform(0.01, 0.04, 10) * np.cos(2 * np.pi * u)[:, None]
    return points + 0.001 * rng.standard_normal(points.shape)


def stepping(bpm, fps, seconds=14.0, first_beat=0.2, seed=0):
    """Feet that step on alternate beats (a quick lift between beats) under arms that swing
    once a bar, with a beat-to-beat timing jitter of 1 % and sensor noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fps)) / fps
    beat = 60 / bpm
    onsets = first_beat + beat * np.arange(-1, int(seconds / beat) + 2)
    onsets = onsets + rng.normal(scale=0.01 * beat, size=onsets.size)
    points = np.zeros((t.size, 4, 3))
    for k, onset in enumerate(onsets):
        foot = k % 2
        phase = np.clip((t - onset) / (0.6 * beat), 0, 1)  # the step lasts 60 % of a beat
        points[:, foot, 0] += 0.25 * (0.5 - 0.5 * np.cos(np.pi * phase)) * (-1) ** (k // 2)
        points[:, foot, 2] += 0.05 * np.sin(np.pi * phase)
    arms = np.sin(np.pi * (t - first_beat) / beat)
    points[:, 2, :] = np.stack([0.15 * arms, 0.2 + 0 * t, 1.3 + 0.05 * arms], axis=1)
    points[:, 3, :] = np.stack([-0.15 * arms, -0.2 + 0 * t, 1.3 - 0.05 * arms], axis=1)
    return points + 0.002 * rng.standard_normal(points.shape)


@pytest.mark.parametrize("fps", [60.0, 120.0])
@pytest.mark.parametrize("bpm", np.arange(60.0, 181.0, 15.0))
def test_synthetic_tempi_from_60_to_180_bpm_are_recovered_within_1_percent(bpm, fps):
    for dance in (swaying, stepping):
        for seed in (0, 1):
            meter = estimate_meter(dance(bpm, fps, seed=seed), fps)
            assert meter.bpm == pytest.approx(bpm, rel=0.01), (dance.__name__, seed)
            assert meter.confidence > 0.3


@pytest.mark.parametrize("bpm", [150.0, 185.0, 220.0])
def test_salsa_music_tempi_are_in_the_range(bpm):
    # Salsa music runs at 150-220 bpm; a dancer stepping every beat is found there.
    assert DEFAULT_BPM_RANGE[0] <= bpm / 2 and bpm * 1.05 <= DEFAULT_BPM_RANGE[1]
    meter = estimate_meter(stepping(bpm, 120.0), 120.0)
    assert meter.bpm == pytest.approx(bpm, rel=0.01)


def test_the_octave_runner_up_is_reported_with_its_strength():
    meter = estimate_meter(swaying(90.0, 120.0), 120.0)
    assert meter.bpm == pytest.approx(90.0, rel=0.01)
    # the speed's strongest line is at 180 bpm (it peaks twice a beat): the runner-up
    assert meter.runner_up.bpm == pytest.approx(180.0, rel=0.01)
    assert 0 < meter.strength < 1 and 0 < meter.runner_up.strength < 1
    assert meter.runner_up.strength > meter.strength  # why it needed the halving rule
    # a dance that moves only on the beat: its own tempo is the strongest
    steps = estimate_meter(stepping(100.0, 120.0), 120.0)
    assert steps.strength > steps.runner_up.strength
    assert steps.runner_up.bpm / steps.bpm in (pytest.approx(0.5, rel=0.01),
                                               pytest.approx(2.0, rel=0.01))  # fmt: skip


def test_confidence_separates_a_dance_from_wandering():
    rng = np.random.default_rng(3)
    wandering = np.cumsum(rng.normal(scale=0.002, size=(1680, 10, 3)), axis=0)
    assert estimate_meter(wandering, 120.0).confidence < 0.3
    assert estimate_meter(stepping(120.0, 120.0), 120.0).confidence > 0.6
