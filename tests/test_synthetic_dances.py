"""The synthetic dances of known beat (``dancebench.meter.synthetic``, the corpus for the
motion meter) do what they say, measured by the project's own independent detectors: a
bounce is lowest on the beat, a step dance lands a foot on every beat, alternately."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.meter.synthetic import STYLES, corpus, synthetic_dance
from dancebench.mocap.support import CONTACT_ON, human_support, squat_times


def nearest(events: np.ndarray, beats: np.ndarray) -> np.ndarray:
    return np.abs(events[:, None] - beats[None, :]).min(axis=1)


@pytest.mark.parametrize("bpm", [60.0, 96.0, 150.0])
def test_a_bounce_is_lowest_on_every_beat(bpm):
    # no per-beat amplitude change (it tilts each minimum) and little noise (the bottom of a
    # cosine is flat: 0.5 mm of noise moves the minimum by ~20 ms at 96 bpm)
    dance = synthetic_dance("bounce", bpm, seed=3, noise_m=1e-5, jitter=0.0)
    lows = squat_times(dance.points["CHIP"][:, 2], dance.times)
    inner = dance.beat_times[(dance.beat_times > 0.5) & (dance.beat_times < dance.duration_s - 0.5)]
    assert len(lows) >= len(inner) - 1
    assert nearest(lows, dance.beat_times).max() <= 2.0 / dance.fps
    np.testing.assert_allclose(np.diff(dance.beat_times), 60.0 / bpm, rtol=1e-9)


@pytest.mark.parametrize("bpm", [72.0, 120.0])
def test_a_step_dance_lands_a_foot_on_every_beat_alternately(bpm):
    dance = synthetic_dance("step", bpm, seed=1, noise_m=1e-5, jitter=0.0)
    steps = human_support(dance.points, dance.times, 1.70).steps
    lands = np.array([s.land_s for s in steps])
    assert len(steps) >= len(dance.beat_times) - 3
    # the detector sees a foot down once its lift, 0.10 sin^2 over the half-beat before the
    # beat, is under CONTACT_ON: that early
    early = 0.5 / np.pi * np.arcsin(np.sqrt(CONTACT_ON / 0.10)) * 60.0 / bpm
    assert np.abs(nearest(lands + early, dance.beat_times)).max() <= 1.5 / dance.fps
    feet = [s.foot for s in steps]
    assert all(a != b for a, b in zip(feet, feet[1:], strict=False))


def test_a_wandering_tempo_keeps_its_mean_and_every_style_is_made():
    dance = synthetic_dance("sway", 100.0, duration_s=20.0, drift=0.04, drift_hz=0.05)
    intervals = np.diff(dance.beat_times)
    assert intervals.max() / intervals.min() > 1.05  # it wanders
    assert abs(60.0 / intervals.mean() / 100.0 - 1) < 0.02
    made = corpus([90.0], seeds=(0, 1))
    assert [d.style for d in made] == [s for s in STYLES for _ in (0, 1)]
    assert all(set(d.points) == set(made[0].points) and len(d.points) == 18 for d in made)
    with pytest.raises(ValueError, match="unknown style"):
        synthetic_dance("tango", 100.0)
