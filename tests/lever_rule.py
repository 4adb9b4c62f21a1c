"""Each foot's share of the weight by the lever rule, from a commanded trajectory's
whole-body ZMP as the kinematic balance computes it (``dancebench.retarget.kinematic_balance``,
not the humanoid solve's stencil): the ZMP projected on the line between the soles' middles."""

from __future__ import annotations

import numpy as np

from dancebench.retarget.kinematic_balance import commanded_zmp, floor_contact


def least_foot_share(times: np.ndarray, angles: dict, model) -> float:
    """The smallest share of the weight either foot carries over the trajectory (joint ->
    (T,) [rad] at ``times`` [s]): 0.5 with the ZMP midway between the soles, 0 over one."""
    corners, floor, on_floor = floor_contact(angles, model)
    zmp = commanded_zmp(times, angles, floor, on_floor, model)
    middles = corners.mean(axis=2)[..., :2]  # (T, left/right, 2) [m]
    between = middles[:, 0] - middles[:, 1]
    left = np.einsum("ti,ti->t", zmp - middles[:, 1], between) / np.einsum(
        "ti,ti->t", between, between)  # fmt: skip
    return float(np.minimum(left, 1.0 - left).min())
