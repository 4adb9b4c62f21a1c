"""Musical meter: beat files, bpm grids, tempo estimation, metrical classes."""

import re

import numpy as np
import pytest

from dancebench import data
from dancebench.common.errors import BeatFileError, MeterError
from dancebench.meter.beats import (
    grid_points,
    meter_from_beat_file,
    meter_from_bpm,
    metrical_classes,
)
from dancebench.meter.tempo import estimate_meter
from dancebench.mocap.load import load_motion


def beat_file(tmp_path, text):
    path = tmp_path / "clip.beats"
    path.write_text(text)
    return path


# --- beat files ---------------------------------------------------------------------------


def test_the_grid_is_exactly_the_files_beats(tmp_path):
    times = [0.113, 0.61, 1.094, 1.61, 2.105, 2.59]
    path = beat_file(tmp_path, "# salsa, hand-tapped\n\n" + "\n".join(map(str, times)) + "\n")
    meter = meter_from_beat_file(path, duration_s=3.0)
    np.testing.assert_array_equal(meter.beat_times, times)
    np.testing.assert_array_equal(meter.bar_positions, [0, 1, 0, 1, 0, 1])
    assert meter.source == "file" and meter.confidence == 1.0 and meter.beats_per_bar == 2
    assert meter.offset_s == 0.113 and meter.downbeat_index == 0
    assert meter.bpm == pytest.approx(60 / np.median(np.diff(times)))


def test_bar_positions_come_from_the_file(tmp_path):
    path = beat_file(tmp_path, "0.5 2  # starts on the second beat\n1.0 1\n1.5 2\n2.0 1\n")
    meter = meter_from_beat_file(path, duration_s=2.0)
    np.testing.assert_array_equal(meter.bar_positions, [1, 0, 1, 0])
    assert meter.downbeat_index == 1 and meter.offset_s == 1.0
    four = beat_file(tmp_path, "0.5 3\n1.0 4\n1.5 1\n2.0 2\n")
    assert meter_from_beat_file(four, 2.0, beats_per_bar=4).offset_s == 1.5


BAD_BEAT_FILES = {
    "empty": ("", 1, "empty beat file"),
    "only comments": ("# nothing\n\n# here\n", 3, "empty beat file"),
    "one beat": ("0.5\n", 1, "only one beat"),
    "unsorted": ("0.5\n1.0\n0.9\n", 3, "not increasing: 0.9 after 1.0"),
    "repeated": ("0.5\n1.0\n1.0\n", 3, "not increasing"),
    "negative": ("-0.1\n0.5\n", 1, "negative beat time -0.1"),
    "NaN": ("0.5\nnan\n", 2, "not finite"),
    "inf": ("0.5\n1\ninf\n", 3, "not finite"),
    "outside the motion": ("0.5\n1.0\n10.5\n", 3, "after the end of the motion"),
    "not a number": ("0.5\none\n", 2, "not a number: 'one'"),
    "three values": ("0.5 1 x\n", 1, "expected 'time' or 'time position'"),
    "position 0": ("0.5 0\n1.0 1\n", 1, "not a whole number in 1..2"),
    "position too big": ("0.5 1\n1.0 3\n", 2, "not a whole number in 1..2"),
    "fractional position": ("0.5 1.5\n", 1, "not a whole number"),
    "mixed": ("0.5 1\n1.0\n", 2, "some lines give a bar position"),
    "no downbeat": ("0.5 2\n1.0 2\n", 1, "no beat has position 1"),
}


@pytest.mark.parametrize("case", sorted(BAD_BEAT_FILES))
def test_bad_beat_files_name_file_and_line(tmp_path, case):
    text, line, problem = BAD_BEAT_FILES[case]
    path = beat_file(tmp_path, text)
    with pytest.raises(BeatFileError) as caught:
        meter_from_beat_file(path, duration_s=10.0)
    message = str(caught.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert problem in message and "\n" not in message


def test_a_missing_beat_file_is_a_beat_file_error(tmp_path):
    with pytest.raises(BeatFileError, match="none.beats: no such beat file"):
        meter_from_beat_file(tmp_path / "none.beats", 10.0)


# --- bpm grids ----------------------------------------------------------------------------


def test_bpm_grid():
    meter = meter_from_bpm(120, offset_s=0.8, duration_s=3.0, beats_per_bar=2)
    np.testing.assert_allclose(meter.beat_times, [0.3, 0.8, 1.3, 1.8, 2.3, 2.8])
    np.testing.assert_array_equal(meter.bar_positions, [1, 0, 1, 0, 1, 0])
    assert meter.offset_s == pytest.approx(0.8) and meter.bpm == 120 and meter.source == "bpm"
    exact = meter_from_bpm(60, offset_s=0.0, duration_s=2.0)
    np.testing.assert_array_equal(exact.beat_times, [0.0, 1.0, 2.0])  # both ends included


@pytest.mark.parametrize(
    ("bpm", "offset", "match"),
    [
        (0, 0, "bpm must be a positive number"),
        (-90, 0, "bpm must be a positive number"),
        (float("nan"), 0, "bpm must be a positive number"),
        (120, float("inf"), "offset must be a finite"),
        (10, 0.5, "has 1 beat"),
    ],
)
def test_bad_bpm_options(bpm, offset, match):
    with pytest.raises(MeterError, match=match):
        meter_from_bpm(bpm, offset, duration_s=3.0)


# --- metrical classes ---------------------------------------------------------------------


def test_default_is_the_papers_eight_classes_at_quarter_beats():
    meter = meter_from_bpm(100, offset_s=0.2, duration_s=10.0)
    times = np.arange(1200) / 120
    class_index, n_classes = metrical_classes(meter, times)
    assert n_classes == 8
    points, classes, _ = grid_points(meter)
    np.testing.assert_allclose(np.diff(points), 0.15)  # quarter of a 0.6 s beat
    marked = np.flatnonzero(class_index >= 0)
    assert marked.size == points.size
    # each metrical point marks the frame nearest to it, with its place in the bar
    np.testing.assert_allclose(times[marked], points, atol=0.5 / 120 + 1e-12)
    np.testing.assert_array_equal(class_index[marked], classes)
    downbeats = points[classes == 0]
    np.testing.assert_allclose(np.diff(downbeats), 1.2)
    np.testing.assert_allclose(downbeats[0], 0.2)
    assert set(classes) == set(range(8))


@pytest.mark.parametrize(
    ("resolution", "n"), [("bar", 1), ("beat", 3), ("half", 6), ("quarter", 12)]
)
def test_resolutions(resolution, n):
    meter = meter_from_bpm(90, offset_s=0.0, duration_s=8.0, beats_per_bar=3)
    class_index, n_classes = metrical_classes(meter, np.arange(960) / 120, resolution)
    assert n_classes == n
    counts = np.bincount(class_index[class_index >= 0], minlength=n)
    assert counts.min() >= 3 and counts.max() - counts.min() <= 1


def test_nearest_window_classifies_every_frame_inside_the_grid():
    meter = meter_from_bpm(120, 0.5, 2.5)
    np.testing.assert_allclose(meter.beat_times, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_array_equal(meter.bar_positions, [1, 0, 1, 0, 1, 0])
    times = np.arange(300) / 100
    class_index, _ = metrical_classes(meter, times, "beat", window="nearest")
    assert (class_index[times < 2.74] >= 0).all() and (class_index[times > 2.76] == -1).all()
    # a frame takes the class of the nearest beat: 0.74 s -> the downbeat at 0.5 s
    assert class_index[74] == 0 and class_index[76] == 1


def test_bad_class_requests():
    meter = meter_from_bpm(120, 0.0, 4.0)
    with pytest.raises(MeterError, match="resolution 'eighth' is not one of bar, beat, half"):
        metrical_classes(meter, np.arange(10) / 10, "eighth")
    with pytest.raises(MeterError, match="window 'box' is not one of"):
        metrical_classes(meter, np.arange(10) / 10, window="box")
    with pytest.raises(MeterError, match="finer than the frame rate"):
        metrical_classes(meter, np.arange(20) / 5)  # quarter beats every 0.125 s at 5 fps


# --- estimation from the motion -----------------------------------------------------------


def dancing(bpm, fps, seconds=12.0, first_beat=0.3, noise_m=0.001, seed=0):
    """Ten points swaying side to side over a 2-beat bar and bouncing on every beat.

    Every point stops on each beat (both motions turn around there), so beats are the
    speed minima; the bounce's other turning point falls between beats, where the sway is
    fastest.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fps)) / fps
    u = (t - first_beat) * bpm / 60
    points = np.zeros((t.size, 10, 3))
    points[:, :, 0] = rng.uniform(-0.3, 0.3, 10)
    points[:, :, 1] = rng.uniform(0.02, 0.08, 10) * np.cos(np.pi * u)[:, None]
    points[:, :, 2] = -rng.uniform(0.01, 0.04, 10) * np.cos(2 * np.pi * u)[:, None]
    return points + noise_m * rng.standard_normal(points.shape)


@pytest.mark.parametrize("fps", [60.0, 120.0])
@pytest.mark.parametrize("bpm", [64.0, 87.0, 110.0, 133.0, 171.0])
def test_tempo_and_phase_are_recovered_from_synthetic_dancing(bpm, fps):
    meter = estimate_meter(dancing(bpm, fps), fps)
    assert meter.source == "estimated"
    assert meter.bpm == pytest.approx(bpm, rel=0.01)
    assert meter.confidence > 0.6
    beat = 60 / bpm
    phase_error = ((meter.beat_times - 0.3) / beat + 0.5) % 1 - 0.5
    assert np.abs(phase_error).max() < 0.05  # beats on the stops, within 5 % of a beat
    assert meter.beat_times[0] >= 0 and meter.beat_times[-1] <= 12.0


def test_no_rhythm_gives_low_confidence():
    rng = np.random.default_rng(3)
    wandering = np.cumsum(rng.normal(scale=0.002, size=(1440, 10, 3)), axis=0)
    assert estimate_meter(wandering, 120).confidence < 0.3


def test_estimates_for_every_bundled_clip_are_well_formed():
    for path in data.clips():
        motion = load_motion(path, trim_frames="auto")
        meter = estimate_meter(motion)
        assert 40 <= meter.bpm <= 240 and 0 <= meter.confidence <= 1
        assert motion.times[0] <= meter.beat_times[0] < meter.beat_times[-1] <= motion.times[-1]
        np.testing.assert_allclose(np.diff(meter.beat_times), 60 / meter.bpm)
        class_index, n = metrical_classes(meter, motion.times)
        assert n == 8 and class_index.max() <= 7


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fps": 0}, "fps must be a positive"),
        ({"fps": 120, "bpm_range": (120, 60)}, "bpm_range must be"),
        ({"fps": 120, "beats_per_bar": 0}, "beats_per_bar must be a whole number"),
    ],
)
def test_bad_estimation_arguments(kwargs, match):
    with pytest.raises(MeterError, match=re.escape(match)):
        estimate_meter(dancing(100, 120), **kwargs)


def test_too_short_a_motion_to_estimate():
    with pytest.raises(MeterError, match="too short to estimate a tempo in 40-240 bpm"):
        estimate_meter(dancing(100, 60, seconds=0.5), 60)
