"""Engine-free balance of a commanded trajectory: the kinematic ZMP and CoM in the feet.

The cart-table ZMP of the commanded trajectory's CoM, with the torso held upright and the
lowest sole on the floor, against the support polygon of the soles on the floor. Positions
in metres in the torso frame (z-up when the torso is upright); margins in millimetres.

The CoM is accelerated relative to the floor, not to the torso: a foot on the floor stands
still, so the CoM's acceleration is taken relative to a sole on the floor (the left one where
it is down, else the right). With the legs moving (pelvis sway, squat) the torso itself moves
over the floor and a torso-frame acceleration would be wrong by the torso's own.
"""

from __future__ import annotations

import numpy as np

from dancebench.common import balance
from dancebench.common.numbers import finite_min_mm, fraction
from dancebench.robots import nao
from dancebench.robots.nao.kinematics import com_position, frame_positions, sole_corners

SUPPORT_HEIGHT = 0.005  # [m] a sole this close to the lowest one is on the floor
FEET = ("LSole", "RSole")


def feet_on_floor(q: np.ndarray) -> np.ndarray:
    """Which soles (T, 2) (left, right) are on the floor in joint angles ``q`` (T, 26) [rad]:
    within :data:`SUPPORT_HEIGHT` of the lowest sole corner, torso held upright."""
    angles = dict(zip(nao.JOINT_NAMES, np.asarray(q).T, strict=True))
    corners = np.stack([sole_corners(angles)[f] for f in FEET], axis=1)
    floor = corners[..., 2].min(axis=(1, 2))
    return corners[..., 2].min(axis=2) <= floor[:, None] + SUPPORT_HEIGHT


def kinematic_balance(times: np.ndarray, q: np.ndarray) -> dict:
    """Engine-independent balance of a commanded trajectory: the cart-table ZMP and the CoM
    projection against the support polygon of the soles on the floor, torso held upright."""
    angles = dict(zip(nao.JOINT_NAMES, np.asarray(q).T, strict=True))
    corners = np.stack([sole_corners(angles)[f] for f in FEET], axis=1)  # (T, 2, 4, 3)
    floor = corners[..., 2].min(axis=(1, 2))
    on_floor = corners[..., 2].min(axis=2) <= floor[:, None] + SUPPORT_HEIGHT
    polygons = balance.support_polygons(corners, on_floor)
    com = com_position(angles).reshape(len(times), 3)
    soles = frame_positions(angles)
    reference = np.where(on_floor[:, :1], soles["LSole"], soles["RSole"])
    # CoM over the planted sole -> ZMP there -> back to the torso frame's polygons
    zmp = balance.cart_table_zmp(com - reference, times, floor - reference[:, 2])
    zmp = zmp + reference[:, :2]
    zmp_margin = balance.margins(zmp, polygons)
    com_margin = balance.margins(com[:, :2], polygons)
    return {
        "zmp_margin_min_mm": finite_min_mm(zmp_margin),
        "zmp_outside_fraction": fraction(zmp_margin < 0),
        "com_margin_min_mm": finite_min_mm(com_margin),
        "com_outside_fraction": fraction(com_margin < 0),
        "single_support_fraction": fraction(~on_floor.all(axis=1)),
    }
