"""Forward kinematics of NAO in numpy, vectorised over frames.

All transforms are expressed in the torso frame (torso origin at 0, identity orientation;
x forward, y left, z up when the robot stands upright). Inputs are joint angles [rad] as scalars
or arrays of shape (frames,); outputs have a leading frames axis.
"""

from __future__ import annotations

from collections.abc import Mapping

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


def link_poses(q: Mapping[str, object]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{link: (R (frames,3,3), p (frames,3) [m])}`` of every link, in the torso frame.

    Joints missing from ``q`` are at 0 rad; a lone LHipYawPitch or RHipYawPitch drives both.
    """
    q = resolve_mimic(q, strict=False)
    n = max((np.atleast_1d(v).shape[0] for v in q.values()), default=1)
    poses = {ROOT_LINK: (np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)))}
    for j in JOINTS:
        r_parent, p_parent = poses[j.parent]
        angle = np.broadcast_to(np.atleast_1d(q.get(j.name, 0.0)), (n,))
        p = p_parent + r_parent @ np.asarray(j.origin)
        poses[j.child] = (r_parent @ axis_angle_matrices(np.asarray(j.axis), angle), p)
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
    return weighted / total


def sole_corners(q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{"LSole"/"RSole": (frames, 4, 3) [m]}``: the corners of each sole, torso frame."""
    poses = link_poses(q)
    return {
        f.name: poses[f.parent][1][:, None, :]
        + np.asarray(SOLE_CORNERS_OF[f.parent]) @ np.swapaxes(poses[f.parent][0], 1, 2)
        for f in FIXED_FRAMES
    }
