"""How much a trajectory's legs dance, and how much of a reference's single support it keeps.

Both compare a played trajectory with the paper's clamped analytic trajectory of the same
key-poses (:func:`dancebench.retarget.trajectory.dance_trajectory`). Angles in radians.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.retarget.kinematic_balance import feet_on_floor
from dancebench.robots.nao import JOINT_NAMES

#: The leg joints (both hip yaw-pitch joints, as the trajectory commands them).
LEG_JOINTS: tuple[str, ...] = tuple(
    n for n in JOINT_NAMES if "Hip" in n or "Knee" in n or "Ankle" in n
)


def leg_motion_rms(angles: Mapping[str, np.ndarray]) -> float:
    """RMS [rad] over samples and leg joints of each joint's deviation from its mean."""
    q = np.stack([np.asarray(angles[n], dtype=float) for n in LEG_JOINTS], axis=1)
    return float(np.sqrt(np.mean((q - q.mean(axis=0)) ** 2)))


#: [rad] RMS leg motion under which a reference's legs stand still (0.06 deg): a ratio over
#: it would only measure round-off (a motionless clip once read "11274032799 %")
STILL_RMS = 1e-3


def legs_motion_ratio(angles: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]):
    """:func:`leg_motion_rms` of ``angles`` over that of ``reference`` (joint -> (T,) [rad]);
    None where the reference's legs stand still (under :data:`STILL_RMS`)."""
    base = leg_motion_rms(reference)
    return None if base < STILL_RMS else leg_motion_rms(angles) / base


def _array(angles: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.stack([np.asarray(angles[n], dtype=float) for n in JOINT_NAMES], axis=1)


def single_support_kept(angles: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]):
    """Fraction of the reference's single-support samples (one sole off the floor,
    :func:`dancebench.retarget.kinematic_balance.feet_on_floor`) at which ``angles`` (same
    samples) is in single support too; None where the reference never is."""
    single_ref = ~feet_on_floor(_array(reference)).all(axis=1)
    if not single_ref.any():
        return None
    single = ~feet_on_floor(_array(angles)).all(axis=1)
    return float((single & single_ref).sum() / single_ref.sum())


__all__ = ["LEG_JOINTS", "STILL_RMS", "leg_motion_rms", "legs_motion_ratio", "single_support_kept"]
