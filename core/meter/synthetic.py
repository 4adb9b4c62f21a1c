"""Synthetic dances with a known beat: the corpus the motion meter is calibrated and tested on.

Each dance is the 18 body-model labels of a 1.70 m dancer (world frame, metres, z-up, the
floor at z = 0, facing +x) moving to a beat of known tempo, in one of the :data:`STYLES`:

- ``bounce``: the knees bend once a beat, the body lowest on the beat;
- ``step``: one foot lifted a beat, alternately, landing on the beat, the weight shifting to
  the standing foot (the hips over two beats);
- ``sway``: the hips from side to side over two beats, the hands once a beat;
- ``arms``: only the arms, the hands once a beat;
- ``mixed``: a light bounce, the arms, and a step on every other beat;
- ``salsa``: the salsa basic over eight beats, quick-quick-slow: steps land on beats 1, 2, 3
  and 5, 6, 7 and the weight holds through 4 and 8 (the left foot forward on 1, back to
  centre on 3; the right back on 5, centre on 7), the hips over each step and dipping once
  every two beats. Its steps come three every four beats: the body's strongest periodicity
  is 3/4 of the beat, and its waist's at half the beat;
- ``free`` (:data:`FREE`, not in :data:`STYLES`): movement without a beat.

The beat's phase runs ``phase(t) = bpm / 60 * (t + drift / (2 pi f) sin(2 pi f t))``: a
tempo that wanders by ``drift`` (relative) around ``bpm`` at a slow rate ``f``. Each beat's
amplitude varies (``jitter``, relative) and every coordinate has white noise (``noise_m``):
no two beats are alike, as in a real dance. With ``timing_s``, each beat is danced early or
late by about that much (normal, independent per beat): a dancer's timing. The right answer
is the tempo of the beat: ``bpm``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STYLES = ("bounce", "step", "sway", "arms", "mixed", "salsa")
#: movement without a beat (``bpm`` only seeds it): what the motion meter must not be sure of
FREE = "free"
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


#: the salsa basic: (beat of the 8-beat cycle it lands on, foot, where it lands: x [m])
_SALSA = ((0, "L", 0.15), (1, "R", 0.0), (2, "L", 0.0), (4, "R", -0.15), (5, "L", 0.0),
          (6, "R", 0.0))


def _salsa_feet(phase: np.ndarray, amplitude: np.ndarray, points: dict) -> None:
    """The salsa basic (module docstring) added to ``points`` in place: each foot lifts over
    the half-beat before each of its landings, moving to where it lands; the hips shift
    onto the foot that landed last."""
    cycle = np.mod(phase + 0.5, 8.0) - 0.5  # in [-0.5, 7.5): beat 0's lift starts the cycle
    hips = -np.ones_like(phase)  # on the right foot, which landed last (beat 6)
    for side in "LR":
        own = [(beat, x) for beat, foot, x in _SALSA if foot == side]
        x = np.full_like(phase, own[-1][1])  # where the last landing of the cycle left it
        lift = np.zeros_like(phase)
        before = own[-1][1]
        for beat, target in own:
            t = np.clip((cycle - (beat - 0.5)) / 0.5, 0.0, 1.0)  # 0 before its lift, 1 landed
            moving = (cycle >= beat - 0.5) & (cycle < beat)
            x = np.where(cycle >= beat - 0.5, before + (target - before) * (3 * t**2 - 2 * t**3), x)
            lift = np.where(moving, np.sin(np.pi * t) ** 2, lift)
            before = target
        for k in (f"{side}ANK", f"{side}FOOT", f"{side}KNEE"):
            points[k][:, 0] += amplitude * x
        for k in (f"{side}ANK", f"{side}FOOT"):
            points[k][:, 2] += 0.06 * amplitude * lift
        points[f"{side}KNEE"][:, 2] += 0.03 * amplitude * lift
    for beat, foot, _ in _SALSA:  # the weight onto the foot that lands, over its lift
        t = np.clip((cycle - (beat - 0.5)) / 0.5, 0.0, 1.0)
        hips = np.where(cycle >= beat - 0.5, (1.0 if foot == "L" else -1.0) * t
                        + hips * (1 - t), hips)  # fmt: skip
    for k in _UPPER:
        points[k][:, 1] += 0.04 * amplitude * hips


def _free(points: dict, times: np.ndarray, rng) -> None:
    """Movement without a beat, added to ``points`` in place: the pelvis, the hands and the
    feet wander (white noise low-passed at 0.3-3 Hz, a few centimetres), the feet staying
    down."""
    rate = 1.0 / float(times[1] - times[0])
    for group, size in ((_UPPER, 0.04), (("LHND", "LELB"), 0.10), (("RHND", "RELB"), 0.10)):
        cut = rng.uniform(0.3, 3.0)  # [Hz]
        keep = int(max(3, round(rate / cut)))
        noise = rng.standard_normal((times.size + keep, 3))
        smooth = np.cumsum(noise, axis=0)
        smooth = (smooth[keep:] - smooth[:-keep]) / np.sqrt(keep)  # a moving sum: low-passed
        for k in group:
            points[k] = points[k] + size * 0.5 * smooth * [1.0, 1.0, 0.5]


def synthetic_dance(style: str, bpm: float, *, duration_s: float = 15.0, seed: int = 0,
                    noise_m: float = 0.002, jitter: float = 0.2, drift: float = 0.0,
                    drift_hz: float = 0.05, timing_s: float = 0.0,
                    fps: float = FPS) -> SyntheticDance:  # fmt: skip
    """One dance of ``style`` at ``bpm`` (module docstring), sampled at ``fps`` [1/s].
    Raises ValueError on an unknown style or a non-positive tempo."""
    if style not in (*STYLES, FREE):
        raise ValueError(f"unknown style {style!r}; choose one of {', '.join(STYLES)}")
    if not bpm > 0:
        raise ValueError(f"bpm must be positive, got {bpm!r}")
    rng = np.random.default_rng(seed)
    times = np.arange(int(round(duration_s * fps)) + 1) / fps
    phase = bpm / 60.0 * (times + drift / (2 * np.pi * drift_hz) * np.sin(2 * np.pi * drift_hz
                                                                          * times))  # fmt: skip
    phase = phase + rng.uniform(0.0, 1.0)  # the clip starts anywhere in the beat
    if timing_s > 0:  # each beat danced early or late by about timing_s, smoothly between
        beats = np.arange(int(np.ceil(phase.max())) + 3) - 1.0
        late = timing_s * bpm / 60.0 * rng.standard_normal(beats.size)
        danced = phase - np.interp(phase, beats, late)
    else:
        danced = phase
    amplitude = _beat_envelope(danced, jitter, rng)
    points = {k: np.tile(np.asarray(v, dtype=float), (times.size, 1)) for k, v in _REST.items()}
    once = np.cos(2 * np.pi * danced)  # +1 on the beat
    twice_slower = np.cos(np.pi * danced)  # +1 on even beats, -1 on odd ones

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
            lift = height * amplitude * _lift(danced, first, period)
            for k in (f"{side}ANK", f"{side}FOOT"):
                points[k][:, 2] += lift
            points[f"{side}KNEE"][:, 2] += 0.5 * lift
            points[f"{side}KNEE"][:, 0] += 0.5 * lift
        shift = 0.04 * amplitude * np.cos(2 * np.pi * danced / period)  # onto the standing foot
        for k in _UPPER:
            points[k][:, 1] += shift

    if style == FREE:
        _free(points, times, rng)
    elif style == "bounce":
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
    elif style == "salsa":
        _salsa_feet(danced, amplitude, points)
        dip = 0.02 * amplitude * 0.5 * (1.0 + twice_slower)
        for k in _UPPER:
            points[k][:, 2] -= dip
        arms(0.04, rng.choice((-1.0, 1.0)))
    else:  # mixed
        bounce(0.025)
        arms(0.07, rng.choice((-1.0, 1.0)))
        steps(0.08, 4)  # each foot every fourth beat: a step every other beat
    for k in points:
        points[k] = points[k] + noise_m * rng.standard_normal(points[k].shape)
    whole = np.arange(np.ceil(phase[0]), np.floor(phase[-1]) + 1)
    return SyntheticDance(style, float(bpm), points, times, np.interp(whole, phase, times),
                          float(fps))


def corpus(tempi, *, seeds=(0,), styles=STYLES, **options) -> list[SyntheticDance]:
    """Every style at every tempo with every seed (``options`` as :func:`synthetic_dance`'s)."""
    return [synthetic_dance(style, bpm, seed=seed, **options)
            for style in styles for bpm in tempi for seed in seeds]  # fmt: skip


__all__ = ["FPS", "FREE", "STYLES", "SyntheticDance", "corpus", "synthetic_dance"]
