"""Measures that describe what the engine did: kinematic pose from the engine's own frames,
dynamic measures over the upright frames, the replay stopping after a fall, a stated velocity
tolerance and servo overshoot told apart."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from engines import require

from dancebench import backends
from dancebench.backends.replay import AFTER_FALL_S, play
from dancebench.data import clips
from dancebench.measures.recording import (
    REACHED_VELOCITY_TOLERANCE,
    frame_labels,
    limit_measures,
    measures,
    pose_measures,
    upright_frames,
)
from dancebench.robots import nao
from dancebench.robots.nao import FRAME_NAMES, JOINT_NAMES
from dancebench.robots.nao.kinematics import frame_positions
from dancebench.robots.nao.labels import robot_points
from dancebench.run.benchmark import collision_series, trajectory_array
from dancebench.run.pipeline import DanceInputs, prepare_dance

ENGINE = "mujoco"  # the fastest of the three; the test install has all of them
SHORT = next(c for c in clips() if "05_03" in c.name)  # 3.6 s; falls while settling


def _random_angles(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low = np.array([nao.limits()[j][0] for j in JOINT_NAMES])
    high = np.array([nao.limits()[j][1] for j in JOINT_NAMES])
    q = rng.uniform(low, high, (n, len(JOINT_NAMES)))
    q[:, JOINT_NAMES.index("RHipYawPitch")] = q[:, JOINT_NAMES.index("LHipYawPitch")]  # one motor
    return q


def _frames(q: np.ndarray) -> np.ndarray:
    positions = frame_positions(dict(zip(JOINT_NAMES, q.T, strict=True)))
    return np.stack([positions[name] for name in FRAME_NAMES], axis=1)


def test_labels_from_frame_positions_are_nao_s_labels():
    q = _random_angles(50)
    labels = frame_labels(_frames(q), q)
    expected = robot_points(dict(zip(JOINT_NAMES, q.T, strict=True)))
    assert set(labels) == set(expected)
    for name, points in expected.items():
        np.testing.assert_allclose(labels[name], points, atol=1e-12, err_msg=name)


def test_kinematic_pose_error_comes_from_the_frames_not_the_angles():
    q = _random_angles(40, seed=1)
    exact = pose_measures(q, q, _frames(q))
    assert exact["eq16_mean_mm"]["total"] == pytest.approx(0.0, abs=1e-6)
    # frames replaced by random numbers: no longer 0 mm (the angles alone would still say 0)
    noise = np.random.default_rng(2).normal(0.0, 0.1, _frames(q).shape)
    assert pose_measures(q, q, noise)["eq16_mean_mm"]["total"] > 500
    # one elbow frame 20 mm off: the arms show it, the legs do not
    moved = _frames(q)
    moved[:, FRAME_NAMES.index("LElbowYaw"), 2] += 0.020
    shifted = pose_measures(q, q, moved)
    assert shifted["eq16_mean_mm"]["arms"] > 10 and shifted["eq16_mean_mm"]["legs"] < 1e-6
    assert shifted["joint_position_error_mean_mm"] == pytest.approx(20.0 / len(FRAME_NAMES),
                                                                    rel=1e-6)  # fmt: skip
    # a foot the engine tilts moves the foot point (not only the sole frame)
    tilted = _frames(q)
    tilted[:, FRAME_NAMES.index("LSole"), 0] += 0.02
    assert pose_measures(q, q, tilted)["eq16_mean_mm"]["legs"] > 5


def test_an_engine_playing_kinematic_mode_is_measured_on_its_frames():
    require(ENGINE)
    q = _random_angles(30, seed=3)
    times = np.arange(len(q)) * 0.01
    with backends.make(ENGINE) as engine:
        recording = play(engine, times, q, "kinematic")
    honest = measures(recording)["pose"]["eq16_mean_mm"]["total"]
    assert honest < 0.01  # the engine's model is NAO's
    fake = dataclasses.replace(recording, frames=np.random.default_rng(4).random(
        recording.frames.shape))  # fmt: skip
    assert measures(fake)["pose"]["eq16_mean_mm"]["total"] > 500


@pytest.fixture(scope="module")
def falling():
    """The short clip's dynamic replay in one engine: once stopped after the fall, once whole."""
    require(ENGINE)
    # the paper's dance falls (the refined one stands)
    times, q = trajectory_array(prepare_dance(DanceInputs(SHORT, dance="paper"),
                                              with_table=False))
    with backends.make(ENGINE) as engine:
        stopped = play(engine, times, q, "dynamic")
    with backends.make(ENGINE) as engine:
        whole = play(engine, times, q, "dynamic", after_fall_s=None)
    return times, stopped, whole


def test_dynamic_replay_stops_one_second_after_the_fall(falling):
    times, stopped, whole = falling
    assert len(whole.times) == len(times) and whole.stopped_after_fall_s is None
    fall = upright_frames(whole)
    assert fall < len(times) - 150  # the clip falls early (in the settling or soon after)
    expected = int(np.flatnonzero(times >= times[fall] + AFTER_FALL_S - 1e-9)[0])
    assert len(stopped.times) == expected + 1 < len(times)
    assert stopped.stopped_after_fall_s == pytest.approx(times[expected])
    assert stopped.commanded_ticks == len(times)
    # the same physics up to the stop: the same fall frame and the same states
    assert upright_frames(stopped) == fall
    np.testing.assert_array_equal(stopped.q, whole.q[: len(stopped.times)])
    block = measures(stopped)
    assert block["frames"] == len(stopped.times) and block["frames_measured"] == fall
    assert block["stopped_after_fall_s"] == stopped.stopped_after_fall_s


def test_measures_are_taken_over_the_upright_frames(falling):
    _, _, whole = falling
    # a recording upright for its first k frames: tilt the torso over from frame k on
    k = 60
    rotation = whole.base_rotation.copy()
    rotation[:] = np.eye(3)
    tip = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)  # 90 deg about x
    rotation[k:] = tip
    position = whole.base_position.copy()
    position[:, 2] = 0.4
    wild = whole.q.copy()
    wild[k:] = _random_angles(len(wild) - k, seed=5)  # what a robot on the floor does
    recording = dataclasses.replace(whole, base_rotation=rotation, base_position=position,
                                    q=wild, self_collisions=whole.self_collisions)  # fmt: skip
    assert upright_frames(recording) == k
    block = measures(recording)
    assert block["frames_measured"] == k
    expected = pose_measures(whole.q_commanded[:k], wild[:k])
    assert block["pose"] == expected
    everything = pose_measures(whole.q_commanded, wild)
    assert everything["eq16_mean_mm"]["total"] > block["pose"]["eq16_mean_mm"]["total"]
    # down from the first frame: nothing to measure, n/a rather than 0
    rotation[:] = tip
    down = measures(dataclasses.replace(recording, base_rotation=rotation))
    assert down["frames_measured"] == 0
    assert down["pose"] is None and down["limits_reached"] is None
    assert down["self_collisions"]["fraction"] is None


def test_reached_velocities_have_a_stated_tolerance_and_overshoot_is_named():
    times = np.arange(5) * 0.01
    q = np.zeros((5, len(JOINT_NAMES)))
    limit = np.array([nao.limits()[j][2] for j in JOINT_NAMES])
    dq = np.zeros_like(q)
    dq[1] = limit + 3e-9  # a constraint residual, not a violation
    quiet = limit_measures(times, q, dq, 0.01, REACHED_VELOCITY_TOLERANCE, q)
    assert quiet["velocity_frames"] == 0 and quiet["velocity_overshoot_frames"] == 0
    j = JOINT_NAMES.index("LElbowRoll")
    dq[2, j] = limit[j] + 2.0  # the servo goes too fast while the command stays still
    over = limit_measures(times, q, dq, 0.01, REACHED_VELOCITY_TOLERANCE, q)
    assert over["velocity_frames"] == 1 and over["velocity_overshoot_frames"] == 1
    assert over["velocity_worst_joint"] == "LElbowRoll"
    assert over["velocity_worst_rad_s"] == pytest.approx(2.0)
    # the command itself asks for more than the limit there: not an overshoot
    asked = q.copy()
    asked[3, j] = 1.5 * limit[j] * 0.01
    fast = limit_measures(times, q, dq, 0.01, REACHED_VELOCITY_TOLERANCE, asked)
    assert fast["velocity_frames"] == 1 and fast["velocity_overshoot_frames"] == 0


def test_collision_series_keep_every_pair_of_every_frame():
    collisions = ((), (("LForeArm", "torso", 0.01),), (), (("a", "b", 0.1), ("c", "d", 0.2)))
    series = collision_series(collisions)
    assert series["collision_frames"].tolist() == [1, 3, 3]
    assert series["collision_pairs"].tolist() == ["LForeArm|torso", "a|b", "c|d"]
    assert series["collision_pairs"].dtype.kind == "U"  # loads without pickle
