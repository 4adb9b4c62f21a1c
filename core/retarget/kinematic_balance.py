"""Engine-free balance of a commanded trajectory: the kinematic ZMP and CoM in the feet.

The multibody ZMP of the commanded trajectory (:func:`dancebench.robots.nao.momentum.
multibody_zmp`: the CoM's acceleration, vertical included, and the rate of angular momentum
about it), with the torso held upright and the lowest sole on the floor, against the support
polygon of the soles on the floor. The cart-table ZMP leaves the angular momentum out: on a
refined pirouette it put the ZMP 35 mm inside the feet where the whole body's was 6 mm inside,
and MuJoCo's NAO tipped over there. Positions in metres in the torso frame (z-up when the torso
is upright); margins in millimetres. Where the commanded CoM falls so fast that the floor
would carry less than ``CONTACT_FRACTION`` (2 %) of the weight (as a foot in contact in the
engines' measures) or would have to pull, there is no ZMP: NaN, counted outside, left out of
the minimum.

The CoM is accelerated relative to the floor, not to the torso: a foot on the floor stands
still, so the CoM's acceleration is taken relative to a sole on the floor (the left one where
it is down, else the right). With the legs moving (pelvis sway, squat) the torso itself moves
over the floor and a torso-frame acceleration would be wrong by the torso's own.
"""

from __future__ import annotations

import numpy as np

from dancebench.common import balance
from dancebench.common.numbers import finite_min_mm, fraction
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.nao.momentum import com_and_angular_momentum, multibody_zmp

SUPPORT_HEIGHT = 0.005  # [m] a sole this close to the lowest one is on the floor
FEET = ("LSole", "RSole")


def floor_contact(angles: dict, robot: RobotModel = NAO
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Sole corners (T, 2, 4, 3) [m], the floor's height (T,) [m] (the lowest corner) and
    which soles (T, 2) (left, right) are on it (within :data:`SUPPORT_HEIGHT`), in the torso
    frame held upright, for joint angles (joint -> (T,) [rad]) of ``robot``."""
    soles = kinematics.sole_corners(robot, angles)
    corners = np.stack([soles[f] for f in FEET], axis=1)
    floor = corners[..., 2].min(axis=(1, 2))
    return corners, floor, corners[..., 2].min(axis=2) <= floor[:, None] + SUPPORT_HEIGHT


def feet_on_floor(q: np.ndarray, robot: RobotModel = NAO) -> np.ndarray:
    """Which soles (T, 2) (left, right) are on the floor in joint angles ``q`` (T, n) [rad]
    (:func:`floor_contact`)."""
    return floor_contact(dict(zip(robot.joint_names, np.asarray(q).T, strict=True)), robot)[2]


def trajectory_zmp(times: np.ndarray, angles: dict, reference: np.ndarray,
                   floor_z: np.ndarray, robot: RobotModel = NAO) -> np.ndarray:
    """Multibody ZMP (T, 2) [m] relative to ``reference`` (T, 3) (a sole on the floor: it does
    not move), the floor ``floor_z`` (T,) [m] above it, of joint angles (joint -> (T,) [rad])
    at ``times`` [s]; derivatives by central differences."""
    if len(times) < 3:
        com = kinematics.com_position(robot, angles).reshape(len(times), 3)
        return com[:, :2] - reference[:, :2]
    com, momentum = com_and_angular_momentum(times, angles, reference,
                                             model=None if robot is NAO else robot)  # fmt: skip
    acceleration = np.gradient(np.gradient(com, times, axis=0), times, axis=0)
    rate = np.gradient(momentum, times, axis=0)
    above = com - np.stack([np.zeros_like(floor_z), np.zeros_like(floor_z), floor_z], axis=1)
    return multibody_zmp(above, acceleration, rate, balance.GRAVITY, balance.CONTACT_FRACTION,
                         mass=robot.total_mass)  # fmt: skip


def commanded_zmp(times: np.ndarray, angles: dict, floor: np.ndarray,
                  on_floor: np.ndarray, robot: RobotModel = NAO) -> np.ndarray:
    """The whole-body ZMP (T, 2) [m] of a commanded trajectory in the torso frame, the CoM and
    momentum taken over a planted sole (the left where it is down, else the right: a foot on
    the floor stands still), given :func:`floor_contact`'s floor and soles on it."""
    soles = kinematics.frame_positions(robot, angles)
    reference = np.where(on_floor[:, :1], soles["LSole"], soles["RSole"])
    return trajectory_zmp(times, angles, reference, floor - reference[:, 2],
                          robot) + reference[:, :2]  # fmt: skip


def kinematic_balance(times: np.ndarray, q: np.ndarray, robot: RobotModel = NAO) -> dict:
    """Engine-independent balance of a commanded trajectory (T, n joints of ``robot``): the
    multibody ZMP and the CoM projection against the support polygon of the soles on the
    floor, torso held upright."""
    angles = dict(zip(robot.joint_names, np.asarray(q).T, strict=True))
    corners, floor, on_floor = floor_contact(angles, robot)
    polygons = balance.support_polygons(corners, on_floor)
    com = kinematics.com_position(robot, angles).reshape(len(times), 3)
    zmp = commanded_zmp(times, angles, floor, on_floor, robot)
    zmp_margin = balance.margins(zmp, polygons)
    com_margin = balance.margins(com[:, :2], polygons)
    return {
        "zmp_margin_min_mm": finite_min_mm(zmp_margin),
        "zmp_outside_fraction": fraction(zmp_margin < 0),
        "com_margin_min_mm": finite_min_mm(com_margin),
        "com_outside_fraction": fraction(com_margin < 0),
        "single_support_fraction": fraction(~on_floor.all(axis=1)),
        "samples": int(len(times)),
    }
