"""What a robot's motors can accelerate: the step between key-poses their torque allows.

A joint's torque must accelerate everything it carries: with the root held still, the
joint-space inertia of joint ``j`` is ``M_jj = sum over the links below it of
m |a x (c - o)|^2 + a^T R I R^T a`` (``a`` the joint's axis, ``o`` its origin, ``c`` a link's
centre of mass, all in the root frame). The sine transition of sec. 3.3 over ``T`` seconds
peaks at ``pi^2 |dq| / (2 T^2)`` of acceleration, so ``|dq| <= 2 T^2 qdd_max / pi^2`` with
``qdd_max = EFFORT_SHARE x effort / M_jj``: the rest of the torque is left to hold the robot
against gravity and to correct the servo's error (NAO's arm solve leaves the same share,
:mod:`dancebench.robots.nao.arm_effort`). Taken in the neutral pose. Radians, seconds,
newton metres, the root frame.
"""

from __future__ import annotations

import numpy as np

from dancebench.robots.kinematics import link_poses
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.momentum import inertia_matrix

EFFORT_SHARE = 0.5  #: of each joint's effort limit, what accelerating it may use


def joint_inertias(model: RobotModel, angles: dict | None = None) -> dict[str, float]:
    """``{joint: M_jj [kg m^2]}`` in ``angles`` [rad] (the neutral pose when None)."""
    poses = link_poses(model, model.neutral if angles is None else angles)
    below: dict[str, list[str]] = {j.child: [j.child] for j in model.joints}
    for j in reversed(model.joints):  # children after parents: gather from the leaves up
        if j.parent in below:
            below[j.parent] += below[j.child]
    out = {}
    for j in model.joints:
        rotation, origin = poses[j.child][0][0], poses[j.child][1][0]
        axis = rotation @ (np.asarray(j.axis) / np.linalg.norm(j.axis))
        total = 0.0
        for link in below[j.child]:
            part = model.inertials.get(link)
            if part is None:
                continue
            r, p = poses[link][0][0], poses[link][1][0]
            lever = np.cross(axis, p + r @ np.asarray(part.com) - origin)
            total += part.mass * float(lever @ lever)
            total += float(axis @ r @ inertia_matrix(part.inertia) @ r.T @ axis)
        out[j.name] = total
    return out


def max_steps(model: RobotModel, names, spacing: np.ndarray) -> np.ndarray:
    """(n, m) [rad] the largest change of each joint (``names``) from key-pose k to k + 1
    ``spacing[k]`` seconds later that its effort can accelerate (module docstring)."""
    inertia = joint_inertias(model)
    limits = model.limits()
    acceleration = np.array([EFFORT_SHARE * limits[k][3] / max(inertia[k], 1e-9)
                             for k in names])  # fmt: skip
    return 2.0 * np.asarray(spacing)[:, None] ** 2 * acceleration[None, :] / np.pi**2
