"""Beats from music: audio made here (click tracks, a drum pattern) written as WAV files."""

import json
import subprocess
import sys
import wave

import numpy as np
import pytest

from dancebench import data
from dancebench.cli import main
from dancebench.common.errors import MeterError
from dancebench.meter.audio import meter_from_audio
from dancebench.meter.beats import beat_f_measure
from dancebench.mocap.load import load_motion

# the slow set: librosa's first beat tracking compiles for ~35 s (numba), and nearly every
# test here tracks beats
pytestmark = pytest.mark.slow

RATE = 22050


def write_wav(path, samples, rate=RATE, channels=1):
    """16-bit PCM with the standard library; ``samples`` in -1..1, shape (n,) or (n, ch)."""
    samples = np.asarray(samples, dtype=float).reshape(len(samples), channels)
    pcm = np.round(np.clip(samples, -1, 1) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(channels)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes(pcm.tobytes())
    return path


def decay(t, onset, decay_s):
    """An envelope that starts at ``onset`` [s] and decays with time constant ``decay_s``."""
    age = t - onset
    return np.where(age >= 0, np.exp(-np.clip(age, 0, None) / decay_s), 0.0)


def click_track(bpm, seconds, first=0.5):
    t = np.arange(int(seconds * RATE)) / RATE
    beats = np.arange(first, seconds - 0.05, 60 / bpm)
    y = sum(decay(t, b, 0.01) * np.sin(2 * np.pi * 1000.0 * t) for b in beats)
    return 0.5 * y, beats


def drum_pattern(bpm, seconds, first=0.4, seed=0):
    """Kick on beats 1 and 3, snare on 2 and 4, closed hi-hat on every eighth note."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    beat = 60 / bpm
    beats = np.arange(first, seconds - 0.05, beat)
    y = np.zeros_like(t)
    for k, b in enumerate(beats):
        if k % 2 == 0:  # kick: the beater's click, then a sine falling from 130 to 50 Hz
            pitch = 50 + 80 * np.exp(-np.clip(t - b, 0, None) / 0.03)
            y += 0.9 * decay(t, b, 0.15) * np.sin(2 * np.pi * np.cumsum(pitch) / RATE)
            y += 0.4 * decay(t, b, 0.004) * rng.standard_normal(t.size)
        else:  # snare: noise and a 190 Hz tone
            y += decay(t, b, 0.08) * (0.5 * rng.standard_normal(t.size)
                                       + 0.3 * np.sin(2 * np.pi * 190.0 * t))  # fmt: skip
        for h in (b, b + beat / 2):  # hi-hat: high-passed noise
            y += 0.1 * decay(t, h, 0.015) * np.diff(rng.standard_normal(t.size), prepend=0)
    return 0.6 * y / np.abs(y).max(), beats


def stepping(fps, seconds, bpm, first_beat, accent_every=2):
    """Points that stop on every beat of ``bpm``, deepest on every ``accent_every``-th."""
    t = np.arange(int(seconds * fps)) / fps
    u = (t - first_beat) * bpm / 60
    depth = np.where(np.floor(np.round(u, 6)) % accent_every == 0, 1.0, 0.6)
    speed = 1.0 - depth * np.cos(np.pi * u) ** 2
    position = np.cumsum(speed) / fps
    points = np.zeros((t.size, 2, 3))
    points[:, 0, 0] = 0.1 * np.sin(position)
    points[:, 1, 1] = 0.1 * np.cos(position)
    return points


CASES = [("click", 90.0), ("click", 120.0), ("click", 150.0), ("drums", 100.0),
         ("drums", 128.0), ("drums", 172.0)]  # fmt: skip


@pytest.mark.parametrize(("kind", "bpm"), CASES)
def test_beats_are_tracked_from_music(tmp_path, kind, bpm):
    song, reference = (click_track if kind == "click" else drum_pattern)(bpm, 24.0)
    path = write_wav(tmp_path / "song.wav", song)
    offset = 3.0  # the clip starts 3 s into the song
    motion = load_motion(data.default_clip(), trim_frames="auto")  # 14 s of salsa
    meter = meter_from_audio(path, motion, offset_s=offset)
    assert meter.source == "audio" and meter.beats_per_bar == 2
    expected = reference - offset
    expected = expected[(expected >= motion.times[0]) & (expected <= motion.times[-1])]
    assert beat_f_measure(meter.beat_times, expected, 0.07) >= 0.95
    assert meter.bpm == pytest.approx(bpm, rel=0.005)
    # clear music: above the 0.3 below which a grid is a guess
    assert 0.3 < meter.confidence <= 1 and 0 < meter.strength <= 1
    assert meter.runner_up.strength < meter.strength
    ratio = meter.runner_up.bpm / meter.bpm
    assert ratio in (pytest.approx(0.5, rel=0.03), pytest.approx(2.0, rel=0.03))
    assert motion.times[0] <= meter.beat_times[0] and meter.beat_times[-1] <= motion.times[-1]


def test_a_stereo_44k_song_gives_the_same_beats(tmp_path):
    song, reference = click_track(120.0, 16.0)
    t = np.arange(int(16.0 * 44100)) / 44100
    stereo = np.interp(t, np.arange(song.size) / RATE, song)
    mono = write_wav(tmp_path / "mono.wav", song)
    two = write_wav(tmp_path / "stereo.wav", np.stack([stereo, 0.5 * stereo], axis=1), 44100, 2)
    points = stepping(100.0, 10.0, 120.0, 0.5)
    a = meter_from_audio(mono, points, 100.0, offset_s=1.0)
    b = meter_from_audio(two, points, 100.0, offset_s=1.0)
    expected = reference - 1.0
    expected = expected[(expected >= 0) & (expected <= 9.99)]
    assert beat_f_measure(b.beat_times, expected, 0.07) >= 0.95
    np.testing.assert_allclose(b.beat_times, a.beat_times, atol=0.025)


def test_a_clip_late_in_the_song_gets_its_beats_in_motion_time(tmp_path):
    """``--audio-offset`` 12.3 s, beyond the CONTEXT_S decoded either side of the clip: the
    decoded window starts 7.3 s into the song, so a beat the tracker finds at window time w
    is at song time w + 7.3 s and at motion time w + 7.3 - 12.3 s (the window's start
    subtracted instead, or left out, puts the beats off the clicks or out of the clip). The
    clicks are 22 onset frames apart (0.5108 s, 117.45 bpm), so the onset strength repeats
    exactly one beat apart: the confidence, its autocorrelation one beat apart, is about 1
    (one frame off, where the clicks' onsets do not overlap, it is not)."""
    from dancebench.meter.audio import CONTEXT_S, HOP, SAMPLE_RATE

    offset, seconds, every = 12.3, 30.0, 22 * HOP  # [s], [s], [samples]
    assert offset > CONTEXT_S
    t = np.arange(int(seconds * RATE)) / RATE
    clicks = np.arange(int(0.3 * RATE), t.size - int(0.1 * RATE), every) / RATE  # song time
    song = 0.5 * sum(decay(t, c, 0.01) * np.sin(2 * np.pi * 1000.0 * t) for c in clicks)
    path = write_wav(tmp_path / "song.wav", song)
    period = every / SAMPLE_RATE
    meter = meter_from_audio(path, stepping(100.0, 10.0, 60 / period, 0.5), 100.0,
                             offset_s=offset)  # fmt: skip
    expected = clicks - offset
    expected = expected[(expected >= 0.0) & (expected <= 9.99)]
    assert meter.beat_times.size == expected.size == 20
    # within about a frame (23 ms) of each click: the tracker's grid is whole frames
    np.testing.assert_allclose(meter.beat_times, expected, atol=0.03)
    assert meter.bpm == pytest.approx(60 / period, rel=1e-3)
    assert meter.confidence > 0.95


@pytest.mark.parametrize("accented", [0, 1])
def test_the_bar_phase_comes_from_the_motions_accents(tmp_path, accented):
    # 120 bpm clicks give no downbeat; the dancer stops deepest on every other beat.
    song, reference = click_track(120.0, 12.0, first=0.25)
    path = write_wav(tmp_path / "song.wav", song)
    points = stepping(120.0, 10.0, 120.0, first_beat=0.25 + 0.5 * accented)
    meter = meter_from_audio(path, points, 120.0, offset_s=0.0)
    downbeats = meter.beat_times[meter.bar_positions == 0]
    # the deep stops are at 0.25 + 0.5 * accented + 1.0 * k
    error = (downbeats - 0.25 - 0.5 * accented + 0.5) % 1.0 - 0.5
    assert np.abs(error).max() < 0.07


def test_beat_f_measure_by_hand():
    reference = [1.0, 2.0, 3.0, 4.0]
    assert beat_f_measure(reference, reference) == 1.0
    # one beat 80 ms late (a miss and a false alarm), one extra: P = 3/5, R = 3/4
    estimated = [1.0, 2.08, 3.03, 3.5, 4.0]
    assert beat_f_measure(estimated, reference, 0.07) == pytest.approx(2 * 0.6 * 0.75 / 1.35)
    assert beat_f_measure([], reference) == 0.0


# --- bad audio: one line naming the file, nothing written ---------------------------------


def keyposes(tmp_path, *options):
    out = tmp_path / "table.json"
    try:
        code = main(["keyposes", *options, "--json", str(out)])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    return code, out


def test_keyposes_with_audio_records_the_beats(tmp_path):
    song, reference = click_track(150.0, 20.0)
    path = write_wav(tmp_path / "song.wav", song)
    code, out = keyposes(tmp_path, "--audio", str(path), "--audio-offset", "2.5")
    assert code == 0
    meter = json.loads(out.read_text())["meter"]
    assert meter["source"] == "audio" and meter["bpm"] == pytest.approx(150.0, rel=0.02)
    motion = load_motion(data.default_clip(), trim_frames="auto")
    expected = reference - 2.5
    expected = expected[(expected >= motion.times[0]) & (expected <= motion.times[-1])]
    assert beat_f_measure(meter["beat_times"], expected) >= 0.95
    assert meter["runner_up"]["bpm"] in (pytest.approx(75.0, rel=0.02),
                                         pytest.approx(300.0, rel=0.02))  # fmt: skip
    assert 0 <= meter["strength"] <= 1 and 0 <= meter["confidence"] <= 1


@pytest.mark.parametrize(
    ("make", "problem"),
    [
        (lambda p: p.write_text("HIERARCHY\nROOT hip\n"), "not an audio file soundfile can decode"),
        (lambda p: write_wav(p, np.zeros(20 * RATE)), "the music is silent over the clip"),
        (lambda p: write_wav(p, click_track(120.0, 8.0)[0]), "shorter than the clip"),
        (lambda p: write_wav(p, np.zeros(0)), "holds no samples"),
    ],
)
def test_bad_audio_is_one_line_and_writes_nothing(tmp_path, capsys, make, problem):
    path = tmp_path / "song.wav"
    make(path)
    code, out = keyposes(tmp_path, "--audio", str(path))
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.startswith(f"dancebench: error: {path}: ") and problem in err
    assert err.count("\n") == 1


@pytest.mark.parametrize(
    ("options", "problem"),
    [
        (["--audio", "missing.wav"], "missing.wav: no such audio file"),
        (["--audio-offset", "2"], "--audio-offset sets where the clip starts in the --audio"),
        (["--audio", "X", "--audio-offset", "-1"], "--audio-offset must be"),
        (["--audio", "X", "--bpm", "120"], "not allowed with argument"),
    ],
)
def test_bad_audio_options(tmp_path, capsys, options, problem):
    song = write_wav(tmp_path / "X", click_track(120.0, 20.0)[0])
    options = [str(song) if o == "X" else o for o in options]
    code, out = keyposes(tmp_path, *options)
    assert code == 2 and not out.exists()
    assert problem in capsys.readouterr().err


def test_without_librosa_the_error_names_the_extra(tmp_path):
    song = write_wav(tmp_path / "song.wav", click_track(120.0, 20.0)[0])
    out = tmp_path / "table.json"
    script = ("import sys; sys.modules['librosa'] = None\n"  # what a missing package looks like
              "from dancebench.cli import main\n"
              f"sys.exit(main(['keyposes', '--audio', {str(song)!r}, '--json', {str(out)!r}]))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 2 and not out.exists()
    assert done.stderr.count("\n") == 1
    assert "pip install 'dancebench[audio]'" in done.stderr


def test_the_audio_meter_refuses_bad_arguments(tmp_path):
    song = write_wav(tmp_path / "song.wav", click_track(120.0, 20.0)[0])
    points = stepping(100.0, 5.0, 120.0, 0.5)
    with pytest.raises(MeterError, match="--audio-offset must be a time >= 0"):
        meter_from_audio(song, points, 100.0, offset_s=-0.5)
    with pytest.raises(MeterError, match="fps must be a positive number"):
        meter_from_audio(song, points, 0.0)


# --- sweeps: an audio key in the TOML, per clip too ---------------------------------------


def sweep_definition_of(*options):
    from dancebench.cli import build_parser
    from dancebench.sweep.config import sweep_definition

    return sweep_definition(build_parser().parse_args(["sweep", *options]))


def test_sweep_toml_takes_audio_at_the_top_and_per_clip(tmp_path):
    (tmp_path / "music").mkdir()
    song = write_wav(tmp_path / "music" / "song.wav", click_track(120.0, 30.0)[0])
    own = write_wav(tmp_path / "music" / "own.wav", click_track(150.0, 30.0)[0])
    beats = tmp_path / "clip.beats"
    beats.write_text("0.5\n1.0\n1.5\n")
    config = tmp_path / "sweep.toml"
    config.write_text(f"""
clips = ["cmu_05_03_modern_dance_cc",
         {{path = "cmu_61_05_salsa_follow", audio = "music/own.wav", audio_offset = 4}},
         {{path = "cmu_05_02_modern_dance_pirouette_cc", beats = "{beats}"}}]
audio = "music/song.wav"
audio_offset = 2.5
backends = ["mujoco"]
""")
    modern, follow, pirouette = sweep_definition_of("--config", str(config)).clips
    assert (modern.meter.audio, modern.meter.audio_offset_s) == (str(song), 2.5)
    assert (follow.meter.audio, follow.meter.audio_offset_s) == (str(own), 4.0)
    assert (pirouette.meter.audio, pirouette.meter.beats) == (None, str(beats))  # its own wins
    # the command line replaces the file's song
    cli = sweep_definition_of("--config", str(config), "--audio", str(own))
    assert cli.clips[0].meter.audio == str(own) and cli.clips[0].meter.audio_offset_s == 2.5
    # the song is part of a case's identity: another song is another case
    from dancebench.sweep.definition import case_identity

    first = case_identity(modern, ("mujoco",), ("kinematic",))
    assert first["audio"]["name"] == "song.wav" and first["audio_offset_s"] == 2.5
    assert case_identity(cli.clips[0], ("mujoco",), ("kinematic",))["audio"]["name"] == "own.wav"


def test_a_sweep_with_a_file_that_is_not_audio_stops_before_writing(tmp_path, capsys):
    fake = tmp_path / "song.wav"
    fake.write_text("not music\n")
    out = tmp_path / "sweep"
    code = main(["sweep", "--clips", "cmu_05_03_modern_dance_cc", "--audio", str(fake),
                 "--backends", "mujoco", "--mode", "kinematic", "--out", str(out), "--quiet"])
    assert code == 2 and not out.exists()
    assert f"{fake}: not an audio file" in capsys.readouterr().err


# --- run: the beats in metrics.json ------------------------------------------------------


def test_run_with_audio_records_the_song_and_its_beats(tmp_path):
    clip = next(c for c in data.clips() if "05_03" in c.name)  # 3.6 s of modern dance
    song, reference = drum_pattern(128.0, 12.0)
    path = write_wav(tmp_path / "song.wav", song)
    out = tmp_path / "run"
    assert main(["run", "--mocap", str(clip), "--audio", str(path), "--audio-offset", "4",
                 "--backends", "mujoco", "--mode", "kinematic", "--out", str(out),
                 "--quiet"]) == 0  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    meter, inputs = metrics["meter"], metrics["inputs"]
    assert inputs["audio"]["name"] == "song.wav" and inputs["audio_offset_s"] == 4.0
    assert len(inputs["audio"]["sha256"]) == 64
    assert meter["source"] == "audio" and meter["bpm"] == pytest.approx(128.0, rel=0.02)
    expected = reference - 4.0
    expected = expected[(expected >= 0) & (expected <= 3.6)]
    assert beat_f_measure(meter["beat_times"], expected) >= 0.95
    assert 0 <= meter["confidence"] <= 1


@pytest.mark.parametrize("extension", ["flac", "ogg", "mp3"])
def test_compressed_formats_decode_without_ffmpeg(tmp_path, extension):
    # soundfile's own libsndfile decodes these; the song is encoded here by the same library
    import soundfile

    song, reference = click_track(128.0, 14.0)
    path = tmp_path / f"song.{extension}"
    soundfile.write(str(path), song, RATE)
    meter = meter_from_audio(path, stepping(100.0, 10.0, 128.0, 0.5), 100.0, offset_s=1.0)
    expected = reference - 1.0
    expected = expected[(expected >= 0) & (expected <= 9.99)]
    assert beat_f_measure(meter.beat_times, expected, 0.07) >= 0.95
