"""Musical meter: a beat grid, its bars, and the metrical classes of motion frames.

A :class:`Meter` comes from one of three sources:

- ``"file"``: a beat annotation file (:func:`meter_from_beat_file`);
- ``"bpm"``: a tempo and the time of a downbeat (:func:`meter_from_bpm`);
- ``"estimated"``: the motion itself (:func:`estimate_meter`), when nothing else is known.

Metrical classes (:func:`metrical_classes`) subdivide each bar at a resolution: ``bar`` (one
class), ``beat``, ``half`` (half-beats) or ``quarter`` (quarter-beats). The paper's default,
2 beats per bar at quarter-beat resolution, gives 8 classes. Times are seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import BeatFileError, MeterError

SUBDIVISIONS = {"bar": 1, "beat": 1, "half": 2, "quarter": 4}


@dataclass(frozen=True)
class Meter:
    """A beat grid with bars.

    Attributes:
        beat_times: Time of every beat [s], strictly increasing. Shape (beats,).
        bar_positions: Position of each beat in its bar, 0 = downbeat. Shape (beats,).
        beats_per_bar: Beats in a bar.
        source: "file", "bpm" or "estimated".
        bpm: Tempo [beats/min] (the median beat interval's, for a file).
        offset_s: Time of the first downbeat [s].
        confidence: 1.0 for "file" and "bpm"; for "estimated", how strongly the movement
            repeats after one beat (autocorrelation at the beat lag, 0..1).
    """

    beat_times: np.ndarray
    bar_positions: np.ndarray
    beats_per_bar: int
    source: str
    bpm: float
    offset_s: float
    confidence: float

    @property
    def downbeat_index(self) -> int:
        """Index in ``beat_times`` of the first downbeat."""
        return int(np.flatnonzero(self.bar_positions == 0)[0])


def _make_meter(beats, positions, beats_per_bar, source, bpm, confidence) -> Meter:
    beats = np.array(beats, dtype=float)  # copies: the read-only flag must not leak out
    positions = np.array(positions, dtype=int)
    beats.setflags(write=False)
    positions.setflags(write=False)
    downbeats = beats[positions == 0]
    if downbeats.size == 0:
        raise MeterError(f"no downbeat among {beats.size} beats: cannot place the bars")
    return Meter(beats, positions, beats_per_bar, source, float(bpm), float(downbeats[0]),
                 float(confidence))  # fmt: skip


def _check_beats_per_bar(beats_per_bar) -> None:
    if (
        isinstance(beats_per_bar, bool)
        or not isinstance(beats_per_bar, int | np.integer)
        or beats_per_bar < 1
    ):
        raise MeterError(f"beats_per_bar must be a whole number >= 1, got {beats_per_bar!r}")


def meter_from_beat_file(path: str | Path, duration_s: float, beats_per_bar: int = 2) -> Meter:
    """Read a beat annotation file: one beat per line, ``time`` or ``time position``.

    ``time`` is seconds from the start of the motion file; ``position`` is the beat's place in
    its bar, counted from 1 (1 = downbeat), as in the common ``.beats`` format. Without
    positions the first beat is taken as a downbeat. ``#`` starts a comment; blank lines are
    ignored. The grid is exactly the file's beats.

    Args:
        path: The file.
        duration_s: Length of the motion [s]; every beat must lie in ``[0, duration_s]``.
        beats_per_bar: Beats in a bar; positions must be within 1..beats_per_bar.

    Raises:
        BeatFileError: ``"<file>:<line>: <problem>"``: unreadable, empty, fewer than two
            beats, a non-number, NaN/inf, negative, not strictly increasing, after the end of
            the motion, a bad position, or positions on some lines only.
    """
    _check_beats_per_bar(beats_per_bar)
    path = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise BeatFileError(f"{path}:0: cannot read beat file: {reason}") from error

    def fail(line: int, problem: str):
        raise BeatFileError(f"{path}:{line}: {problem}")

    times, positions, with_position = [], [], None
    for number, raw in enumerate(lines, start=1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        if len(words) > 2:
            fail(number, f"expected 'time' or 'time position', found {len(words)} values")
        try:
            time = float(words[0])
        except ValueError:
            fail(number, f"beat time is not a number: {words[0]!r}")
        if not np.isfinite(time):
            fail(number, f"beat time is not finite: {words[0]!r}")
        if time < 0:
            fail(number, f"negative beat time {time}")
        if times and time <= times[-1][0]:
            fail(number, f"beat times not increasing: {time} after {times[-1][0]}")
        if time > duration_s:
            fail(number, f"beat at {time} s is after the end of the motion ({duration_s:.3f} s)")
        if with_position is None:
            with_position = len(words) == 2
        elif with_position != (len(words) == 2):
            fail(number, "some lines give a bar position and some do not")
        if with_position:
            try:
                position = float(words[1])
            except ValueError:
                fail(number, f"bar position is not a number: {words[1]!r}")
            if position != int(position) or not 1 <= position <= beats_per_bar:
                fail(number, f"bar position {words[1]} is not a whole number in 1..{beats_per_bar}")
            positions.append(int(position) - 1)
        times.append((time, number))
    if not times:
        fail(max(len(lines), 1), "empty beat file: no beats")
    if len(times) < 2:
        fail(times[0][1], "only one beat: a grid needs at least two")
    beats = np.array([t for t, _ in times])
    if not with_position:
        positions = np.arange(beats.size) % beats_per_bar
    elif 0 not in positions:
        fail(times[0][1], f"no beat has position 1 (a downbeat) in {beats.size} beats")
    bpm = 60.0 / float(np.median(np.diff(beats)))
    return _make_meter(beats, positions, beats_per_bar, "file", bpm, 1.0)


MAX_BPM = 1000.0  # [beats/min] a 16th-note grid at this tempo is still coarser than 1 ms


def meter_from_bpm(bpm: float, offset_s: float, duration_s: float, beats_per_bar: int = 2) -> Meter:
    """A regular grid: beats at ``offset_s + k * 60 / bpm`` within ``[0, duration_s]``.

    Args:
        bpm: Tempo [beats/min], > 0.
        offset_s: Time of a downbeat [s]; beats before it are kept too, counted backwards.
        duration_s: Length of the motion [s].
        beats_per_bar: Beats in a bar.

    Raises:
        MeterError: bpm not > 0, a non-finite offset, or fewer than two beats fit.
    """
    _check_beats_per_bar(beats_per_bar)
    if not (np.isfinite(bpm) and bpm > 0):
        raise MeterError(f"bpm must be a positive number, got {bpm!r}")
    if bpm > MAX_BPM:  # beyond any music, and a grid of 10^8 beats would exhaust memory
        raise MeterError(f"bpm must be at most {MAX_BPM:g}, got {bpm:g}")
    if not np.isfinite(offset_s):
        raise MeterError(f"offset must be a finite time in seconds, got {offset_s!r}")
    return _regular_meter(60.0 / bpm, offset_s, 0.0, duration_s, beats_per_bar, "bpm", 1.0)


def _regular_meter(period, downbeat, start, end, beats_per_bar, source, confidence) -> Meter:
    first = int(np.ceil((start - downbeat) / period - 1e-9))
    last = int(np.floor((end - downbeat) / period + 1e-9))
    k = np.arange(first, last + 1)
    if k.size < 2:
        raise MeterError(
            f"a {60 / period:.1f} bpm grid has {k.size} beat(s) in {start:.3f}..{end:.3f} s; "
            "at least two are needed"
        )
    return _make_meter(downbeat + k * period, k % beats_per_bar, beats_per_bar, source,
                       60.0 / period, confidence)  # fmt: skip


def grid_points(meter: Meter, resolution: str = "quarter") -> tuple[np.ndarray, np.ndarray, int]:
    """Times and classes of the metrical points between the first and the last beat.

    Returns:
        times: Shape (points,) [s], increasing.
        classes: Class of each point, 0..n_classes-1 (position in the bar at ``resolution``).
        n_classes: Classes per bar.

    Raises:
        MeterError: unknown resolution.
    """
    if resolution not in SUBDIVISIONS:
        raise MeterError(f"resolution {resolution!r} is not one of {', '.join(SUBDIVISIONS)}")
    per_beat = SUBDIVISIONS[resolution]
    beats, positions = meter.beat_times, meter.bar_positions
    fractions = np.arange(per_beat) / per_beat
    times = (beats[:-1, None] + np.diff(beats)[:, None] * fractions).ravel()
    classes = (positions[:-1, None] * per_beat + np.arange(per_beat)).ravel()
    times = np.append(times, beats[-1])
    classes = np.append(classes, positions[-1] * per_beat)
    if resolution == "bar":
        keep = classes == 0
        return times[keep], classes[keep], 1
    return times, classes, meter.beats_per_bar * per_beat


def metrical_classes(
    meter: Meter, times: np.ndarray, resolution: str = "quarter", window: str = "point"
) -> tuple[np.ndarray, int]:
    """The metrical class of each motion frame.

    Args:
        meter: The beat grid.
        times: Frame times [s], increasing. Shape (frames,).
        resolution: "bar", "beat", "half" or "quarter".
        window: "point" (default): only the frame nearest each metrical point gets that
            point's class, as TGA samples a trajectory at the musical events; every other
            frame is -1. "nearest": every frame gets the class of the nearest metrical point
            (frames more than half a step outside the grid are -1).

    Returns:
        class_index: Class per frame, -1 for none. Shape (frames,), int.
        n_classes: Classes per bar (8 for 2 beats per bar at quarter-beat resolution).

    Raises:
        MeterError: unknown resolution or window, or a grid finer than the frame rate.
    """
    points, classes, n_classes = grid_points(meter, resolution)
    times = np.asarray(times, dtype=float)
    class_index = np.full(times.shape, -1, dtype=int)
    if window == "point":
        half_frame = 0.5 * np.median(np.diff(times)) if times.size > 1 else 0.0
        inside = (points >= times[0] - half_frame) & (points <= times[-1] + half_frame)
        frames = _nearest(times, points[inside])
        if np.unique(frames).size != frames.size:
            raise MeterError(
                f"{resolution} grid is finer than the frame rate: two metrical points share a frame"
            )
        class_index[frames] = classes[inside]
    elif window == "nearest":
        nearest = _nearest(points, times)
        step = np.diff(points)
        lead, tail = (step[0], step[-1]) if step.size else (0.0, 0.0)
        inside = (times >= points[0] - 0.5 * lead) & (times <= points[-1] + 0.5 * tail)
        class_index[inside] = classes[nearest[inside]]
    else:
        raise MeterError(f"window {window!r} is not one of point, nearest")
    return class_index, n_classes


def _nearest(sorted_values: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the nearest element of ``sorted_values`` for each query."""
    right = np.clip(np.searchsorted(sorted_values, queries), 1, sorted_values.size - 1)
    left = right - 1
    if sorted_values.size == 1:
        return np.zeros(queries.shape, dtype=int)
    closer_left = (queries - sorted_values[left]) <= (sorted_values[right] - queries)
    return np.where(closer_left, left, right)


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

    A :class:`core.mocap.Motion` or a dict with CHIP, LHIP, RHIP is put in the body frame
    (:func:`core.body_model.to_body_frame`) with CHIP's height added back, so the pelvis
    bounce counts but walking and spinning do not. A Motion without a rig map gives all its
    nodes as they are, and so does an array (frames, 3) or (frames, points, 3).
    """
    from core.body_model import body_points, to_body_frame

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
    _check_beats_per_bar(beats_per_bar)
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
    return _regular_meter(period / fps, downbeat, start_s, end_s, beats_per_bar, "estimated",
                          confidence)  # fmt: skip


__all__ = [
    "Meter", "estimate_meter", "grid_points", "meter_from_beat_file", "meter_from_bpm",
    "metrical_classes",
]  # fmt: skip
