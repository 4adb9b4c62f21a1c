"""Estimating the musical meter from the motion alone: tempo, beat phase and downbeats.

Used when no beat file, BPM or music is given. Times are seconds; positions metres, z-up.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dancebench.common.errors import MeterError
from dancebench.meter.beats import Meter, TempoCandidate, check_beats_per_bar, regular_meter

# --- Estimating the meter from the motion -------------------------------------------------
#
# The tempo is the beat level chosen among candidates at octave and triple relations of the
# motion's periodicities, on the evidence of the steps, the waist, the accents and a prior
# over dance tempi (:mod:`dancebench.meter.beat_level`); the beat phase and the downbeat
# follow from where the body stops (below).

#: Admissible tempi [beats/min]: slow dances to salsa music at 150-220 bpm and beyond.
DEFAULT_BPM_RANGE = (40.0, 240.0)
#: [beats/min] the tempo a motion with no periodicity at all is danced to (confidence 0): the
#: common default of music software, inside the dance-tempo prior's flat band (84-208)
FALLBACK_BPM = 120.0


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


def autocorrelation(signal: np.ndarray) -> np.ndarray:
    """Normalised, unbiased autocorrelation of a 1-D signal (mean removed); 1 at lag 0."""
    centred = signal - signal.mean()
    n = centred.size
    size = 1 << (2 * n - 1).bit_length()  # zero padding makes the FFT's correlation linear
    spectrum = np.fft.rfft(centred, size)
    r = np.fft.irfft(np.abs(spectrum) ** 2, size)[:n] / (n - np.arange(n))
    return r / r[0] if r[0] > 0 else np.zeros(n)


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


def _feet(points_or_motion):
    """(world body-model labels with the feet, body height [m]) of a Motion or a dict of
    labels, for the step and waist evidence; (None, None) when there are no feet."""
    from dancebench.mocap.body_model import body_points

    data, height = points_or_motion, None
    if hasattr(data, "positions"):
        if getattr(data, "rig", None) is None:
            return None, None
        height = getattr(data, "body_height_m", None)
        data = body_points(data)
    if isinstance(data, dict) and {"LANK", "RANK", "LFOOT", "RFOOT", "LHIP", "RHIP",
                                   "CHIP"} <= data.keys():  # fmt: skip
        return data, height
    return None, None


def check_bpm_range(bpm_range) -> tuple[float, float]:
    """``bpm_range`` as (low, high) [beats/min], or MeterError naming what is wrong."""
    try:
        low, high = (float(v) for v in bpm_range)
    except (TypeError, ValueError):
        raise MeterError(f"bpm_range must be (low, high) in beats/min, got {bpm_range!r}") \
            from None  # fmt: skip
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise MeterError(f"bpm_range must be (low, high) with 0 < low < high, got "
                         f"{low:g}-{high:g}")  # fmt: skip
    return low, high


def estimate_meter(
    points_or_motion,
    fps: float | None = None,
    beats_per_bar: int = 2,
    bpm_range: tuple[float, float] = DEFAULT_BPM_RANGE,
    *,
    start_s: float | None = None,
) -> Meter:
    """Estimate tempo, beat phase and downbeats from the movement alone.

    Tempo: the beat level :func:`dancebench.meter.beat_level.choose_beat_level` chooses
    within ``bpm_range``; ``confidence`` is its calibrated probability of being right,
    ``candidates`` every tempo it was chosen from, ``runner_up`` the second. Phase: beats
    fall where the body comes to rest (minima of summed speed, averaged over all beats).
    Downbeat: :func:`downbeat_phase`.

    Args:
        points_or_motion: A Motion, a dict of body points (label -> (frames, 3)), or an
            array (frames, 3) / (frames, points, 3); metres, z-up. The steps and the waist
            count as evidence only with the feet (a Motion with a rig, or the labels).
        fps: Frame rate [1/s]; taken from a Motion when omitted.
        beats_per_bar: Beats in a bar.
        bpm_range: Admissible tempi [beats/min].
        start_s: Time of the first frame [s]; a Motion's ``times[0]``, else 0.

    Raises:
        MeterError: bad arguments, a clip shorter than two beats, or no periodicity.
    """
    from dancebench.meter.beat_level import choose_beat_level

    check_beats_per_bar(beats_per_bar)
    fps = getattr(points_or_motion, "fps", None) if fps is None else fps
    if fps is None or not (np.isfinite(fps) and fps > 0):
        raise MeterError(f"fps must be a positive number, got {fps!r}")
    low, high = check_bpm_range(bpm_range)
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
    feet, height = _feet(points_or_motion)
    end_s = start_s + (n_frames - 1) / fps
    try:
        level = choose_beat_level(positions, fps, feet, height, (low, high))
    except MeterError:
        if (low, high) != DEFAULT_BPM_RANGE:
            raise  # a range the user asked for: no tempo in it is theirs to widen
        # Valid motion with no tempo at all (a still pose): still a dance, at a guessed
        # tempo whose confidence 0 says so (the run warns and names --bpm, --beats, --audio)
        meter = regular_meter(60.0 / FALLBACK_BPM, start_s, start_s, end_s, beats_per_bar,
                              "estimated", 0.0)  # fmt: skip
        return replace(meter, strength=0.0, candidates=(), runner_up=None)
    speed = summed_speed(positions, fps)
    period = 60.0 / level.bpm * fps  # [frames]
    # Phase: fold the speed at the beat period and put the beats at its lowest point.
    phases = np.linspace(0.0, period, 96, endpoint=False)
    phase = phases[int(np.nanargmin(folded_mean(speed, period, phases)))]
    first = start_s + phase / fps
    beats = first + (60.0 / level.bpm) * np.arange(int(np.floor((end_s - first) * level.bpm / 60
                                                                  + 1e-9)) + 1)  # fmt: skip
    downbeat = beats[downbeat_phase(speed, fps, start_s, beats, beats_per_bar)]
    meter = regular_meter(60.0 / level.bpm, downbeat, start_s, end_s, beats_per_bar,
                          "estimated", level.confidence)  # fmt: skip
    found = tuple(TempoCandidate(c.bpm, c.probability, c.score, c.made_from, c.evidence)
                  for c in level.candidates)  # fmt: skip
    return replace(meter, strength=level.confidence, candidates=found,
                   runner_up=found[1] if len(found) > 1 else None)


def meter_from_clip(other, motion, beats_per_bar: int = 2,
                    bpm_range: tuple[float, float] = DEFAULT_BPM_RANGE) -> Meter:  # fmt: skip
    """The meter estimated from ``other`` (a Motion: a partner's clip of the same recording)
    laid over ``motion``'s frames: the same tempo and the same downbeats, continued over
    ``motion``'s time span. The two clips' times must share their origin (captured together,
    as a couple's partners are); source ``"clip"``, ``from_clip`` the other's path.

    Raises:
        MeterError: as :func:`estimate_meter` for ``other``.
    """
    estimated = estimate_meter(other, beats_per_bar=beats_per_bar, bpm_range=bpm_range)
    start = float(motion.times[0])
    end = start + (motion.n_frames - 1) / motion.fps
    meter = regular_meter(60.0 / estimated.bpm, estimated.offset_s, start, end, beats_per_bar,
                          "clip", estimated.confidence)  # fmt: skip
    return replace(meter, strength=estimated.strength, runner_up=estimated.runner_up,
                   candidates=estimated.candidates, from_clip=str(other.path))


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


__all__ = ["DEFAULT_BPM_RANGE", "check_bpm_range", "downbeat_phase", "estimate_meter",
           "meter_from_clip", "movement_points", "summed_speed"]
