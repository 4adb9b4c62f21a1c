"""NAO's centre of mass and its angular momentum about it along a motion, from the joint
angles alone (the torso frame held upright; positions relative to a reference point such as
a planted sole).

``L = sum_i m_i (p_i - c) x p_i' + R_i I_i R_i^T w_i`` over the links, with the link CoMs
``p_i``, their rotations ``R_i`` and angular velocities ``w_i`` (from ``R_i' R_i^T``), the
derivatives taken along the motion's own parameter by central differences (time, or the
blend coordinate of a transition: then ``L`` is per unit of that parameter). Torso frame,
z-up; metres, kilograms, seconds.
"""

from __future__ import annotations

import numpy as np

from dancebench.common.rotations import cross

from .description import INERTIALS
from .kinematics import link_poses

TOTAL_MASS = sum(i.mass for i in INERTIALS.values())  #: [kg]


def inertia_matrix(six) -> np.ndarray:
    """The 3 x 3 inertia tensor [kg m^2] of an Inertial's (ixx, ixy, ixz, iyy, iyz, izz)."""
    ixx, ixy, ixz, iyy, iyz, izz = six
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def com_and_angular_momentum(parameter: np.ndarray, angles: dict,
                             reference: np.ndarray | None = None, base=None, *, model=None):
    """CoM ``c`` (T, 3) [m] and angular momentum about it ``L`` (T, 3) [kg m^2 / unit of
    ``parameter``] along a motion sampled at increasing ``parameter`` (T,) (e.g. times [s]),
    ``angles``: NAOqi joint -> (T,) [rad]; positions relative to ``reference`` (T, 3) [m]
    (None: the torso origin). ``base``: the torso's pose ``(rotation (T, 3, 3), position
    (T, 3) [m])`` in the frame wanted (a floating torso: the world); None: the torso frame.
    ``model``: another robot's :class:`~dancebench.robots.model.RobotModel` (joint names,
    inertials and root link its own); None: NAO."""
    parameter = np.asarray(parameter, dtype=float)
    if model is None:
        poses, inertials, total = link_poses(angles), INERTIALS, TOTAL_MASS
    else:
        from dancebench.robots.kinematics import link_poses as model_poses

        poses, inertials, total = model_poses(model, angles), model.inertials, model.total_mass
    offset = 0.0 if reference is None else np.asarray(reference, dtype=float)
    if base is not None:
        base_r, base_p = (np.asarray(v, dtype=float) for v in base)
        poses = {link: (base_r @ r, base_p + np.einsum("tij,tj->ti", base_r, p))
                 for link, (r, p) in poses.items()}  # fmt: skip
    points = {link: poses[link][1] + poses[link][0] @ np.asarray(part.com) - offset
              for link, part in inertials.items()}  # fmt: skip
    com = sum(inertials[link].mass * p for link, p in points.items()) / total
    momentum = np.zeros_like(com)
    if len(parameter) < 2:
        return com, momentum
    for link, part in inertials.items():
        rotation = poses[link][0]
        velocity = np.gradient(points[link], parameter, axis=0)
        spin = np.gradient(rotation, parameter, axis=0) @ np.transpose(rotation, (0, 2, 1))
        omega = 0.5 * np.stack([spin[:, 2, 1] - spin[:, 1, 2], spin[:, 0, 2] - spin[:, 2, 0],
                                spin[:, 1, 0] - spin[:, 0, 1]], axis=1)  # fmt: skip
        momentum += part.mass * cross(points[link] - com, velocity)
        # R I R^T w, as three matrix-vector products (the 3 x 3 x 3 product costs more)
        local = np.einsum("tji,tj->ti", rotation, omega) @ inertia_matrix(part.inertia)
        momentum += np.einsum("tij,tj->ti", rotation, local)
    return com, momentum


def multibody_zmp(com: np.ndarray, acceleration: np.ndarray, momentum_rate: np.ndarray,
                  gravity: float = 9.81, min_load: float = 0.0, *,
                  mass: float = TOTAL_MASS) -> np.ndarray:  # fmt: skip
    """The zero-moment point (..., 2) [m] on the floor z = 0 of a body of ``mass`` [kg]
    (NAO's :data:`TOTAL_MASS`) with CoM ``com`` (..., 3) [m], CoM acceleration (..., 3) [m/s^2] and
    rate of angular momentum about the CoM (..., 3) [N m]: the point about which gravity and
    inertia have no horizontal moment,

        p_x = c_x - (c_z a_x + L'_y / m) / (g + a_z)
        p_y = c_y - (c_z a_y - L'_x / m) / (g + a_z)

    (the cart-table ZMP when L' = 0 and a_z = 0). NaN where the floor would carry no more than
    ``min_load`` of the weight, ``g + a_z <= min_load g`` (at 0: where it would have to pull
    the body down): no ZMP there."""
    denominator = gravity + acceleration[..., 2]
    pushes = denominator > min_load * gravity
    denominator = np.where(pushes, denominator, np.nan)
    m = mass
    x = com[..., 0] - (com[..., 2] * acceleration[..., 0] + momentum_rate[..., 1] / m) / denominator
    y = com[..., 1] - (com[..., 2] * acceleration[..., 1] - momentum_rate[..., 0] / m) / denominator
    return np.stack([x, y], axis=-1)


__all__ = ["TOTAL_MASS", "com_and_angular_momentum", "inertia_matrix", "multibody_zmp"]
