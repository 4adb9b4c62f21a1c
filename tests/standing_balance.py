"""What a standing dance's commanded trajectory asks of the feet, computed by other code than
the humanoid solve's stencil (``dancebench.retarget.kinematic_balance``, the momentum
module, np.gradient of the samples): each foot's share of the weight by the lever rule, and
the vertical moment about the soles' middle. Torso frame held upright; metres, seconds."""

from __future__ import annotations

import numpy as np

from dancebench.retarget.kinematic_balance import commanded_zmp, floor_contact
from dancebench.robots import kinematics
from dancebench.robots.nao.momentum import com_and_angular_momentum


def least_foot_share(times: np.ndarray, angles: dict, model) -> float:
    """The smallest share of the weight either foot carries over the trajectory (joint ->
    (T,) [rad] at ``times`` [s]): 0.5 with the ZMP midway between the soles, 0 over one. The
    ZMP is projected on the line between the soles' middles."""
    corners, floor, on_floor = floor_contact(angles, model)
    zmp = commanded_zmp(times, angles, floor, on_floor, model)
    middles = corners.mean(axis=2)[..., :2]  # (T, left/right, 2) [m]
    between = middles[:, 0] - middles[:, 1]
    left = np.einsum("ti,ti->t", zmp - middles[:, 1], between) / np.einsum(
        "ti,ti->t", between, between)  # fmt: skip
    return float(np.minimum(left, 1.0 - left).min())


def largest_turning(times: np.ndarray, angles: dict, model) -> float:
    """[N m] the largest vertical moment the floor must give about the soles' middle: the
    rate of the vertical angular momentum about the CoM plus the moment of the CoM's
    horizontal acceleration, ``L'_z + m ((c - p) x a)_z``."""
    sole = kinematics.frame_positions(model, angles)["LSole"]  # stands still
    corners, _, _ = floor_contact(angles, model)
    pivot = corners.mean(axis=(1, 2)) - sole
    com, momentum = com_and_angular_momentum(times, angles, sole, model=model)
    acceleration = np.gradient(np.gradient(com, times, axis=0), times, axis=0)
    arm = com - pivot
    moment = np.gradient(momentum[:, 2], times) + model.total_mass * (
        arm[:, 0] * acceleration[:, 1] - arm[:, 1] * acceleration[:, 0])  # fmt: skip
    return float(np.abs(moment).max())
