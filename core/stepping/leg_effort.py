"""The torque a stance leg's motors must give: Newton-Euler on the rest of the body.

A sole on the floor carries the robot; each joint of that leg transmits, to the foot and the
floor, the wrench that the whole body beyond it - everything but the links between the joint
and that foot - needs to move as it moves under gravity:

    M_j = sum_i (p_i - o_j) x m_i (a_i + g z) + sum_i d/dt (I_i w_i)

over those links ``i`` (centre of mass ``p_i``, its acceleration ``a_i``, its own angular
momentum), and the motor of joint ``j`` gives ``tau_j = axis_j . M_j``. In single support
that is the exact inverse dynamics of the stance leg's joints (the floor's reaction enters at
the foot, below every one of them); in double support the load splits between the feet in a
way kinematics cannot tell, so only single-support samples are taken.

Why it matters: NAO's hip roll motor (3.35 N m) holds the whole upper body beside the stance
hip (its centre of mass ~50 mm off the hip joint with the torso upright: ~2.1 N m before any
motion); where the dance asks for more, the motor saturates, the body rolls over the sole's
edge in every engine (measured: PyBullet's CoP on the inner edge for 30 ms with the hip roll
6 mrad behind its command).

Positions in metres (world frame, z-up), torques in newton metres, times in seconds.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from dancebench.common.balance import GRAVITY
from dancebench.common.rotations import cross
from dancebench.robots.kinematics import joints_above, link_poses
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.nao.momentum import inertia_matrix

#: NAO's legs' joints from the hip down (another robot's: each sole's chain, hip first)
LEGS = {
    "left": ("LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll"),
    "right": ("RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll"),
}
#: share of each leg motor's effort limit a dance may ask for (as the arms' budget)
EFFORT_USE = 0.8


@cache
def _legs(model: RobotModel) -> tuple[dict, dict]:
    """(each leg's joints from the hip down, and per joint the links it moves: its child and
    everything hanging from it - the links between it and its foot)."""
    legs: dict[str, tuple[str, ...]]
    if model.name == NAO.name:
        legs = dict(LEGS)
    else:
        legs = {side: tuple(reversed(joints_above(model, frame.parent)))
                for side, frame in zip(("left", "right"), model.fixed_frames, strict=True)}
    below = {name: {link for link in model.inertials if name in joints_above(model, link)}
             for leg in legs.values() for name in leg}  # fmt: skip
    return legs, below


def stance_torques(times: np.ndarray, q: np.ndarray, rotation: np.ndarray,
                   position: np.ndarray, stance: np.ndarray,
                   model: RobotModel = NAO) -> dict[str, np.ndarray]:  # fmt: skip
    """Torque (T,) [N m] of each stance-leg joint (module docstring), NaN where that leg is
    not the only one on the floor.

    Args:
        times: (T,) [s]; q: joint angles (T, n) [rad] of ``model``; rotation, position: the
            torso's world pose (T, 3, 3), (T, 3) [m]; stance: (T, 2) bool, left and right sole
            on the floor.
    """
    times = np.asarray(times, dtype=float)
    legs, below = _legs(model)
    angles = dict(zip(model.joint_names, np.asarray(q).T, strict=True))
    poses = link_poses(model, angles)
    points, rates = {}, {}
    for link, part in model.inertials.items():
        r = rotation @ poses[link][0]
        p = position + np.einsum("tij,tj->ti", rotation, poses[link][1] + poses[link][0]
                                 @ np.asarray(part.com))  # fmt: skip
        acceleration = np.gradient(np.gradient(p, times, axis=0), times, axis=0)
        spin = np.gradient(r, times, axis=0) @ np.transpose(r, (0, 2, 1))
        omega = 0.5 * np.stack([spin[:, 2, 1] - spin[:, 1, 2], spin[:, 0, 2] - spin[:, 2, 0],
                                spin[:, 1, 0] - spin[:, 0, 1]], axis=1)  # fmt: skip
        world = np.einsum("tij,jk,tlk->til", r, inertia_matrix(part.inertia), r)
        own = np.gradient(np.einsum("tij,tj->ti", world, omega), times, axis=0)
        force = part.mass * (acceleration + np.array([0.0, 0.0, GRAVITY]))
        points[link], rates[link] = p, (force, own)
    out = {}
    for j, leg in enumerate(legs.values()):
        alone = stance[:, j] & ~stance[:, 1 - j]
        for name in leg:
            joint = model.joint(name)
            child = joint.child
            origin = position + np.einsum("tij,tj->ti", rotation, poses[child][1])
            local = np.asarray(joint.axis) / np.linalg.norm(joint.axis)
            axis = np.einsum("tij,tjk,k->ti", rotation, poses[child][0], local)
            moment = np.zeros_like(origin)
            for link, (force, own) in rates.items():
                if link in below[name]:  # between the joint and the stance foot
                    continue
                moment += cross(points[link] - origin, force) + own
            torque = np.einsum("ti,ti->t", axis, moment)
            out[name] = np.where(alone, torque, np.nan)
    return out


def stance_effort_excess(times, q, rotation, position, stance, model: RobotModel = NAO
                         ) -> tuple[float, str | None, np.ndarray]:  # fmt: skip
    """Largest ``|tau| / (EFFORT_USE x effort limit) - 1`` over the stance legs' joints and
    single-support samples, the joint it is at (-1 and None without single support), and per
    sample (T,) whether any stance joint is over its budget."""
    table = model.limits()
    worst, where = -1.0, None
    over = np.zeros(len(times), bool)
    for name, torque in stance_torques(times, q, rotation, position, stance, model).items():
        if not np.isfinite(torque).any():
            continue
        use = np.abs(np.nan_to_num(torque)) / (EFFORT_USE * table[name][3])
        over |= use > 1.0
        excess = float(use.max() - 1.0)
        if excess > worst:
            worst, where = excess, name
    return worst, where, over


__all__ = ["EFFORT_USE", "LEGS", "stance_effort_excess", "stance_torques"]
