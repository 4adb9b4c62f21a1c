"""The motion meter's beat level (issue 23): the tempo a dancer would tap, and a confidence
that means something.

References that are not the estimator's own output: synthetic dances of known tempo
(``dancebench.meter.synthetic``), measures worked out by hand (a grid's F-measure, a phase
coherence, the prior's values), and the held-out corpus the calibration never saw.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dancebench.meter import beat_level, calibration
from dancebench.meter.beat_level import (
    FEATURES,
    NONE_SCORE,
    PRIOR_OCTAVES,
    PRIOR_SPAN_BPM,
    WEIGHTS,
    log_prior,
    probabilities,
    relation,
)
from dancebench.meter.evidence import MOTION_ONLY, grid_f_measure, lock
from dancebench.meter.synthetic import FREE, STYLES, synthetic_dance
from dancebench.meter.tempo import estimate_meter

# --- the measures, by hand --------------------------------------------------------------------


def test_grid_f_measure_counts_missing_beats_and_stray_events():
    period, frames = 50.0, 1000  # 20 beats
    beats = np.arange(0.0, frames, period)
    assert grid_f_measure(beats + 3.0, period, frames) == pytest.approx(1.0)
    # every other beat: precision 1, recall 1/2 -> F = 2/3
    assert grid_f_measure(beats[::2] + 3.0, period, frames) == pytest.approx(2 / 3, abs=0.02)
    # every beat and every half-beat: precision 1/2, recall 1 -> 2/3
    both = np.sort(np.concatenate([beats, beats + period / 2])) + 3.0
    assert grid_f_measure(both, period, frames) == pytest.approx(2 / 3, abs=0.02)
    # every other event half a beat late: one grid holds half of them, whatever its phase
    off = beats + np.where(np.arange(beats.size) % 2, 0.5 * period, 0.0)
    assert grid_f_measure(off, period, frames) == pytest.approx(0.5, abs=0.03)
    assert grid_f_measure(beats[:2], period, frames) == 0.0  # too few events to count


def test_lock_is_one_on_the_grid_and_zero_when_events_alternate_across_the_beat():
    beats = np.arange(0.0, 1000.0, 50.0) + 7.0
    assert lock(beats, 50.0) == pytest.approx(1.0)
    assert lock(beats[::3], 50.0) == pytest.approx(1.0)  # skipped beats do not matter
    assert lock(beats, 100.0) == pytest.approx(0.0, abs=1e-9)  # half of them on the off-beat
    # salsa's landings (beats 1 2 3 5 6 7 of 8) on a grid 3/4 as fast spread over its beat
    salsa = np.array([b + 8 * k for k in range(6) for b in (0, 1, 2, 4, 5, 6)]) * 50.0
    assert lock(salsa, 50.0) == pytest.approx(1.0)
    assert lock(salsa, 50.0 * 4 / 3) < 0.35


def test_the_prior_is_flat_over_dance_tempi_and_falls_as_a_log_normal_outside():
    low, high = PRIOR_SPAN_BPM
    assert log_prior([low, 120.0, high]) == pytest.approx([0.0, 0.0, 0.0])
    # one spread (PRIOR_OCTAVES) outside either edge: -1/2
    below = low * 2 ** -PRIOR_OCTAVES
    above = high * 2**PRIOR_OCTAVES
    assert log_prior([below, above]) == pytest.approx([-0.5, -0.5])
    assert log_prior(high * 2) == pytest.approx(-0.5 / PRIOR_OCTAVES**2)


def test_probabilities_leave_room_for_no_beat():
    matrix = np.zeros((3, len(FEATURES)))
    bpm = np.array([100.0, 120.0, 150.0])  # all inside the flat prior
    _, p = probabilities(matrix, bpm, np.zeros(len(FEATURES)), none=0.0)
    np.testing.assert_allclose(p, 0.25)  # three candidates and "none", all alike
    _, p = probabilities(matrix, bpm, np.zeros(len(FEATURES)), none=-50.0)
    np.testing.assert_allclose(p, 1 / 3, rtol=1e-9)


def test_relations_are_named():
    assert relation(166.0, 166.0) == "1"
    assert relation(83.0, 166.0) == "1/2"
    assert relation(124.5, 166.0) == "3/4"
    assert relation(249.0, 166.0) == "3/2"
    assert relation(101.0, 166.0) == "other"


def _pulses(frames: int, period: int, shift: int = 0) -> np.ndarray:
    """1 every ``period`` frames (from ``shift``), 0 elsewhere."""
    return ((np.arange(frames) - shift) % period == 0).astype(float)


def test_the_autocorrelation_is_one_a_period_apart_and_low_one_frame_off():
    """A pulse every P = 20 frames over 20 periods, mean removed: the unbiased
    autocorrelation is exactly 1 at lags 0, P, 2P and -1/(P - 1) between (by hand: the
    centred pulses' products sum to -(n - k)/P^2 per lag, r[0] = (1 - 1/P)/P), so a lag read
    one frame early or late gives about -0.05 instead of 1. A sine of period P gives cos(2 pi
    k / P) at lag k."""
    from dancebench.meter.tempo import autocorrelation

    period, frames = 20, 400
    rho = autocorrelation(_pulses(frames, period))
    np.testing.assert_allclose(rho[[0, period, 2 * period]], 1.0, atol=1e-9)
    for lag in (period - 1, period + 1, 2 * period - 1, 2 * period + 1):
        assert rho[lag] == pytest.approx(-1 / (period - 1), abs=0.005), lag
    rho = autocorrelation(np.sin(2 * np.pi * np.arange(frames) / period))
    assert rho[period] == pytest.approx(1.0, abs=1e-9)
    assert rho[5] == pytest.approx(0.0, abs=0.01)  # a quarter period
    assert rho[10] == pytest.approx(-1.0, abs=0.01)  # half a period


def test_the_repeat_evidence_is_the_autocorrelation_one_candidate_beat_apart():
    """Signals made by hand (no detrending): two velocity channels and the speed, each a
    pulse every 20 frames. The autocorrelations one beat apart (velocity_repeat,
    speed_repeat) are 1 for the candidate of period 20 frames, -1/19 for period 19, and
    halfway between 1 and -1/19 for period 20.5 (a fractional lag is interpolated)."""
    from dancebench.meter.evidence import Signals, evidence, spectra

    period, frames = 20, 400
    none = np.zeros(0)
    pulses = _pulses(frames, period)
    velocity = np.stack([pulses, _pulses(frames, period, 5)], axis=1)
    s = Signals(frames, 50.0, velocity, pulses - pulses.mean(), pulses, none, none, none)
    found = evidence(s, spectra(s), 1.0 / np.array([period, period - 1, period + 0.5]))
    repeat = found[:, [FEATURES.index("velocity_repeat"), FEATURES.index("speed_repeat")]]
    off = -1 / (period - 1)
    np.testing.assert_allclose(repeat[0], 1.0, atol=1e-9)
    np.testing.assert_allclose(repeat[1:], [[off, off], [(1 + off) / 2] * 2], atol=0.005)


def test_the_chosen_beats_periodicity_is_the_speeds_autocorrelation_one_beat_apart():
    """A point that moves in a short burst (8 frames of a squared sine) once every 25 frames
    at 50 fps: the beat is 120 bpm and its summed speed repeats exactly one beat (25 frames)
    apart, where its autocorrelation is about 1; one frame off it is under 0.9."""
    from dancebench.meter.evidence import signals, spectra

    fps, period, frames = 50.0, 25, 1000
    phase = np.arange(frames) % period
    burst = np.where(phase < 8, np.sin(np.pi * phase / 8) ** 2, 0.0)
    positions = np.zeros((frames, 1, 3))
    positions[:, 0, 0] = 0.01 * np.cumsum(burst)
    level = beat_level.choose_beat_level(positions, fps)
    assert level.bpm == pytest.approx(60.0 * fps / period, rel=1e-3)
    assert level.periodicity > 0.99
    acf = spectra(signals(positions, fps)).speed_acf
    assert max(acf[period - 1], acf[period + 1]) < 0.9  # so a lag one frame off would show


def test_the_periodicity_panel_peaks_at_the_motions_tempo():
    """A point swaying at 2 Hz for 1000 frames at 51.2 fps: its velocity's line lies exactly
    on bin 320 of the spectrum zero-padded to 8192 (2 / 51.2 = 320 / 8192; a bin is 0.375
    bpm), so the panel's periodicity over the bins around 120 bpm is 1 there and lower one
    bin to either side."""
    fps, frames = 51.2, 1000
    t = np.arange(frames) / fps
    positions = np.zeros((frames, 1, 3))
    positions[:, 0, 0] = 0.05 * np.sin(2 * np.pi * 2.0 * t)
    grid = 120.0 + 0.375 * np.arange(-3, 4)
    found = beat_level.periodicity(positions, fps, grid)
    assert found[3] == pytest.approx(1.0, abs=1e-9)
    assert found[2] < 0.99 and found[4] < 0.99


# --- the issue's examples -----------------------------------------------------------------------


@pytest.mark.parametrize("style, bpm", [("bounce", 100.0), ("bounce", 96.0), ("step", 96.0),
                                        ("sway", 96.0)])  # fmt: skip
def test_the_issue_dances_read_their_own_tempo_not_its_double(style, bpm):
    # bounce: the knees once a beat (its speed peaks twice a beat); step: one foot a beat;
    # sway: the hips over two beats, the hands once a beat. All read 192-200 bpm before.
    for seed in (11, 12):
        dance = synthetic_dance(style, bpm, seed=seed)
        meter = estimate_meter(dance.points, dance.fps)
        assert meter.bpm == pytest.approx(bpm, rel=0.02), (style, seed)
        assert meter.confidence >= 0.5
        # the octave it was chosen over is among the candidates, less probable
        doubles = [c for c in meter.candidates if relation(c.bpm, meter.bpm) == "2"]
        assert doubles and doubles[0].strength < meter.confidence


def test_salsa_is_tapped_at_its_beat_not_at_its_three_steps_in_four():
    # the salsa basic: steps on 1 2 3, 5 6 7; the body's strongest line is at 3/4 of the beat
    dance = synthetic_dance("salsa", 180.0, seed=21, timing_s=0.03)
    meter = estimate_meter(dance.points, dance.fps)
    assert meter.bpm == pytest.approx(180.0, rel=0.02)
    assert any(relation(c.bpm, meter.bpm) == "3/4" for c in meter.candidates)


def test_a_motion_without_a_beat_is_not_trusted():
    unsure = []
    for seed in range(6):
        free = synthetic_dance(FREE, 100.0, seed=seed)
        unsure.append(estimate_meter(free.points, free.fps).confidence)
    rng = np.random.default_rng(3)
    wandering = np.cumsum(rng.normal(scale=0.002, size=(1680, 10, 3)), axis=0)
    unsure.append(estimate_meter(wandering, 120.0).confidence)
    assert np.median(unsure) < 0.3
    sure = [estimate_meter(d.points, d.fps).confidence for d in
            (synthetic_dance("step", 110.0, seed=s) for s in (31, 32))]  # fmt: skip
    assert min(sure) > max(np.median(unsure), 0.3)


def test_a_clip_played_faster_gets_the_same_candidates_in_frames():
    # Everything but the prior (and the edges of the analysis band, in bpm) is measured in
    # frames: the same frames at another rate give the same candidates, scaled, and the same
    # evidence (the *_relative measures also depend on which candidates the band holds).
    dance = synthetic_dance("mixed", 112.0, seed=5, timing_s=0.02)
    a = estimate_meter(dance.points, dance.fps)
    b = estimate_meter(dance.points, dance.fps * 1.25)
    assert b.bpm == pytest.approx(1.25 * a.bpm, rel=1e-9)
    compared = 0
    for c in b.candidates:
        twins = [x for x in a.candidates if abs(x.bpm * 1.25 / c.bpm - 1) < 1e-9]
        if not twins:  # made from a peak near the band's edge in only one of them
            continue
        twin = twins[0]
        for name, value in c.evidence.items():
            if not name.endswith("_relative"):
                assert value == pytest.approx(twin.evidence[name], abs=1e-9), name
        compared += 1
    assert compared >= 5


def test_a_bpm_range_restricts_the_choice_to_it():
    dance = synthetic_dance("step", 90.0, seed=41)
    free = estimate_meter(dance.points, dance.fps)
    assert free.bpm == pytest.approx(90.0, rel=0.02)
    fast = estimate_meter(dance.points, dance.fps, bpm_range=(150.0, 220.0))
    assert 150.0 <= fast.bpm <= 220.0
    assert fast.bpm == pytest.approx(180.0, rel=0.02)  # its double: the level inside
    assert all(150.0 <= c.bpm <= 220.0 for c in fast.candidates)


def test_points_without_labels_use_the_weights_without_feet():
    assert all(WEIGHTS[k] != 0 for k in MOTION_ONLY)
    without = beat_level.WEIGHTS_WITHOUT_FEET
    assert all(without[k] == 0.0 for k in FEATURES if k not in MOTION_ONLY)
    dance = synthetic_dance("bounce", 120.0, seed=8)
    from dancebench.meter.tempo import movement_points

    array = movement_points(dance.points)
    meter = estimate_meter(array, dance.fps)  # no labels: no steps, no waist
    assert meter.bpm == pytest.approx(120.0, rel=0.02)
    assert all(c.evidence["landing_f"] == 0.0 for c in meter.candidates)


# --- the calibration ----------------------------------------------------------------------------


def test_a_quick_sample_of_the_held_out_corpus():
    # one dance per style at three tempi the calibration did not use, other seeds
    data = calibration.examples((68.0, 116.0, 172.0), (5,), STYLES)
    weights = [WEIGHTS[k] for k in FEATURES]
    o = calibration.outcome(data, weights, NONE_SCORE)
    assert o.accuracy >= 0.85, o.chosen


@pytest.fixture(scope="module")
def corpora():
    return calibration.corpora(feet=True)


@pytest.mark.slow
def test_the_held_out_corpus_is_right_and_its_confidence_calibrated(corpora):
    _, held_out = corpora
    weights = [WEIGHTS[k] for k in FEATURES]
    o = calibration.outcome(held_out, weights, NONE_SCORE)
    assert o.accuracy >= 0.95  # the issue's target: right (+-4 %, octave-correct) >= 95 %
    assert o.right_share(0.5) >= 0.90  # confidence >= 0.5: right >= 90 % (beatless counted)
    # and the confidence is not uninformative: most dances with a beat clear 0.5, most
    # beatless motions stay under it
    assert (o.confidence[o.has_beat] >= 0.5).mean() >= 0.8
    assert (o.confidence[~o.has_beat] < 0.5).mean() >= 0.6
    # a confidence is about the probability it claims: over the held-out dances, the mean
    # confidence is within 10 points of the share right
    assert abs(o.confidence.mean() - o.right.mean()) <= 0.10


@pytest.mark.slow
def test_the_stored_weights_are_what_the_calibration_fits(corpora):
    calibrated, _ = corpora
    weights, none = calibration.fit(calibrated)
    np.testing.assert_allclose(weights, [WEIGHTS[k] for k in FEATURES], atol=2e-3)
    assert none == pytest.approx(NONE_SCORE, abs=2e-3)


@pytest.mark.slow
def test_the_calibration_fit_recovers_known_weights():
    # A corpus drawn from the model itself: the fit must find its weights again (a wrong
    # sign or a lost feature would not).
    rng = np.random.default_rng(0)
    truth = np.zeros(len(FEATURES))
    truth[[0, 4, 7]] = (1.5, 3.0, -2.0)
    data = []
    for k in range(400):
        bpm = rng.uniform(90.0, 200.0, 6)  # inside the flat prior
        matrix = rng.normal(size=(6, len(FEATURES)))
        _, p = probabilities(matrix, bpm, truth, none=-30.0)
        right = np.zeros(6, bool)
        right[rng.choice(6, p=p / p.sum())] = True
        data.append(calibration.Example(STYLES[k % len(STYLES)], float(bpm[right][0]), bpm,
                                        matrix, right))  # fmt: skip
    weights, _ = calibration.fit(data, l2=1e-4)
    np.testing.assert_allclose(weights[[0, 4, 7]], truth[[0, 4, 7]], rtol=0.25)
    others = np.delete(weights, [0, 4, 7])
    assert np.abs(others).max() < 0.4
    assert math.isfinite(float(np.sum(weights)))
