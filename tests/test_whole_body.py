"""The stepping dance's whole-body solve: a round trip (known angles -> forward kinematics ->
the solve -> the same angles), the one hip yaw-pitch motor, the CoM and the torso's height."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.kinematics import com_position, link_poses
from dancebench.stepping.whole_body import LEG_JOINTS, solve, world_state, yaw_matrices

RNG = np.random.default_rng(7)


def known_pose(n: int):
    """Random poses with both soles flat: hip yaw-pitch 0, each ankle undoing its leg's
    pitches and roll (AnklePitch = -(HipPitch + KneePitch), AnkleRoll = -HipRoll), random
    arms; the torso at a random place, height and yaw."""
    q = np.zeros((n, len(JOINT_NAMES)))
    for side, sign in (("L", 1), ("R", -1)):
        roll = sign * RNG.uniform(-0.05, 0.25, n)  # inside the limits by the solve's margin
        pitch = RNG.uniform(-0.6, -0.2, n)
        knee = RNG.uniform(0.5, 1.2, n)
        for name, value in (("HipRoll", roll), ("HipPitch", pitch), ("KneePitch", knee),
                            ("AnklePitch", -(pitch + knee)), ("AnkleRoll", -roll)):  # fmt: skip
            q[:, JOINT_NAMES.index(f"{side}{name}")] = value
    for name in ("LShoulderPitch", "RShoulderPitch", "LElbowRoll", "RElbowYaw"):
        q[:, JOINT_NAMES.index(name)] = RNG.uniform(-1.0, 1.0, n)
    base = np.column_stack([RNG.normal(0, 0.1, n), RNG.normal(0, 0.1, n),
                            RNG.uniform(0.26, 0.31, n)])  # fmt: skip
    yaw = RNG.uniform(-np.pi, np.pi, n)
    return q, base, yaw


def targets_of(q, base, yaw):
    state = world_state(q, base, yaw)
    soles = {}
    for name in ("LSole", "RSole"):
        r = state[f"{name}_R"]
        assert np.abs(r[:, 2, :2]).max() < 1e-12  # flat
        soles[name], soles[f"{name}_yaw"] = state[name], np.arctan2(r[:, 1, 0], r[:, 0, 0])
    return soles, state["com"][:, :2]


def test_round_trip_known_angles_to_the_same_angles():
    q, base, yaw = known_pose(200)
    soles, com = targets_of(q, base, yaw)
    upper = q.copy()
    upper[:, [JOINT_NAMES.index(n) for n in LEG_JOINTS]] = 0.0
    found = solve(upper, soles, com, base[:, 2])
    assert found.residual.max() < 1e-9
    assert np.abs(found.q - q).max() < 1e-6
    assert np.abs(found.base_position - base).max() < 1e-7
    assert np.abs(np.angle(np.exp(1j * (found.base_yaw - yaw)))).max() < 1e-7


def test_turned_feet_are_reached_by_the_one_hip_yaw_pitch_motor():
    """The feet turned apart (the left out by 0.2 rad, the right by 0.2 the other way) can
    only be reached with the shared hip yaw-pitch motor turned, the torso's yaw halfway."""
    n = 5
    soles = {"LSole": np.tile([0.0, 0.05, 0.0], (n, 1)), "RSole": np.tile([0.0, -0.05, 0.0],
                                                                          (n, 1)),
             "LSole_yaw": np.full(n, 0.2), "RSole_yaw": np.full(n, -0.2)}  # fmt: skip
    found = solve(np.zeros((n, 26)), soles, np.zeros((n, 2)), np.full(n, 0.30))
    assert found.residual.max() < 1e-9
    left, right = (found.q[:, JOINT_NAMES.index(f"{s}HipYawPitch")] for s in "LR")
    assert np.allclose(left, right) and np.abs(left).min() > 0.1
    assert np.abs(found.base_yaw).max() < 1e-9  # halfway between the feet's yaws
    poses = link_poses(dict(zip(JOINT_NAMES, found.q.T, strict=True)))
    rz = yaw_matrices(found.base_yaw)
    yaw_left = np.arctan2(*(rz @ poses["l_ankle"][0])[:, [1, 0], 0].T)
    assert yaw_left == pytest.approx(np.full(n, 0.2))


def test_the_com_and_torso_height_are_where_asked():
    q, base, yaw = known_pose(50)
    soles, _ = targets_of(q, base, yaw)
    com = np.column_stack([0.5 * (soles["LSole"][:, 0] + soles["RSole"][:, 0]) + 0.01,
                           0.5 * (soles["LSole"][:, 1] + soles["RSole"][:, 1]) - 0.005])
    found = solve(q, soles, com, base[:, 2])
    reached = found.base_position[:, None] + np.einsum(
        "tij,tj->ti", yaw_matrices(found.base_yaw),
        com_position(dict(zip(JOINT_NAMES, found.q.T, strict=True))))[:, None]  # fmt: skip
    assert np.abs(reached[:, 0, :2] - com).max() < 1e-9
    assert np.abs(found.base_position[:, 2] - base[:, 2]).max() < 1e-12
