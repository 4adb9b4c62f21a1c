"""Stance-leg torques (:mod:`dancebench.stepping.leg_effort`) against an independent
reference - the floor's reaction through the whole-body ZMP of the momentum module - and the
torso's lean over the stance foot that keeps the hip roll motor within its budget."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.common.balance import GRAVITY
from dancebench.robots.nao import JOINT_NAMES, joint
from dancebench.robots.nao.description import INERTIALS
from dancebench.robots.nao.description import MODEL as _NAO
from dancebench.robots.nao.kinematics import link_poses
from dancebench.robots.nao.momentum import TOTAL_MASS, com_and_angular_momentum, multibody_zmp
from dancebench.stepping import dance, swing
from dancebench.stepping.leg_effort import LEGS, _legs, stance_torques
from dancebench.stepping.whole_body import base_rotations, solve, world_state

_BELOW = _legs(_NAO)[1]  # the links each leg joint moves

RATE = 200.0
LEFT_LEG = {"LHipPitch": -0.4, "LKneePitch": 0.8, "LAnklePitch": -0.4}


def left_stance_motion(seconds: float = 1.0):
    """The left leg still (its pitch axes all horizontal), the rest of the body moving: arms
    and the right leg swinging, the head turning; the torso upright and still."""
    times = np.arange(int(seconds * RATE) + 1) / RATE
    q = np.zeros((len(times), len(JOINT_NAMES)))
    for name, value in LEFT_LEG.items():
        q[:, JOINT_NAMES.index(name)] = value
    wave = np.sin(2 * np.pi * 1.5 * times)
    for name, amplitude in (("LShoulderPitch", 1.0), ("RShoulderRoll", -0.6),
                            ("RHipPitch", 0.5), ("RKneePitch", 0.4), ("HeadYaw", 0.8),
                            ("RHipRoll", -0.2)):  # fmt: skip
        q[:, JOINT_NAMES.index(name)] = amplitude * (wave if amplitude > 0 else wave**2)
    rotation = np.repeat(np.eye(3)[None], len(times), axis=0)
    position = np.tile([0.0, 0.0, 0.3], (len(times), 1))
    return times, q, rotation, position


def test_ankle_and_knee_torques_are_the_floor_reaction_about_each_joint():
    """Every horizontal-axis joint of the stance leg transmits the moment of the floor's
    reaction (the total inertial force through the whole-body ZMP) less what the links
    beneath it weigh: Newton-Euler on the body against the momentum module's ZMP."""
    times, q, rotation, position = left_stance_motion()
    stance = np.tile([True, False], (len(times), 1))
    torques = stance_torques(times, q, rotation, position, stance)
    angles = dict(zip(JOINT_NAMES, q.T, strict=True))
    com, momentum = com_and_angular_momentum(times, angles, None, base=(rotation, position))
    acceleration = np.gradient(np.gradient(com, times, axis=0), times, axis=0)
    zmp = multibody_zmp(com, acceleration, np.gradient(momentum, times, axis=0), GRAVITY)
    force = TOTAL_MASS * (acceleration + [0.0, 0.0, GRAVITY])
    zmp3 = np.column_stack([zmp, np.zeros(len(times))])
    poses = link_poses(angles)
    inner = slice(4, -4)  # away from the one-sided differences at the ends
    checked = 0
    for name in ("LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll"):
        child = joint(name).child
        origin = position + poses[child][1]
        axis = poses[child][0] @ np.asarray(joint(name).axis, dtype=float)
        assert np.abs(axis[:, 2]).max() < 1e-9  # horizontal: the reaction's twist is not in it
        beneath = np.zeros_like(origin)  # the still links between the joint and the floor
        for link in _BELOW[name]:
            p = position + poses[link][1] + poses[link][0] @ np.asarray(INERTIALS[link].com)
            beneath += np.cross(p - origin, [0.0, 0.0, INERTIALS[link].mass * GRAVITY])
        expected = np.einsum("ti,ti->t", axis, np.cross(zmp3 - origin, force) - beneath)
        got = torques[name]
        scale = np.abs(expected[inner]).max()
        assert scale > 0.05  # the motion loads every one of them
        assert np.abs(got[inner] - expected[inner]).max() < 0.02 * scale + 1e-3, name
        checked += 1
    assert checked == 4


def test_only_a_lone_stance_leg_is_measured():
    times, q, rotation, position = left_stance_motion(0.2)
    stance = np.tile([True, False], (len(times), 1))
    stance[:10] = True  # double support first
    torques = stance_torques(times, q, rotation, position, stance)
    for name in LEGS["left"]:
        assert np.isnan(torques[name][:10]).all() and np.isfinite(torques[name][10:]).all()
    for name in LEGS["right"]:
        assert np.isnan(torques[name]).all()


def _on_left_foot(roll: float):
    """NAO standing still on its left sole with the CoM over the sole's ZMP point, the torso
    rolled by ``roll`` [rad] (negative: its top toward the left, the stance side); the right
    sole unloaded at the floor (lifted, the upright solve meets the right ankle's roll
    limit)."""
    n = 3
    soles = {"LSole": np.tile([0.0, 0.05, 0.0], (n, 1)), "LSole_yaw": np.zeros(n),
             "RSole": np.tile([0.0, -0.05, 0.0], (n, 1)), "RSole_yaw": np.zeros(n)}
    target = np.tile(swing.zmp_point(np.array([0.0, 0.05, 0.0]), "left"), (n, 1))
    upper = np.zeros((n, len(JOINT_NAMES)))
    found = solve(upper, soles, target, np.full(n, 0.3), in_air=np.tile([False, True], (n, 1)),
                  torso_roll=np.full(n, roll))  # fmt: skip
    assert found.residual.max() < 1e-8
    times = np.arange(n) / RATE
    rotation = base_rotations(found.base_yaw, found.base_roll)
    torques = stance_torques(times, found.q, rotation, found.base_position,
                             np.tile([True, False], (n, 1)))  # fmt: skip
    return found, torques


def test_a_torso_rolled_as_asked_and_leaning_over_the_stance_foot_eases_its_hip_roll():
    upright, upright_torques = _on_left_foot(0.0)
    leaning, leaning_torques = _on_left_foot(-0.2)
    state = world_state(leaning.q, leaning.base_position, leaning.base_yaw, leaning.base_roll)
    assert np.abs(state["LSole"] - [0.0, 0.05, 0.0]).max() < 1e-8
    torso_up = base_rotations(leaning.base_yaw, leaning.base_roll)[0] @ [0.0, 0.0, 1.0]
    assert torso_up[1] == pytest.approx(np.sin(0.2), abs=1e-9)  # its top toward +y: the left
    # upright, the upper body hangs beside the stance hip: a large share of the motor's 3.35
    # N m; leaning over it, less
    before = abs(upright_torques["LHipRoll"][1])
    after = abs(leaning_torques["LHipRoll"][1])
    assert before > 1.0
    assert after < 0.8 * before


def test_the_lean_follows_the_reference_to_the_support_foot():
    times = np.arange(301) / 100.0
    left = np.tile([0.0, 0.05, 0.0, 0.0], (len(times), 1))
    right = np.tile([0.0, -0.05, 0.0, 0.0], (len(times), 1))
    tracks = {"left": left, "right": right}
    points = {f: swing.zmp_point(tracks[f][0, [0, 1, 3]], f) for f in tracks}
    reference = np.tile(0.5 * (points["left"] + points["right"]), (len(times), 1))
    reference[100:200] = points["left"]
    roll = dance.torso_lean(reference, tracks, lean=0.2)
    assert roll[150] == pytest.approx(-0.2, abs=1e-9)  # on the left foot: top toward it
    assert abs(roll[20]) < 1e-9 and abs(roll[280]) < 1e-9  # midway: upright
    assert np.abs(np.diff(roll)).max() * 100.0 < 0.2 / dance.LEAN_SMOOTH_S * 1.01
    mirrored = dance.torso_lean(reference * [1.0, -1.0], tracks, lean=0.2)
    assert mirrored[150] == pytest.approx(0.2, abs=1e-9)
