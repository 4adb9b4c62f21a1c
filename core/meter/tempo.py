"""Estimating the musical meter from the motion alone: tempo, beat phase and downbeats.

Used when no beat file, BPM or music is given. Times are seconds; positions metres, z-up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dancebench.common.errors import MeterError
from dancebench.meter.beats import Meter, TempoCandidate, check_beats_per_bar, regular_meter

# --- Estimating the meter from the motion -------------------------------------------------
#
# The rhythm is read from the dancer's summed joint speed. Speed, not velocity: a sway across
# a 2-beat bar has one velocity cycle per bar but one stop per beat, and the stops are what
# dancers place on the beat (the "kinematic beats" of Li et al. 2021, AIST++).
#
# Tempo in three steps, all in frames (so a clip whose Frame Time is rewritten gets the same
# frames of analysis and a tempo scaled by exactly the same factor; only the admissible range
# is in beats per minute):
#
# 1. Tempo class: the speed's magnitude spectrum summed over octaves (f, 2f, 4f, ...) is a
#    function of the tempo up to octave; its peak is the class. A dance repeats at the beat,
#    the bar and the phrase, and the class holds all of them.
# 2. Octave: of the class's tempi in the range, the one with the most spectral energy once the
#    spectrum is weighted by frequency (the spectrum of the speed's derivative; body-motion
#    spectra fall roughly as 1/f, and without it the slowest level, bar or phrase, wins).
# 3. A rectified oscillation (the speed of a bounce) peaks twice per cycle, so the speed can
#    show twice the movement's tempo: the octave is halved when the movement repeats clearly
#    (beyond the autocorrelation's sampling noise) after two of its beats and less than half
#    as strongly after one.
#
# The tempo's octave neighbour (half or double) is reported as the runner-up.

#: The octave is halved when the movement repeats after one beat less than this fraction as
#: strongly as after two (and clearly after two; see :func:`estimate_tempo`).
HALVING_RATIO = 0.5
#: Admissible tempi [beats/min]: slow dances to salsa music at 150-220 bpm (whose dancers may
#: also move at half that) and beyond.
DEFAULT_BPM_RANGE = (40.0, 240.0)
#: Slower variations of effort than a quarter of the clip are removed before the analysis.
TREND_FRACTION = 0.25
#: The spectrum is zero-padded to this many times the clip, to place peaks finely.
PADDING = 16
#: The highest tempo class analysed, as a fraction of the frame rate (a motion spectrum holds
#: nothing rhythmic near Nyquist; 30 Hz at 120 fps).
TOP_FRACTION = 0.25


@dataclass(frozen=True)
class TempoEstimate:
    """The tempo the movement shows and the octave neighbour it was chosen over.

    Attributes:
        bpm: Tempo [beats/min].
        strength: Share (0..1) of the frequency-weighted spectral energy of the tempo class
            that lies at ``bpm``, among its octave relatives in the range.
        periodicity: Autocorrelation (0..1, negative clipped) of the speed at one beat: how
            strongly the movement repeats after one beat.
        runner_up: The octave neighbour (half or double tempo) with the larger strength, or
            None when neither is in the range.
    """

    bpm: float
    strength: float
    periodicity: float
    runner_up: TempoCandidate | None


def movement_points(points_or_motion) -> np.ndarray:
    """Positions to read rhythm from, without travel and turning. Shape (frames, points, 3).

    A :class:`dancebench.mocap.load.Motion` or a dict with CHIP, LHIP, RHIP is put in the body frame
    (:func:`dancebench.mocap.body_model.to_body_frame`) with CHIP's height added back, so the pelvis
    bounce counts but walking and spinning do not. A Motion without a rig map gives all its
    nodes as they are, and so does an array (frames, 3) or (frames, points, 3).
    """
    from dancebench.mocap.body_model import body_points, to_body_frame

    data = points_or_motion
    if hasattr(data, "positions"):
        if getattr(data, "rig", None) is None:
            return np.asarray(data.positions, dtype=float)
        data = body_points(data)
    if isinstance(data, dict):
        if {"CHIP", "LHIP", "RHIP"} <= data.keys():
            body = to_body_frame(data)
            height = np.asarray(data["CHIP"], dtype=float)[:, 2:3]
            stacked = np.stack([body[k] for k in body], axis=1)
            stacked[:, :, 2] += height
            return stacked
        return np.stack([np.asarray(v, dtype=float) for v in data.values()], axis=1)
    data = np.asarray(data, dtype=float)
    return data[:, None, :] if data.ndim == 2 else data


def summed_speed(positions: np.ndarray, fps: float) -> np.ndarray:
    """Sum over points of speed [m/s]. Positions shape (frames, points, 3) -> (frames,)."""
    velocity = np.gradient(positions, axis=0) * fps
    return np.linalg.norm(velocity, axis=2).sum(axis=1)


def remove_trend(signal: np.ndarray, window: int) -> np.ndarray:
    """Subtract a centred moving average of ``window`` samples (edges reflected).

    A period-``window`` component averages to its mean and survives whole, so this keeps every
    beat period up to the longest admissible one while removing slower drifts of effort,
    which would otherwise dominate the autocorrelation of a short dance.
    """
    window = max(int(round(window)), 1)
    pad = window // 2
    padded = np.pad(signal, (pad, window - 1 - pad), mode="reflect")
    trend = np.convolve(padded, np.full(window, 1.0 / window), mode="valid")
    return signal - trend


def autocorrelation(signal: np.ndarray) -> np.ndarray:
    """Normalised, unbiased autocorrelation of a 1-D signal (mean removed); 1 at lag 0."""
    centred = signal - signal.mean()
    n = centred.size
    size = 1 << (2 * n - 1).bit_length()  # zero padding makes the FFT's correlation linear
    spectrum = np.fft.rfft(centred, size)
    r = np.fft.irfft(np.abs(spectrum) ** 2, size)[:n] / (n - np.arange(n))
    return r / r[0] if r[0] > 0 else np.zeros(n)


def _parabolic_peak(values: np.ndarray, i: int) -> float:
    """Sub-sample position of the peak at index ``i`` (parabola through i-1, i, i+1)."""
    if i <= 0 or i >= values.size - 1:
        return float(i)
    a, b, c = values[i - 1], values[i], values[i + 1]
    curvature = a - 2 * b + c
    return float(i) if curvature >= 0 else i + 0.5 * (a - c) / curvature


def _spectrum(signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude spectrum of the Hann-windowed signal; frequencies in cycles per frame."""
    size = 1 << int(PADDING * signal.size - 1).bit_length()
    magnitude = np.abs(np.fft.rfft(signal * np.hanning(signal.size), size))
    return np.fft.rfftfreq(size), magnitude


def _peak_near(freqs, magnitude, target, tolerance=0.03) -> tuple[float, float]:
    """The spectral peak within ``target`` x (1 +- tolerance): (frequency, magnitude)."""
    near = (freqs >= target * (1 - tolerance)) & (freqs <= target * (1 + tolerance))
    window = np.flatnonzero(near)
    i = int(window[np.argmax(magnitude[window])])
    if 0 < i < magnitude.size - 1:
        offset = _parabolic_peak(magnitude, i) - i
        return float(freqs[i] + offset * freqs[1]), float(magnitude[i])
    return float(freqs[i]), float(magnitude[i])


def tempo_class(freqs: np.ndarray, magnitude: np.ndarray, lowest: float) -> float:
    """Frequency [cycles/frame] in ``[lowest, 2 lowest)`` whose octaves hold the most energy.

    The frequency-weighted spectrum is summed at f, 2f, 4f, ... up to :data:`TOP_FRACTION`;
    a tempo and its double are one class.
    """
    grid = lowest * np.geomspace(1.0, 2.0, 1200, endpoint=False)
    octaves = int(np.floor(np.log2(TOP_FRACTION / lowest)))
    total = np.zeros_like(grid)
    for j in range(max(octaves, 0) + 1):
        total += np.interp(grid * 2.0**j, freqs, magnitude, right=0.0)
    return float(grid[int(np.argmax(total))])


def estimate_tempo(
    speed: np.ndarray, fps: float, bpm_range: tuple[float, float] = DEFAULT_BPM_RANGE
) -> TempoEstimate:
    """Tempo of a summed-speed signal (see the comment at the top of this section).

    Args:
        speed: Shape (frames,).
        fps: Frame rate [1/s]; only converts the range and the result.
        bpm_range: Admissible tempi [beats/min]; a beat must fit twice into the signal.

    Raises:
        MeterError: no tempo of the class fits in the range.
    """
    n = speed.size
    signal = remove_trend(speed, TREND_FRACTION * n)
    signal = signal - signal.mean()
    freqs, magnitude = _spectrum(signal)
    rho = autocorrelation(signal)
    low = bpm_range[0] / 60.0 / fps  # [cycles/frame]
    high = min(bpm_range[1] / 60.0 / fps, 0.5)
    longest = 2.0 / n  # two beats in the clip
    lowest = max(low, longest)
    if lowest >= high:
        raise MeterError("motion too short for the tempo range")
    base = tempo_class(freqs, magnitude, longest)
    members = base * 2.0 ** np.arange(int(np.floor(np.log2(high / base))) + 1)
    candidates = []  # (frequency, weighted magnitude, periodicity), slowest first
    for target in members:
        if not lowest * 0.97 <= target <= high * 1.03:
            continue
        f, m = _peak_near(freqs, magnitude, target)
        if lowest <= f <= high:
            lag = 1.0 / f
            r = float(np.interp(lag, np.arange(n), rho)) if lag < n - 1 else 0.0
            candidates.append((f, m * f, r))
    if not candidates:
        raise MeterError(
            f"the movement shows no tempo in {bpm_range[0]:g}-{bpm_range[1]:g} bpm"
        )
    weights = np.array([c[1] for c in candidates])
    total = weights.sum()
    shares = weights / total if total > 0 else np.full(weights.size, 1.0 / weights.size)
    best = int(np.argmax(shares))
    if best > 0:
        slower = candidates[best - 1]
        # A rectified oscillation repeats clearly after its own cycle and much less after half
        # of it. "Clearly": above the sampling noise of an autocorrelation over a clip of k
        # beats, about 1/sqrt(k); "much less": under HALVING_RATIO of it.
        noise = 1.0 / np.sqrt(n * slower[0])
        if slower[2] > noise and candidates[best][2] < HALVING_RATIO * slower[2]:
            best -= 1
    neighbours = [k for k in (best - 1, best + 1) if 0 <= k < len(candidates)]
    runner = max(neighbours, key=lambda k: shares[k]) if neighbours else None
    to_bpm = 60.0 * fps
    return TempoEstimate(
        bpm=candidates[best][0] * to_bpm,
        strength=float(shares[best]),
        periodicity=float(np.clip(candidates[best][2], 0.0, 1.0)),
        runner_up=None if runner is None else TempoCandidate(
            candidates[runner][0] * to_bpm, float(shares[runner])),
    )  # fmt: skip


def folded_mean(signal: np.ndarray, period: float, phases: np.ndarray) -> np.ndarray:
    """Mean of ``signal`` at ``phase + k * period`` over all k inside it, for each phase.

    Args:
        signal: Shape (samples,).
        period: Folding period [samples].
        phases: Shape (phases,) [samples].

    Returns:
        Shape (phases,); NaN where no sample time falls inside the signal.
    """
    k = np.arange(int(np.ceil(signal.size / period)) + 1)
    at = phases[:, None] + period * k[None, :]
    inside = at <= signal.size - 1
    values = np.interp(np.where(inside, at, 0.0), np.arange(signal.size), signal)
    with np.errstate(invalid="ignore"):
        return np.where(inside, values, 0.0).sum(axis=1) / inside.sum(axis=1)


def estimate_meter(
    points_or_motion,
    fps: float | None = None,
    beats_per_bar: int = 2,
    bpm_range: tuple[float, float] = DEFAULT_BPM_RANGE,
    *,
    start_s: float | None = None,
) -> Meter:
    """Estimate tempo, beat phase and downbeats from the movement alone.

    Tempo: :func:`estimate_tempo` of the summed joint speed, within ``bpm_range``. Phase:
    beats fall where the body comes to rest (minima of summed speed, averaged over all
    beats). Downbeat: :func:`downbeat_phase`. ``confidence`` is the speed's autocorrelation
    at one beat (:attr:`TempoEstimate.periodicity`); ``strength`` and ``runner_up`` say how
    clearly this octave won over its half or double.

    Args:
        points_or_motion: A Motion, a dict of body points (label -> (frames, 3)), or an
            array (frames, 3) / (frames, points, 3); metres, z-up.
        fps: Frame rate [1/s]; taken from a Motion when omitted.
        beats_per_bar: Beats in a bar.
        bpm_range: Admissible tempi [beats/min].
        start_s: Time of the first frame [s]; a Motion's ``times[0]``, else 0.

    Raises:
        MeterError: bad arguments, a clip shorter than two beats, or no periodicity.
    """
    check_beats_per_bar(beats_per_bar)
    fps = getattr(points_or_motion, "fps", None) if fps is None else fps
    if fps is None or not (np.isfinite(fps) and fps > 0):
        raise MeterError(f"fps must be a positive number, got {fps!r}")
    low, high = bpm_range
    if not (0 < low < high and np.isfinite(high)):
        raise MeterError(f"bpm_range must be (low, high) with 0 < low < high, got {bpm_range!r}")
    if start_s is None:
        times = getattr(points_or_motion, "times", None)
        start_s = float(times[0]) if times is not None else 0.0
    positions = movement_points(points_or_motion)
    n_frames = positions.shape[0]
    if n_frames < 2 * 60.0 / high * fps + 3:
        raise MeterError(
            f"{n_frames / fps:.2f} s of motion is too short to estimate a tempo in "
            f"{low:g}-{high:g} bpm; give a beat file or --bpm"
        )
    speed = summed_speed(positions, fps)
    tempo = estimate_tempo(speed, fps, (low, high))
    period = 60.0 / tempo.bpm * fps  # [frames]
    # Phase: fold the speed at the beat period and put the beats at its lowest point.
    phases = np.linspace(0.0, period, 96, endpoint=False)
    phase = phases[int(np.nanargmin(folded_mean(speed, period, phases)))]
    end_s = start_s + (n_frames - 1) / fps
    first = start_s + phase / fps
    beats = first + (60.0 / tempo.bpm) * np.arange(int(np.floor((end_s - first) * tempo.bpm / 60
                                                                  + 1e-9)) + 1)  # fmt: skip
    downbeat = beats[downbeat_phase(speed, fps, start_s, beats, beats_per_bar)]
    meter = regular_meter(60.0 / tempo.bpm, downbeat, start_s, end_s, beats_per_bar,
                          "estimated", tempo.periodicity)  # fmt: skip
    return replace(meter, strength=tempo.strength, runner_up=tempo.runner_up)


def downbeat_phase(speed, fps, start_s, beat_times, beats_per_bar) -> int:
    """Which of the first ``beats_per_bar`` beats is a downbeat, from the movement's accents.

    The accent of a beat is how deeply the body stops on it (summed speed at the beat, lower =
    stronger); the downbeat is the place in the bar whose beats stop deepest on average.

    Args:
        speed: Summed speed, shape (frames,), frame k at ``start_s + k / fps``.
        fps: Frame rate [1/s].
        start_s: Time of the first frame [s].
        beat_times: Beats [s], increasing.
        beats_per_bar: Beats in a bar.

    Returns:
        Index 0..beats_per_bar-1 into ``beat_times`` of the first downbeat (0 when the
        movement does not cover a beat).
    """
    at = (np.asarray(beat_times, dtype=float) - start_s) * fps
    inside = (at >= 0) & (at <= speed.size - 1)
    if not inside.any():
        return 0
    depth = np.interp(at, np.arange(speed.size), speed)
    place = np.arange(at.size) % beats_per_bar
    means = [depth[inside & (place == k)].mean() if (inside & (place == k)).any() else np.inf
             for k in range(beats_per_bar)]  # fmt: skip
    return int(np.argmin(means)) if beats_per_bar <= at.size else 0


__all__ = ["DEFAULT_BPM_RANGE", "TempoEstimate", "downbeat_phase", "estimate_meter",
           "estimate_tempo", "movement_points", "summed_speed"]
