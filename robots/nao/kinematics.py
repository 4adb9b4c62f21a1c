"""Forward kinematics of NAO in numpy, vectorised over frames.

All transforms are expressed in the torso frame (torso origin at 0, identity orientation;
x forward, y left, z up when the robot stands upright). Inputs are joint angles [rad] as scalars
or arrays of shape (frames,); outputs have a leading frames axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import cast

import numpy as np

from .description import FIXED_FRAMES, INERTIALS, JOINTS, MIMIC, ROOT_LINK, SOLE_CORNERS_OF


def resolve_mimic(q: Mapping[str, object], *, strict: bool = True) -> dict[str, np.ndarray]:
    """Joint angles with the hip yaw-pitch motor applied to both legs.

    RHipYawPitch follows LHipYawPitch (one motor): giving only one of them sets both. Giving
    both with different values raises when ``strict`` (a command no robot can follow); with
    ``strict=False`` both are kept as given (what an engine reached may differ slightly).
    """
    out = {name: np.asarray(value, dtype=float) for name, value in q.items()}
    for follower, leader in MIMIC.items():
        if leader in out and follower in out:
            gap = float(np.max(np.abs(out[leader] - out[follower]), initial=0.0))
            if strict and not gap <= 1e-9:
                from dancebench.common.errors import RobotModelError

                raise RobotModelError(
                    f"{follower} must equal {leader} (one motor on NAO); they differ by up to "
                    f"{gap:.3g} rad"
                )
        elif follower in out:
            out[leader] = out[follower]
        elif leader in out:
            out[follower] = out[leader]
    return out


def axis_angle_matrices(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about unit ``axis`` (3,) by ``angle`` [rad] (frames,) -> (frames, 3, 3)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s = np.sin(angle)[:, None, None]
    c = np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _principal(axis) -> tuple[int, float] | None:
    """``(index, sign)`` of an axis along x, y or z (unit or not); None for another axis."""
    axis = np.asarray(axis, dtype=float)
    index = int(np.argmax(np.abs(axis)))
    others = np.delete(axis, index)
    return (index, float(np.sign(axis[index]))) if not others.any() else None


_PRINCIPAL = {j.name: _principal(j.axis) for j in JOINTS}
_FEW = 32  #: below this many frames the 3x3 product is the quicker (less numpy overhead)


def _rotated(r_parent: np.ndarray, axis, angle: np.ndarray, principal) -> np.ndarray:
    """``r_parent @ R(axis, angle)``, (frames, 3, 3). About x, y or z (``principal``: every
    NAO joint but the hip yaw-pitch) the product is two columns mixed by cos and sin, with no
    3x3 product: the same matrix to the last bits, in less time."""
    if principal is None or len(angle) < _FEW:
        return r_parent @ axis_angle_matrices(np.asarray(axis), angle)
    index, sign = principal
    c, s = np.cos(angle)[:, None], sign * np.sin(angle)[:, None]
    a, b = (index + 1) % 3, (index + 2) % 3  # R's columns a, b turn in the a-b plane
    out = np.empty(np.broadcast_shapes(r_parent.shape, (len(angle), 3, 3)))
    out[:, :, index] = r_parent[:, :, index]
    out[:, :, a] = c * r_parent[:, :, a] + s * r_parent[:, :, b]
    out[:, :, b] = c * r_parent[:, :, b] - s * r_parent[:, :, a]
    return out


def link_poses(q: Mapping[str, object], *, reuse: Mapping | None = None,
               changed: frozenset[str] = frozenset()) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{link: (R (frames,3,3), p (frames,3) [m])}`` of every link, in the torso frame.

    Joints missing from ``q`` are at 0 rad; a lone LHipYawPitch or RHipYawPitch drives both.
    ``reuse``: the poses of an earlier call whose angles differ from ``q`` only in the joints
    ``changed``: every link not below one of them is taken from it (an iterative solve over
    the legs need not recompute the arms).
    """
    q = resolve_mimic(q, strict=False)
    n = max((np.atleast_1d(v).shape[0] for v in q.values()), default=1)
    poses = {ROOT_LINK: (np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)))}
    moved = {ROOT_LINK: False}
    for j in JOINTS:
        moved[j.child] = moved[j.parent] or j.name in changed
        if reuse is not None and not moved[j.child]:
            poses[j.child] = reuse[j.child]
            continue
        r_parent, p_parent = poses[j.parent]
        angle = np.broadcast_to(np.atleast_1d(q.get(j.name, 0.0)), (n,)).astype(float)
        p = p_parent + r_parent @ np.asarray(j.origin)
        poses[j.child] = (_rotated(r_parent, j.axis, angle, _PRINCIPAL[j.name]), p)
    for f in FIXED_FRAMES:
        r_parent, p_parent = poses[f.parent]
        poses[f.name] = (r_parent, p_parent + r_parent @ np.asarray(f.origin))
    return poses


def frame_positions(q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{NAOqi joint name or "LSole"/"RSole": position (frames, 3) [m]}`` in the torso frame.

    A joint's frame is its child link's frame (the URDF convention the engines share).
    """
    poses = link_poses(q)
    out = {j.name: poses[j.child][1] for j in JOINTS}
    out.update({f.name: poses[f.name][1] for f in FIXED_FRAMES})
    return out


def com_position(q: Mapping[str, object]) -> np.ndarray:
    """Whole-body centre of mass (frames, 3) [m] in the torso frame."""
    poses = link_poses(q)
    total = sum(i.mass for i in INERTIALS.values())
    weighted = sum(
        inertial.mass * (poses[link][1] + poses[link][0] @ np.asarray(inertial.com))
        for link, inertial in INERTIALS.items()
    )
    return cast(np.ndarray, weighted / total)  # a sum of arrays


def sole_corners(q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{"LSole"/"RSole": (frames, 4, 3) [m]}``: the corners of each sole, torso frame."""
    poses = link_poses(q)
    return {
        f.name: poses[f.parent][1][:, None, :]
        + np.asarray(SOLE_CORNERS_OF[f.parent]) @ np.swapaxes(poses[f.parent][0], 1, 2)
        for f in FIXED_FRAMES
    }
