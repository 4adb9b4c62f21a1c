"""Musical meter: a beat grid, its bars, and the metrical classes of motion frames.

A :class:`Meter` comes from one of these sources:

- ``"file"``: a beat annotation file (:func:`meter_from_beat_file`);
- ``"bpm"``: a tempo and the time of a downbeat (:func:`meter_from_bpm`);
- ``"estimated"``: the motion itself (:func:`dancebench.meter.tempo.estimate_meter`), when nothing
  else is known;
- ``"clip"``: the motion of another clip of the same recording (a partner's;
  :func:`dancebench.meter.tempo.meter_from_clip`);
- ``"audio"``: the music (:func:`dancebench.meter.audio.meter_from_audio`).

Metrical classes (:func:`metrical_classes`) subdivide each bar at a resolution: ``bar`` (one
class), ``beat``, ``half`` (half-beats) or ``quarter`` (quarter-beats). The paper's default,
2 beats per bar at quarter-beat resolution, gives 8 classes. Times are seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np

from dancebench.common.errors import BeatFileError, MeterError
from dancebench.common.files import read_text

SUBDIVISIONS = {"bar": 1, "beat": 1, "half": 2, "quarter": 4}


@dataclass(frozen=True)
class TempoCandidate:
    """A tempo [beats/min] and the strength (0..1) of the evidence for it.

    For the motion meter, ``strength`` is the candidate's probability of being the beat
    (:mod:`dancebench.meter.beat_level`), ``score`` its log-odds score, ``made_from`` how
    the candidate was made and ``evidence`` the measures it was scored on.
    """

    bpm: float
    strength: float
    score: float | None = None
    made_from: str | None = None
    evidence: dict | None = None


@dataclass(frozen=True)
class Meter:
    """A beat grid with bars.

    Attributes:
        beat_times: Time of every beat [s], strictly increasing. Shape (beats,).
        bar_positions: Position of each beat in its bar, 0 = downbeat. Shape (beats,).
        beats_per_bar: Beats in a bar.
        source: "file", "bpm", "estimated", "clip" or "audio".
        bpm: Tempo [beats/min] (the median beat interval's, for a file).
        offset_s: Time of the first downbeat [s].
        confidence: How far the grid can be trusted, 0..1. 1.0 for "file" and "bpm" (the
            user's own). For "estimated" and "clip", the calibrated probability that the
            tempo is right (+-4 %, octave-correct; :mod:`dancebench.meter.beat_level`): on
            dances the calibration did not see, a confidence >= 0.5 was right at least 90 %
            of the time. For "audio", how strongly the music's onset strength repeats after
            one beat (its autocorrelation at the beat period, negative values clipped to 0).
            Below about 0.3 the grid is a guess.
        strength: For "estimated" and "audio", the strength (0..1) of the evidence for
            ``bpm`` against its alternatives (for "estimated", its probability, the
            confidence); None otherwise.
        runner_up: For "estimated" and "audio", the closest alternative tempo, with its
            strength; None otherwise or when there is none. (For "audio", the tempo at half
            or double ``bpm``; for "estimated", the second most probable candidate.)
        candidates: For "estimated" (and "clip"), every candidate tempo the beat level was
            chosen from, most probable first (the first is ``bpm``); empty otherwise.
        from_clip: For "clip", the clip whose motion the meter was estimated from.
    """

    beat_times: np.ndarray
    bar_positions: np.ndarray
    beats_per_bar: int
    source: str
    bpm: float
    offset_s: float
    confidence: float
    strength: float | None = None
    runner_up: TempoCandidate | None = None
    candidates: tuple[TempoCandidate, ...] = ()
    from_clip: str | None = None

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


def check_beats_per_bar(beats_per_bar) -> None:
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
    check_beats_per_bar(beats_per_bar)
    path = str(path)
    lines = read_text(path, "beat file", "beats", BeatFileError).splitlines()

    def fail(line: int, problem: str) -> NoReturn:
        raise BeatFileError(f"{path}:{line}: {problem}")

    times: list[tuple[float, int]] = []
    positions: list[int] = []
    with_position = None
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
    bar_positions: list[int] | np.ndarray = positions
    if not with_position:
        bar_positions = np.arange(beats.size) % beats_per_bar
    elif 0 not in positions:
        fail(times[0][1], f"no beat has position 1 (a downbeat) in {beats.size} beats")
    bpm = 60.0 / float(np.median(np.diff(beats)))
    return _make_meter(beats, bar_positions, beats_per_bar, "file", bpm, 1.0)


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
    check_beats_per_bar(beats_per_bar)
    if not (np.isfinite(bpm) and bpm > 0):
        raise MeterError(f"bpm must be a positive number, got {bpm!r}")
    if bpm > MAX_BPM:  # beyond any music, and a grid of 10^8 beats would exhaust memory
        raise MeterError(f"bpm must be at most {MAX_BPM:g}, got {bpm:g}")
    if not np.isfinite(offset_s):
        raise MeterError(f"offset must be a finite time in seconds, got {offset_s!r}")
    return regular_meter(60.0 / bpm, offset_s, 0.0, duration_s, beats_per_bar, "bpm", 1.0)


def regular_meter(period, downbeat, start, end, beats_per_bar, source, confidence) -> Meter:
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


def beat_f_measure(estimated, reference, window_s: float = 0.07) -> float:
    """The beat-tracking F-measure (MIREX): each reference beat matches at most one estimated
    beat within ``window_s`` [s] and vice versa; F = 2 P R / (P + R) with P the matched share
    of the estimated beats and R of the reference beats. 0 when either is empty."""
    estimated = np.sort(np.asarray(estimated, dtype=float))
    reference = np.sort(np.asarray(reference, dtype=float))
    if estimated.size == 0 or reference.size == 0:
        return 0.0
    # Greedy matching in time order is optimal here: a window narrower than half the beat
    # interval lets a beat reach at most one neighbour on either side.
    matched, i, j = 0, 0, 0
    while i < estimated.size and j < reference.size:
        gap = estimated[i] - reference[j]
        if abs(gap) <= window_s:
            matched, i, j = matched + 1, i + 1, j + 1
        elif gap < 0:
            i += 1
        else:
            j += 1
    if matched == 0:
        return 0.0
    precision, recall = matched / estimated.size, matched / reference.size
    return 2 * precision * recall / (precision + recall)


def _nearest(sorted_values: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the nearest element of ``sorted_values`` for each query."""
    right = np.clip(np.searchsorted(sorted_values, queries), 1, sorted_values.size - 1)
    left = right - 1
    if sorted_values.size == 1:
        return np.zeros(queries.shape, dtype=int)
    closer_left = (queries - sorted_values[left]) <= (sorted_values[right] - queries)
    return np.where(closer_left, left, right)


__all__ = ["Meter", "TempoCandidate", "beat_f_measure", "grid_points", "meter_from_beat_file",
           "meter_from_bpm", "metrical_classes"]
