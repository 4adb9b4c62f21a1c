"""What a beat is in dance, measured on the motion: the evidence for each candidate tempo.

The motion meter (:mod:`dancebench.meter.beat_level`) does not trust one periodicity: a joint
that bends once a beat has a speed that peaks twice a beat, a salsa dancer steps three times
every four beats, a bounce may come once a beat or once a bar. It makes candidate tempi at
octave and triple relations of the motion's strongest periodicities (:func:`candidates`)
and measures, for each, the evidence that it is the beat (:func:`evidence`):

- **the body's periodicity**: the power of the signed joint velocities at the tempo
  (``velocity_power``; velocity, not speed: a once-a-beat movement has its velocity line at
  the beat), and of the summed speed at the tempo or its octaves (``speed_power``), both
  relative to the strongest candidate, as logarithms; the autocorrelations of both signals
  one beat apart (``velocity_repeat``, ``speed_repeat``);
- **the steps**: the feet's landings (:func:`dancebench.mocap.support.human_support`) on
  the beat grid: their F-measure against the best-placed grid (``landing_f``, counting both
  landings off the grid and beats without a landing) and their phase coherence at the beat
  (``landing_lock``, the length of the mean of exp(2 pi i t / period): 1 when every landing
  falls on a beat, even if beats are skipped; 0 when they spread over the beat);
- **the waist's minima** (a bounce; :func:`dancebench.mocap.support.squat_times`) on the
  grid of the beat or of two beats (``waist_f``, ``waist_lock``): a dancer bounces once a
  beat or once a bar, so the waist tells the beat from a triple relation, not its octave;
- **the accents of the whole body**: the minima of the summed speed (where the body stops,
  the "kinematic beats" of Li et al. 2021, AIST++) on the grid (``accent_f``,
  ``accent_lock``);
- the event measures once more, each divided by its largest value over the candidates
  (``*_relative``): which candidate the events favour, however clearly they fall.

A candidate's grid tolerance is a fixed share of its beat (:data:`WINDOW_BEATS`), so a clip
played faster gives the same evidence for the proportionally faster tempo. Frequencies are in
cycles per frame inside this module; times in seconds, positions metres, z-up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

#: candidate tempi: these multiples of each of the motion's strongest periodicities
RATIOS = (1 / 4, 1 / 3, 1 / 2, 2 / 3, 3 / 4, 1.0, 4 / 3, 3 / 2, 2.0, 3.0, 4.0)
#: the strongest periodicities of each spectrum that seed the candidates
SEEDS_PER_SPECTRUM = 3
#: candidates closer than this (relative) are one: the first, the stronger seed's, is kept
MERGE = 0.12
#: an event is on a beat within this share of the beat either side (1/8: 62 ms at 120 bpm,
#: about the MIREX beat tolerance of 70 ms)
WINDOW_BEATS = 0.125
#: beat phases tried to place a candidate's grid on the events
PHASES = 32
#: slower variations than this share of the clip are removed before the analysis
TREND_FRACTION = 0.25
#: spectra are zero-padded to this many times the clip, to place their peaks finely
PADDING = 8
#: a spectral peak is looked for within this relative distance of a candidate
PEAK_TOLERANCE = 0.03
#: a body stop (summed-speed minimum) must be this share of the speed's spread below its
#: neighbouring maxima, and this far [s] from the next stop
STOP_PROMINENCE, STOP_SPACING_S = 0.1, 0.1
#: [Hz] the events are read as if the motion's strongest periodicity were at this rate...
MOVEMENT_HZ = 2.0
#: ...stretching time by no less and no more than these factors
MOVEMENT_STRETCH = (0.1, 10.0)
#: fewer events than this are no evidence (their measures are 0)
MIN_EVENTS = 3

FEATURES = (
    "velocity_power", "speed_power", "velocity_repeat", "speed_repeat",
    "landing_f", "waist_f", "accent_f", "landing_lock", "waist_lock", "accent_lock",
    "landing_f_relative", "landing_lock_relative", "waist_f_relative",
    "waist_lock_relative", "accent_f_relative", "accent_lock_relative",
)  # fmt: skip


#: the evidence that needs no feet (points without labels): no landing, no waist
MOTION_ONLY = tuple(name for name in FEATURES if not name.startswith(("landing", "waist")))


@dataclass(frozen=True)
class Signals:
    """The motion's rhythm signals, in frames (frame k at ``k / fps`` from the start).

    Attributes:
        frames: Number of frames.
        fps: Frame rate [1/s].
        velocity: Detrended signed velocities [m/s] of every point and axis, (frames, channels).
        speed: Detrended summed speed [m/s], (frames,).
        raw_speed: Summed speed [m/s] as measured, (frames,).
        landings, waist_minima, stops: Event times [frames], increasing.
    """

    frames: int
    fps: float
    velocity: np.ndarray
    speed: np.ndarray
    raw_speed: np.ndarray
    landings: np.ndarray
    waist_minima: np.ndarray
    stops: np.ndarray


def remove_trend(signal: np.ndarray, window: int) -> np.ndarray:
    """Subtract a centred moving average of ``window`` samples along axis 0 (edges
    reflected): a period-``window`` component averages to its mean and survives whole."""
    window = max(int(round(window)), 1)
    pad = window // 2
    widths = [(pad, window - 1 - pad)] + [(0, 0)] * (signal.ndim - 1)
    cumulative = np.cumsum(np.pad(signal, widths, mode="reflect"), axis=0)
    cumulative = np.concatenate([np.zeros((1, *signal.shape[1:])), cumulative])
    return signal - (cumulative[window:] - cumulative[:-window]) / window


def signals(positions: np.ndarray, fps: float) -> Signals:
    """The rhythm signals of body-frame ``positions`` (frames, points, 3) [m]
    (:func:`dancebench.meter.tempo.movement_points`), without events (:func:`with_events`)."""
    n = positions.shape[0]
    window = TREND_FRACTION * n
    velocity = np.gradient(positions, axis=0) * fps
    raw_speed = np.linalg.norm(velocity, axis=2).sum(axis=1)
    velocity = remove_trend(velocity.reshape(n, -1), window)
    speed = remove_trend(raw_speed, window)
    speed = speed - speed.mean()
    none = np.zeros(0)
    return Signals(n, float(fps), velocity, speed, raw_speed, none, none, none)


def with_events(s: Signals, rate: float, feet: dict | None = None,
                body_height_m: float | None = None) -> Signals:  # fmt: skip
    """``s`` with its events: the feet's landings and the waist's minima (with ``feet``, the
    body-model labels in the world, :func:`dancebench.mocap.body_model.body_points`) and the
    body's stops.

    The step detector's thresholds are speeds and durations, which a clip played faster
    would cross elsewhere. So it reads the clip in *movement time*: frames are given times
    at which the motion's strongest periodicity ``rate`` [cycles/frame] falls at
    :data:`MOVEMENT_HZ` (clamped to :data:`MOVEMENT_STRETCH`): a clip warped in time gives
    the same events, frame for frame. The stops' spacing is in movement time too.
    """
    from scipy.signal import find_peaks

    from dancebench.mocap.support import human_support

    stretch = float(np.clip(rate * s.fps / MOVEMENT_HZ, *MOVEMENT_STRETCH))
    seconds = stretch / s.fps  # [s of movement time per frame]
    landings = waist = np.zeros(0)
    if feet is not None:
        support = human_support(feet, np.arange(s.frames) * seconds, body_height_m)
        landings = np.array(sorted(step.land_s for step in support.steps)) / seconds
        waist = np.asarray(support.squats, dtype=float) / seconds
    smooth = np.convolve(s.raw_speed, np.full(5, 0.2), mode="same")
    stops, _ = find_peaks(-smooth, prominence=STOP_PROMINENCE * float(np.std(smooth)) or None,
                          distance=max(1, int(round(STOP_SPACING_S / seconds))))  # fmt: skip
    return replace(s, landings=landings, waist_minima=waist, stops=stops.astype(float))


def _power_spectrum(signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Power of the Hann-windowed signal (frames,) or (frames, channels), summed over the
    channels; frequencies in cycles per frame."""
    signal = signal.reshape(signal.shape[0], -1)
    size = 1 << int(PADDING * signal.shape[0] - 1).bit_length()
    window = np.hanning(signal.shape[0])[:, None]
    spectrum = np.fft.rfft(signal * window, size, axis=0)
    return np.fft.rfftfreq(size), (spectrum.real**2 + spectrum.imag**2).sum(axis=1)


def _autocorrelation(signal: np.ndarray) -> np.ndarray:
    """Unbiased autocorrelation of (frames, channels), summed over channels, 1 at lag 0."""
    signal = signal.reshape(signal.shape[0], -1)
    centred = signal - signal.mean(axis=0)
    n = centred.shape[0]
    size = 1 << (2 * n - 1).bit_length()
    spectrum = np.fft.rfft(centred, size, axis=0)
    r = np.fft.irfft((spectrum.real**2 + spectrum.imag**2).sum(axis=1), size)[:n]
    r = r / (n - np.arange(n))
    return r / r[0] if r[0] > 0 else np.zeros(n)


@dataclass(frozen=True)
class Spectra:
    """The spectra and autocorrelations the evidence reads (see :func:`spectra`)."""

    freqs: np.ndarray
    velocity_power: np.ndarray
    speed_power: np.ndarray
    velocity_acf: np.ndarray
    speed_acf: np.ndarray


def spectra(s: Signals) -> Spectra:
    freqs, velocity = _power_spectrum(s.velocity)
    _, speed = _power_spectrum(s.speed)
    return Spectra(freqs, velocity, speed, _autocorrelation(s.velocity),
                   _autocorrelation(s.speed))  # fmt: skip


def _refined_peak(freqs: np.ndarray, power: np.ndarray, i: int) -> float:
    """The frequency of the peak at bin ``i``, placed by a parabola through its neighbours."""
    if 0 < i < power.size - 1:
        a, b, c = power[i - 1], power[i], power[i + 1]
        curvature = a - 2 * b + c
        if curvature < 0:
            return float(freqs[i] + 0.5 * (a - c) / curvature * freqs[1])
    return float(freqs[i])


def strongest(sp: Spectra, low: float, high: float) -> float:
    """The strongest velocity line in ``[low, high]`` [cycles/frame] (``low`` if none)."""
    band = np.flatnonzero((sp.freqs >= low) & (sp.freqs <= high))
    return float(sp.freqs[band[np.argmax(sp.velocity_power[band])]]) if band.size else low


def candidates(s: Signals, sp: Spectra, low: float, high: float) -> list[tuple[float, str]]:
    """Candidate tempi [cycles/frame] in ``[low, high]``, each with how it was made
    (``"x3/4 of velocity peak 2"``): the :data:`SEEDS_PER_SPECTRUM` strongest peaks of the
    velocity and the speed spectra in the range, and their :data:`RATIOS` multiples in it;
    duplicates within :data:`MERGE` dropped. Empty when neither spectrum has a peak."""
    from fractions import Fraction

    from scipy.signal import find_peaks

    band = (sp.freqs >= low) & (sp.freqs <= high)
    seeds = []
    for name, power in (("velocity", sp.velocity_power), ("speed", sp.speed_power)):
        peaks, _ = find_peaks(np.where(band, power, 0.0))
        strongest = peaks[np.argsort(power[peaks])[::-1][:SEEDS_PER_SPECTRUM]]
        seeds += [(_refined_peak(sp.freqs, power, int(i)), f"{name} peak {k + 1}")
                  for k, i in enumerate(strongest)]  # fmt: skip
    made: list[tuple[float, str]] = []
    for seed, name in seeds:
        for ratio in RATIOS:
            f = seed * ratio
            if low <= f <= high and all(abs(f / g - 1) > MERGE for g, _ in made):
                fraction = Fraction(ratio).limit_denominator(4)
                made.append((f, name if ratio == 1 else f"x{fraction} of {name}"))
    return made


def _peak_power(freqs: np.ndarray, power: np.ndarray, f: float) -> float:
    """The largest power within ``f`` x (1 +- PEAK_TOLERANCE) (the nearest bin if none)."""
    lo, hi = np.searchsorted(freqs, [f * (1 - PEAK_TOLERANCE), f * (1 + PEAK_TOLERANCE)])
    if hi <= lo:
        return float(power[min(int(round(f / freqs[1])), power.size - 1)])
    return float(power[lo:hi].max())


def lock(events: np.ndarray, period: float) -> float:
    """Phase coherence (0..1) of event times at ``period`` (same unit): |mean exp(2 pi i t/p)|."""
    if events.size < MIN_EVENTS:
        return 0.0
    return float(np.abs(np.exp(2j * np.pi * events / period).mean()))


def grid_f_measure(events: np.ndarray, period: float, frames: int) -> float:
    """The F-measure (0..1) of event times [frames] against a beat grid of ``period``
    [frames] over ``[0, frames)``, at the best of :data:`PHASES` phases: precision the share
    of events within ``WINDOW_BEATS x period`` of a beat, recall the share of beats with an
    event that close."""
    if events.size < MIN_EVENTS or period <= 0:
        return 0.0
    window = WINDOW_BEATS * period
    phases = np.arange(PHASES) * period / PHASES
    offset = events[None, :] - phases[:, None]  # (phases, events)
    beat = np.round(offset / period)
    hit = np.abs(offset - beat * period) <= window
    precision = hit.mean(axis=1)
    beats = np.floor((frames - 1 - phases) / period) + 1  # beats of each grid in the clip
    recall = np.array([np.unique(b[h]).size for b, h in zip(beat, hit, strict=True)]) / beats
    f = np.where(precision + recall > 0, 2 * precision * recall
                 / np.maximum(precision + recall, 1e-12), 0.0)  # fmt: skip
    return float(f.max())


def evidence(s: Signals, sp: Spectra, freqs) -> np.ndarray:
    """The evidence (candidates, len(FEATURES)) for each candidate tempo [cycles/frame]
    (module docstring; columns in :data:`FEATURES` order)."""
    freqs = np.asarray(freqs, dtype=float)
    nyquist = 0.5
    velocity = np.array([_peak_power(sp.freqs, sp.velocity_power, f) for f in freqs])
    speed = np.array([max(_peak_power(sp.freqs, sp.speed_power, f * r)
                          for r in (0.5, 1.0, 2.0) if f * r < nyquist) for f in freqs])  # fmt: skip
    lags = 1.0 / freqs
    at = np.arange(s.frames)
    rows = []
    for lag in lags:
        rows.append([
            float(np.interp(lag, at, sp.velocity_acf)) if lag < s.frames - 1 else 0.0,
            float(np.interp(lag, at, sp.speed_acf)) if lag < s.frames - 1 else 0.0,
            grid_f_measure(s.landings, lag, s.frames),
            max(grid_f_measure(s.waist_minima, lag * k, s.frames) for k in (1, 2)),
            grid_f_measure(s.stops, lag, s.frames),
            lock(s.landings, lag),
            max(lock(s.waist_minima, lag * k) for k in (1, 2)),
            lock(s.stops, lag),
        ])  # fmt: skip
    events = np.array(rows)
    floor = 1e-3  # a line 30 dB under the strongest candidate's is no line
    powers = np.column_stack([np.log(velocity / max(velocity.max(), 1e-300) + floor),
                              np.log(speed / max(speed.max(), 1e-300) + floor)])  # fmt: skip
    tops = events[:, 2:].max(axis=0)
    relative = events[:, 2:] / np.where(tops > 0, tops, 1.0)
    order = [0, 3, 1, 4, 2, 5]  # landing f, landing lock, waist f, waist lock, accent f, lock
    return np.column_stack([powers, events, relative[:, order]])


__all__ = ["FEATURES", "MOTION_ONLY", "RATIOS", "Signals", "Spectra", "candidates", "evidence",
           "grid_f_measure", "lock", "remove_trend", "signals", "spectra", "strongest",
           "with_events"]
