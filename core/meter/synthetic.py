"""Synthetic dances with a known beat: the corpus the motion meter is calibrated and tested on.

Each dance is the 18 body-model labels of a 1.70 m dancer (world frame, metres, z-up, the
floor at z = 0, facing +x) moving to a beat of known tempo, in one of the :data:`STYLES`:

- ``bounce``: the knees bend once a beat, the body lowest on the beat;
- ``step``: one foot lifted a beat, alternately, landing on the beat, the weight shifting to
  the standing foot (the hips over two beats);
- ``sway``: the hips from side to side over two beats, the hands once a beat;
- ``arms``: only the arms, the hands once a beat;
- ``mixed``: a light bounce, the arms, and a step on every other beat.

The beat's phase runs ``phase(t) = bpm / 60 * (t + drift / (2 pi f) sin(2 pi f t))``: a
tempo that wanders by ``drift`` (relative) around ``bpm`` at a slow rate ``f``. Each beat's
amplitude varies (``jitter``, relative) and every coordinate has white noise (``noise_m``):
no two beats are alike, as in a real dance. The right answer is the tempo of the beat:
``bpm``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STYLES = ("bounce", "step", "sway", "arms", "mixed")
FPS = 120.0  #: [1/s] the frame rate of the synthetic capture

#: the labels at rest [m] (x forward, y left, z up), a 1.70 m dancer
_REST = {
    "HEAD": (0.0, 0.0, 1.60), "CSH": (0.0, 0.0, 1.42), "LSH": (0.0, 0.18, 1.42),
    "RSH": (0.0, -0.18, 1.42), "LELB": (0.0, 0.21, 1.12), "RELB": (0.0, -0.21, 1.12),
    "LHND": (0.05, 0.22, 0.86), "RHND": (0.05, -0.22, 0.86), "MSP": (0.0, 0.0, 1.15),
    "CHIP": (0.0, 0.0, 0.92), "LHIP": (0.0, 0.1, 0.92), "RHIP": (0.0, -0.1, 0.92),
    "LKNEE": (0.02, 0.1, 0.50), "RKNEE": (0.02, -0.1, 0.50), "LANK": (0.0, 0.1, 0.08),
    "RANK": (0.0, -0.1, 0.08), "LFOOT": (0.15, 0.1, 0.02), "RFOOT": (0.15, -0.1, 0.02),
}  # fmt: skip
_UPPER = ("HEAD", "CSH", "LSH", "RSH", "LELB", "RELB", "LHND", "RHND", "MSP", "CHIP", "LHIP",
          "RHIP")  # fmt: skip


@dataclass(frozen=True)
class SyntheticDance:
    """A synthetic dance: ``points`` label -> (frames, 3) [m], ``times`` (frames,) [s], the
    true ``beat_times`` [s] (where the beat's phase is a whole number) and what made it."""

    style: str
    bpm: float
    points: dict
    times: np.ndarray
    beat_times: np.ndarray
    fps: float = FPS

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])


def _beat_envelope(phase: np.ndarray, jitter: float, rng) -> np.ndarray:
    """A per-beat amplitude factor (1 +- jitter), smooth across beats."""
    beats = np.arange(int(np.ceil(phase.max())) + 3) - 1.0
    factors = np.clip(1.0 + jitter * rng.standard_normal(beats.size), 0.3, None)
    return np.interp(phase, beats, factors)


def _lift(phase: np.ndarray, first: int, every: int) -> np.ndarray:
    """0..1 lift of a foot in the half-beat before beats ``first``, ``first + every``, ...
    (it lands on them): sin^2 over the half-beat, 0 elsewhere."""
    local = np.mod(phase - first, every)  # beats since the foot's last landing
    rising = local >= every - 0.5
    return np.where(rising, np.sin(np.pi * (local - (every - 0.5)) / 0.5) ** 2, 0.0)


def synthetic_dance(style: str, bpm: float, *, duration_s: float = 15.0, seed: int = 0,
                    noise_m: float = 0.002, jitter: float = 0.2, drift: float = 0.0,
                    drift_hz: float = 0.05) -> SyntheticDance:  # fmt: skip
    """One dance of ``style`` at ``bpm`` (module docstring). Raises ValueError on an
    unknown style or a non-positive tempo."""
    if style not in STYLES:
        raise ValueError(f"unknown style {style!r}; choose one of {', '.join(STYLES)}")
    if not bpm > 0:
        raise ValueError(f"bpm must be positive, got {bpm!r}")
    rng = np.random.default_rng(seed)
    times = np.arange(int(round(duration_s * FPS)) + 1) / FPS
    phase = bpm / 60.0 * (times + drift / (2 * np.pi * drift_hz) * np.sin(2 * np.pi * drift_hz
                                                                          * times))  # fmt: skip
    phase = phase + rng.uniform(0.0, 1.0)  # the clip starts anywhere in the beat
    amplitude = _beat_envelope(phase, jitter, rng)
    points = {k: np.tile(np.asarray(v, dtype=float), (times.size, 1)) for k, v in _REST.items()}
    once = np.cos(2 * np.pi * phase)  # +1 on the beat
    twice_slower = np.cos(np.pi * phase)  # +1 on even beats, -1 on odd ones

    def bounce(depth):
        drop = depth * amplitude * 0.5 * (1.0 + once)  # lowest on the beat
        for k in _UPPER:
            points[k][:, 2] -= drop
        for k in ("LKNEE", "RKNEE"):
            points[k][:, 0] += 0.8 * drop
            points[k][:, 2] -= 0.4 * drop

    def arms(size, sign):
        for k, share in (("LHND", 1.0), ("RHND", 1.0), ("LELB", 0.4), ("RELB", 0.4)):
            points[k][:, 2] += sign * share * size * amplitude * once
            points[k][:, 0] += share * 0.5 * size * amplitude * once

    def steps(height, period):
        # the left foot lands on beats 0, period, 2 period, ..., the right half a period later
        for first, side in ((0, "L"), (period // 2, "R")):
            lift = height * amplitude * _lift(phase, first, period)
            for k in (f"{side}ANK", f"{side}FOOT"):
                points[k][:, 2] += lift
            points[f"{side}KNEE"][:, 2] += 0.5 * lift
            points[f"{side}KNEE"][:, 0] += 0.5 * lift
        shift = 0.04 * amplitude * np.cos(2 * np.pi * phase / period)  # onto the standing foot
        for k in _UPPER:
            points[k][:, 1] += shift

    if style == "bounce":
        bounce(0.05)
    elif style == "step":
        steps(0.10, 2)
    elif style == "sway":
        sway = 0.07 * amplitude * twice_slower
        for k in _UPPER:
            points[k][:, 1] += sway * (0.6 if k in ("HEAD", "CSH", "LSH", "RSH") else 1.0)
        arms(0.08, rng.choice((-1.0, 1.0)))
    elif style == "arms":
        arms(0.12, rng.choice((-1.0, 1.0)))
    else:  # mixed
        bounce(0.025)
        arms(0.07, rng.choice((-1.0, 1.0)))
        steps(0.08, 4)  # each foot every fourth beat: a step every other beat
    for k in points:
        points[k] = points[k] + noise_m * rng.standard_normal(points[k].shape)
    whole = np.arange(np.ceil(phase[0]), np.floor(phase[-1]) + 1)
    return SyntheticDance(style, float(bpm), points, times, np.interp(whole, phase, times))


def corpus(tempi, *, seeds=(0,), styles=STYLES, **options) -> list[SyntheticDance]:
    """Every style at every tempo with every seed (``options`` as :func:`synthetic_dance`'s)."""
    return [synthetic_dance(style, bpm, seed=seed, **options)
            for style in styles for bpm in tempi for seed in seeds]  # fmt: skip


__all__ = ["FPS", "STYLES", "SyntheticDance", "corpus", "synthetic_dance"]
