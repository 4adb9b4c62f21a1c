"""Estimating the musical meter from the motion alone: tempo, beat phase and downbeats.

Used when no beat file, BPM or music is given. Times are seconds; positions metres, z-up.
"""

from __future__ import annotations

import numpy as np

from dancebench.common.errors import MeterError
from dancebench.meter.beats import Meter, check_beats_per_bar, regular_meter

# --- Estimating the meter from the motion -------------------------------------------------
#
# Tempo is the period at which the dancer's summed joint speed repeats (autocorrelation).
# Speed, not velocity: a sway across a 2-beat bar has one velocity cycle per bar but one stop
# per beat, and the stops are what dancers place on the beat. Phase puts the beats on the
# stops (minima of summed speed), the "kinematic beats" of Li et al. 2021 (AIST++).

# A shorter lag whose autocorrelation peak reaches this fraction of the best peak wins:
# a periodic signal repeats at every multiple of its period, and the period is the shortest.
SHORTER_PEAK_FRACTION = 0.9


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


def estimate_period(speed: np.ndarray, lag_range: tuple[float, float]) -> tuple[float, float]:
    """Beat period [frames] and its autocorrelation (0..1) from a summed-speed signal.

    Args:
        speed: Shape (frames,).
        lag_range: Shortest and longest admissible period [frames].

    Raises:
        MeterError: the signal has no repeating peak in the range.
    """
    rho = autocorrelation(speed)
    lo, hi = max(int(np.floor(lag_range[0])), 1), int(np.ceil(lag_range[1]))
    hi = min(hi, rho.size - 2)
    lags = np.arange(lo, hi + 1)
    if lags.size == 0:
        raise MeterError("motion too short for the tempo range")
    is_peak = (rho[lags] >= rho[lags - 1]) & (rho[lags] > rho[lags + 1])
    peaks = lags[is_peak]
    if peaks.size == 0:
        raise MeterError("the movement shows no repeating period in the tempo range")
    best = rho[peaks].max()
    # With no positive peak the best one is kept; its confidence is then 0.
    near_best = rho[peaks] >= (SHORTER_PEAK_FRACTION * best if best > 0 else best)
    lag = int(peaks[np.flatnonzero(near_best)[0]])
    period = _parabolic_peak(rho, lag)
    # Later repeats at 2, 3, ... periods pin the period down more finely than one peak can.
    repeats, weights = [period], [1.0]
    k = 2
    while round(k * period) + 2 < rho.size // 2:
        centre = int(round(k * period))
        span = max(1, int(0.1 * period))
        window = np.arange(centre - span, centre + span + 1)
        i = int(window[np.argmax(rho[window])])
        if 0 < i - window[0] < window.size - 1 and rho[i] > 0.5 * rho[lag]:
            repeats.append(_parabolic_peak(rho, i) / k)
            weights.append(float(k))
        k += 1
    period = float(np.average(repeats, weights=np.square(weights)))
    return period, float(np.clip(rho[lag], 0.0, 1.0))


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
    bpm_range: tuple[float, float] = (60.0, 180.0),
    *,
    start_s: float | None = None,
) -> Meter:
    """Estimate tempo, beat phase and downbeats from the movement alone.

    Tempo: the beat period is the lag at which the summed joint speed repeats best
    (:func:`estimate_period`), within ``bpm_range``. Phase: beats fall where the body comes
    to rest (minima of summed speed, averaged over all beats). Downbeat: the beat of the bar
    with the deepest average stop. ``confidence`` is the speed's autocorrelation at one beat.

    Args:
        points_or_motion: A Motion, a dict of body points (label -> (frames, 3)), or an
            array (frames, 3) / (frames, points, 3); metres, z-up.
        fps: Frame rate [1/s]; taken from a Motion when omitted.
        beats_per_bar: Beats in a bar.
        bpm_range: Admissible tempi [beats/min].
        start_s: Time of the first frame [s]; a Motion's ``times[0]``, else 0.

    Raises:
        MeterError: bad arguments, a clip shorter than two periods, or no periodicity.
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
    longest = 60.0 / low * fps
    if n_frames < 2 * 60.0 / high * fps + 3:
        raise MeterError(
            f"{n_frames / fps:.2f} s of motion is too short to estimate a tempo in "
            f"{low:g}-{high:g} bpm; give a beat file or --bpm"
        )
    speed = remove_trend(summed_speed(positions, fps), longest)
    period, confidence = estimate_period(speed, (60.0 / high * fps, min(longest, n_frames / 2)))
    # Phase: fold the speed at the beat period and put the beats at its lowest point.
    phases = np.linspace(0.0, period, 96, endpoint=False)
    phase = phases[int(np.nanargmin(folded_mean(speed, period, phases)))]
    # Downbeat: of the bar's beats, the one with the deepest average stop.
    in_bar = phase + period * np.arange(beats_per_bar)
    depth = folded_mean(speed, period * beats_per_bar, in_bar)
    downbeat = start_s + in_bar[int(np.nanargmin(depth))] / fps
    end_s = start_s + (n_frames - 1) / fps
    return regular_meter(period / fps, downbeat, start_s, end_s, beats_per_bar, "estimated",
                          confidence)  # fmt: skip


__all__ = ["estimate_meter"]
