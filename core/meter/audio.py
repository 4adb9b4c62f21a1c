"""The meter from the music: beats tracked in an audio file with librosa.

The song is decoded by soundfile (libsndfile: WAV, FLAC, OGG/Vorbis, Opus, MP3, AIFF and the
other formats ``soundfile.available_formats()`` lists; no network, no model weights, no
ffmpeg), mixed to mono and resampled to :data:`SAMPLE_RATE`. librosa's onset strength and
dynamic-programming beat tracker (Ellis 2007) give the beats. librosa finds no downbeats, so
the bar phase comes from the motion's accents (:func:`dancebench.meter.tempo.downbeat_phase`).

Times: the clip's frame at time t [s] (from the start of the motion file) plays with the song
at ``t + offset_s``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dancebench.common.errors import MeterError
from dancebench.common.stdio import quiet_stderr
from dancebench.meter.beats import Meter, TempoCandidate, _make_meter, check_beats_per_bar
from dancebench.meter.tempo import autocorrelation, downbeat_phase, movement_points, summed_speed

SAMPLE_RATE = 22050  # [1/s] librosa's default; its onset and beat parameters assume it
HOP = 512  # [samples] onset-strength frame step, 23 ms
CONTEXT_S = 5.0  # [s] of song decoded either side of the clip, for the tracker to settle in
SILENCE_PEAK = 1e-4  # peak amplitude (full scale 1) of music that is silent: -80 dBFS
INSTALL = "pip install 'dancebench[audio]'"
#: Tempi of the beat grids considered [beats/min]: librosa's choice, and its half or double
#: inside this range.
AUDIO_BPM_RANGE = (40.0, 320.0)
#: A beat and an onset match within this many onset frames (2 x 23 ms).
MATCH_FRAMES = 2


def _librosa():
    try:
        import librosa
        import soundfile
    except ImportError as error:
        raise MeterError(f"--audio needs librosa and soundfile ({error.name} is not installed): "
                         f"{INSTALL}") from None  # fmt: skip
    return librosa, soundfile


def read_song(path: str | Path, start_s: float, end_s: float) -> tuple[np.ndarray, float, float]:
    """The song between ``start_s`` and ``end_s`` [s] (clamped to the song), mono, resampled.

    Returns:
        samples: Shape (n,), at :data:`SAMPLE_RATE`.
        first_s: Song time of ``samples[0]`` [s].
        duration_s: Length of the whole song [s].

    Raises:
        MeterError: not a file soundfile can decode (names the file).
    """
    librosa, soundfile = _librosa()
    try:
        with quiet_stderr():  # libmpg123 prints its resync notes on a damaged MP3
            info = soundfile.info(str(path))
            rate = info.samplerate
            first = max(int(np.floor(start_s * rate)), 0)
            stop = min(int(np.ceil(end_s * rate)), info.frames)
            data, _ = soundfile.read(str(path), start=first, stop=max(stop, first),
                                     dtype="float64", always_2d=True)  # fmt: skip
    except (RuntimeError, OSError, ValueError, TypeError) as error:  # LibsndfileError is both
        raise MeterError(f"{path}: not an audio file soundfile can decode "
                         f"({_reason(error)})") from None  # fmt: skip
    if info.frames <= 0 or rate <= 0:
        raise MeterError(f"{path}: the audio file holds no samples")
    mono = data.mean(axis=1)
    if rate != SAMPLE_RATE and mono.size:
        mono = librosa.resample(mono, orig_sr=rate, target_sr=SAMPLE_RATE)
    return mono, first / rate, info.frames / rate


def meter_from_audio(
    path: str | Path,
    points_or_motion,
    fps: float | None = None,
    *,
    offset_s: float = 0.0,
    beats_per_bar: int = 2,
    start_s: float | None = None,
) -> Meter:
    """The beats of the music over the clip, with bars placed by the motion's accents.

    Args:
        path: The song (any format soundfile decodes).
        points_or_motion: The clip, as for :func:`dancebench.meter.tempo.estimate_meter`.
        fps: Its frame rate [1/s]; a Motion's when omitted.
        offset_s: Where the clip starts in the song [s] (song time of motion time 0), >= 0.
        beats_per_bar: Beats in a bar.
        start_s: Motion time of the first frame [s]; a Motion's ``times[0]``, else 0.

    Returns:
        A Meter with ``source = "audio"``: the tracked beats inside the clip, in motion time;
        ``bpm`` from the beats' period (:func:`beat_period`); ``confidence`` the onset strength's
        autocorrelation at one beat over the clip (0..1); ``strength`` and ``runner_up`` how
        well the grid's beats and its half or double tempo's coincide with the music's strong
        onsets (:func:`_octave_grids`); of librosa's tempo, its half and its double, the one
        that coincides best is kept.

    Raises:
        MeterError: librosa missing, a file that is not audio, a song shorter than the clip,
            music that is silent over the clip, or fewer than two beats in it.
    """
    check_beats_per_bar(beats_per_bar)
    if not (np.isfinite(offset_s) and offset_s >= 0):
        raise MeterError(f"--audio-offset must be a time >= 0 in seconds, got {offset_s!r}")
    fps = getattr(points_or_motion, "fps", None) if fps is None else fps
    if fps is None or not (np.isfinite(fps) and fps > 0):
        raise MeterError(f"fps must be a positive number, got {fps!r}")
    if start_s is None:
        times = getattr(points_or_motion, "times", None)
        start_s = float(times[0]) if times is not None else 0.0
    positions = movement_points(points_or_motion)
    end_s = start_s + (positions.shape[0] - 1) / fps
    clip_start, clip_end = offset_s + start_s, offset_s + end_s  # [s] song time
    librosa, _ = _librosa()
    samples, first_s, song_s = read_song(path, clip_start - CONTEXT_S, clip_end + CONTEXT_S)
    if song_s + 0.5 / fps < clip_end:
        raise MeterError(
            f"{path}: the song is {song_s:.2f} s long, shorter than the clip, which needs it to "
            f"{clip_end:.2f} s (--audio-offset {offset_s:g} s + {end_s:.2f} s of motion)"
        )
    inside = slice(int((clip_start - first_s) * SAMPLE_RATE),
                   int(np.ceil((clip_end - first_s) * SAMPLE_RATE)) + 1)  # fmt: skip
    peak = float(np.abs(samples[inside]).max()) if samples[inside].size else 0.0
    if not peak >= SILENCE_PEAK:
        level = "-inf" if peak == 0 else f"{20 * np.log10(peak):.0f}"
        raise MeterError(f"{path}: the music is silent over the clip ({clip_start:.2f}-"
                         f"{clip_end:.2f} s of the song, peak {level} dBFS)")  # fmt: skip
    envelope = librosa.onset.onset_strength(y=samples, sr=SAMPLE_RATE, hop_length=HOP)
    env_rate = SAMPLE_RATE / HOP  # [1/s]
    env_first = int(max(clip_start - first_s, 0.0) * env_rate)
    env_stop = int(np.ceil((clip_end - first_s) * env_rate)) + 1
    tracked = _octave_grids(librosa, envelope, (env_first, env_stop))
    chosen = _fastest_strong(tracked)
    song_beats, strength = tracked[chosen]
    beats = song_beats + first_s - offset_s  # [s] motion time
    beats = beats[(beats >= start_s) & (beats <= end_s)]
    if beats.size < 2:
        raise MeterError(f"{path}: {beats.size} beat(s) found in the music over the clip "
                         f"({clip_start:.2f}-{clip_end:.2f} s of the song); at least two "
                         "are needed")  # fmt: skip
    period = beat_period(beats)
    bpm = 60.0 / period
    rho = autocorrelation(envelope[env_first:env_stop])
    lag = period * env_rate
    confidence = float(np.interp(lag, np.arange(rho.size), rho)) if lag < rho.size - 1 else 0.0
    others = [k for k in tracked if k != chosen]
    runner = max(others, key=lambda k: tracked[k][1]) if others else None
    # its own beats fit the music worse, so its tempo is taken as the octave it stands for
    runner_up = None if runner is None else TempoCandidate(
        bpm * runner / chosen,
        float(np.clip(tracked[runner][1], 0.0, 1.0)))  # fmt: skip
    strength = float(np.clip(strength, 0.0, 1.0))
    speed = summed_speed(positions, fps)
    phase = downbeat_phase(speed, fps, start_s, beats, beats_per_bar)
    positions_in_bar = (np.arange(beats.size) - phase) % beats_per_bar
    meter = _make_meter(beats, positions_in_bar, beats_per_bar, "audio", bpm,
                        float(np.clip(confidence, 0.0, 1.0)))  # fmt: skip
    from dataclasses import replace

    return replace(meter, strength=strength, runner_up=runner_up)


def beat_period(beats: np.ndarray) -> float:
    """The beat period [s] of beat times: the slope of a line through them, each numbered by
    its distance from the first in periods (a missed beat keeps its number).

    librosa tracks at a whole number of onset frames per beat and catches up with the music by
    a frame now and then, so the median interval is off by up to half a frame (2 % at 120
    bpm); the fit averages the catching up.
    """
    beats = np.asarray(beats, dtype=float)
    period = float(np.median(np.diff(beats)))
    if beats.size < 3:
        return period
    for _ in range(3):  # the median may be half a frame off: number again with the fit's
        index = np.round((beats - beats[0]) / period)
        if np.unique(index).size < 2:
            break
        period = float(np.polyfit(index, beats, 1)[0])
    return period


def _octave_grids(librosa, envelope, window) -> dict[float, tuple[np.ndarray, float]]:
    """Beats tracked at librosa's tempo and at its half and double, each with its strength.

    Returns:
        ``{ratio: (beat times in the decoded song [s], strength)}`` for ratio 0.5, 1, 2 (those
        in :data:`AUDIO_BPM_RANGE`). Strength (:func:`grid_strength`): how well the grid's
        beats and the music's onsets coincide inside the clip's ``window`` (envelope
        frames), 0..1.
    """
    tempo, _ = librosa.beat.beat_track(onset_envelope=envelope, sr=SAMPLE_RATE, hop_length=HOP,
                                       trim=False)  # fmt: skip
    tempo = float(np.atleast_1d(tempo)[0])
    first, stop = window
    low, high = AUDIO_BPM_RANGE
    grids = {}
    for ratio in (0.5, 1.0, 2.0):
        if ratio != 1.0 and not low <= ratio * tempo <= high:
            continue
        _, frames = librosa.beat.beat_track(onset_envelope=envelope, sr=SAMPLE_RATE,
                                            hop_length=HOP, bpm=ratio * tempo,
                                            trim=False)  # fmt: skip
        frames = np.asarray(frames, dtype=int)
        inside = frames[(frames >= first) & (frames < stop)] - first
        strength = grid_strength(envelope[first:stop], inside)
        times = librosa.frames_to_time(frames, sr=SAMPLE_RATE, hop_length=HOP)
        grids[ratio] = (np.asarray(times, dtype=float), strength)
    return grids


def grid_strength(envelope: np.ndarray, beats: np.ndarray) -> float:
    """How well beats (envelope frames) and onsets coincide: 2PR / (P + R), 0..1.

    P (precision): the mean onset strength at the beats (the highest within
    :data:`MATCH_FRAMES`), each over the strongest onsets' level (the 99th percentile) and
    at most 1. R (recall): the share of the onset peaks' strength that lies within
    :data:`MATCH_FRAMES` of a beat. A grid at half the tempo misses half of the onsets
    (R about 1/2); one at double the tempo puts every other beat between them (P about 1/2).
    """
    if beats.size == 0 or envelope.size < 3:
        return 0.0
    level = float(np.percentile(envelope, 99))
    if not level > 0:
        return 0.0
    near = np.clip(beats[:, None] + np.arange(-MATCH_FRAMES, MATCH_FRAMES + 1), 0,
                   envelope.size - 1)  # fmt: skip
    precision = float(np.minimum(envelope[near].max(axis=1) / level, 1.0).mean())
    middle = envelope[1:-1]
    peaks = np.flatnonzero((middle > envelope[:-2]) & (middle >= envelope[2:])) + 1
    if peaks.size == 0:
        return 0.0
    hit = np.abs(peaks[:, None] - beats[None, :]).min(axis=1) <= MATCH_FRAMES
    recall = float(envelope[peaks][hit].sum() / envelope[peaks].sum())
    return 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)


def _fastest_strong(grids) -> float:
    """The grid with the highest strength (the faster one of equals)."""
    best = max(strength for _, strength in grids.values())
    return max(r for r, (_, strength) in grids.items() if strength >= best - 1e-12)


def _reason(error: Exception) -> str:
    """libsndfile's reason, on one line. It says "File does not exist or is not a regular
    file" of every file it cannot open, existing ones of a format it does not know too; the
    caller has checked the file exists, so that is said as what it means."""
    reason = " ".join(str(error).split()) or type(error).__name__
    if "does not exist or is not a regular file" in reason:
        return "a damaged file, or a format libsndfile does not know"
    return reason


def check_audio_file(path: str | Path) -> float:
    """The song's length [s], reading only its header (a cheap check before any work).

    Raises:
        MeterError: librosa missing, or not a file soundfile can decode.
    """
    _, soundfile = _librosa()
    try:
        with quiet_stderr():
            info = soundfile.info(str(path))
    except (RuntimeError, OSError, ValueError, TypeError) as error:
        raise MeterError(f"{path}: not an audio file soundfile can decode "
                         f"({_reason(error)})") from None  # fmt: skip
    if info.frames <= 0:
        raise MeterError(f"{path}: the audio file holds no samples")
    return info.frames / info.samplerate


__all__ = ["check_audio_file", "meter_from_audio", "read_song"]
