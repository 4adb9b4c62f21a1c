"""The joints a refinement moves, and the helpers every refinement shares.

:data:`VARIABLES` are the 19 joints that move one of the paper's labels, one column each;
LHipYawPitch stands for both hip yaw-pitch joints (one motor). Angles in radians, times in
seconds.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from dancebench.retarget.similarity import similarity
from dancebench.robots import nao
from dancebench.robots.nao import JOINT_NAMES, MIMIC
from dancebench.robots.nao.labels import robot_points

#: The optimised joints, one column each; LHipYawPitch stands for both hip yaw-pitch joints.
VARIABLES: tuple[str, ...] = (
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll",
    "LHipYawPitch",
    "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll",
    "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
)  # fmt: skip

_LIMITS = nao.limits()
LOWER = np.array([_LIMITS[v][0] for v in VARIABLES])  #: [rad]
UPPER = np.array([_LIMITS[v][1] for v in VARIABLES])  #: [rad]
SPEED = np.array([_LIMITS[v][2] for v in VARIABLES])  #: [rad/s]

# The sine transition peaks within 1 % of the 100 Hz samples' fastest interval
# (dancebench.retarget.limits); 3 % below the vendor's speed leaves room for that and for the
# engines' servo lag.
VELOCITY_MARGIN = 0.97


def angles_of(x: np.ndarray) -> dict[str, np.ndarray]:
    """All 26 NAOqi joints -> (poses,) [rad] from variables ``x`` (poses, 19); others 0."""
    x = np.atleast_2d(x)
    out = {name: np.zeros(len(x)) for name in JOINT_NAMES}
    for k, name in enumerate(VARIABLES):
        out[name] = x[:, k].copy()
    for follower, leader in MIMIC.items():
        out[follower] = out[leader].copy()
    return out


def keep_other_joints(
    angles: dict, start_angles: dict, keypose_angles: Mapping[str, object]
) -> None:
    """Give the joints outside :data:`VARIABLES` (and not the hip follower) their key-pose
    values in both ``angles`` and ``start_angles``, in place: a refinement of the variables
    must not zero the head, wrists or hands."""
    for name in JOINT_NAMES:
        if name not in VARIABLES and name not in MIMIC and name in keypose_angles:
            angles[name] = np.asarray(keypose_angles[name], dtype=float).copy()
            start_angles[name] = angles[name].copy()


def before_after_similarity(target, angles: dict, start_angles: dict) -> tuple[dict, dict]:
    """Eq. 16 of ``target``'s key-poses against NAO in ``angles`` and in ``start_angles``
    (``({}, {})`` without a target)."""
    if target is None:
        return {}, {}
    return (similarity(target, robot_points(angles)),
            similarity(target, robot_points(start_angles)))  # fmt: skip


def variables_of(angles: Mapping[str, npt.ArrayLike]) -> np.ndarray:
    """Variables (poses, 19) [rad] from joint angles (missing joints count as 0)."""
    n = max((np.atleast_1d(v).shape[0] for v in angles.values()), default=1)
    return np.stack(
        [np.broadcast_to(np.atleast_1d(angles.get(v, 0.0)), (n,)) for v in VARIABLES], axis=1
    ).astype(float)


def step_limits(spacing_s: np.ndarray) -> np.ndarray:
    """Largest change (transitions, 19) [rad] of each variable between key-poses
    ``spacing_s`` (transitions,) [s] apart, for a sine transition within
    :data:`VELOCITY_MARGIN` of the vendor's speed."""
    spacing_s = np.atleast_1d(np.asarray(spacing_s, dtype=float))
    return VELOCITY_MARGIN * 2.0 * spacing_s[:, None] * SPEED / np.pi
