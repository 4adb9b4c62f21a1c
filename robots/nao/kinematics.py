"""Forward kinematics of NAO in numpy, vectorised over frames: :mod:`dancebench.robots.kinematics`
bound to NAO's model.

All transforms are expressed in the torso frame (torso origin at 0, identity orientation;
x forward, y left, z up when the robot stands upright). Inputs are joint angles [rad] as scalars
or arrays of shape (frames,); outputs have a leading frames axis.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.robots import kinematics as _generic
from dancebench.robots.kinematics import axis_angle_matrices

from .description import MODEL

__all__ = ["axis_angle_matrices", "com_position", "frame_positions", "link_poses",
           "resolve_mimic", "sole_corners"]  # fmt: skip


def resolve_mimic(q: Mapping[str, object], *, strict: bool = True) -> dict[str, np.ndarray]:
    """Joint angles with the hip yaw-pitch motor applied to both legs.

    RHipYawPitch follows LHipYawPitch (one motor): giving only one of them sets both. Giving
    both with different values raises when ``strict`` (a command no robot can follow); with
    ``strict=False`` both are kept as given (what an engine reached may differ slightly).
    """
    return _generic.resolve_mimic(MODEL, q, strict=strict)


def link_poses(q: Mapping[str, object], *, reuse: Mapping | None = None,
               changed: frozenset[str] = frozenset()) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{link: (R (frames,3,3), p (frames,3) [m])}`` of every link, in the torso frame
    (:func:`dancebench.robots.kinematics.link_poses`)."""
    return _generic.link_poses(MODEL, q, reuse=reuse, changed=changed)


def frame_positions(q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{NAOqi joint name or "LSole"/"RSole": position (frames, 3) [m]}`` in the torso frame."""
    return _generic.frame_positions(MODEL, q)


def com_position(q: Mapping[str, object]) -> np.ndarray:
    """Whole-body centre of mass (frames, 3) [m] in the torso frame."""
    return _generic.com_position(MODEL, q)


def sole_corners(q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{"LSole"/"RSole": (frames, 4, 3) [m]}``: the corners of each sole, torso frame."""
    return _generic.sole_corners(MODEL, q)
