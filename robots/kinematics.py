"""Forward kinematics of any :class:`~dancebench.robots.model.RobotModel` in numpy,
vectorised over frames.

All transforms are expressed in the root link's frame (root origin at 0, identity
orientation; x forward, y left, z up when the robot stands upright). Inputs are joint angles
[rad] as scalars or arrays of shape (frames,); outputs have a leading frames axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import cast

import numpy as np

from .model import RobotModel


def resolve_mimic(model: RobotModel, q: Mapping[str, object], *,
                  strict: bool = True) -> dict[str, np.ndarray]:  # fmt: skip
    """Joint angles with each shared motor (``model.mimic``) applied to both joints.

    Giving only one of a mimic pair sets both. Giving both with different values raises when
    ``strict`` (a command no robot can follow); with ``strict=False`` both are kept as given
    (what an engine reached may differ slightly).
    """
    out = {name: np.asarray(value, dtype=float) for name, value in q.items()}
    for follower, leader in model.mimic.items():
        if leader in out and follower in out:
            gap = float(np.max(np.abs(out[leader] - out[follower]), initial=0.0))
            if strict and not gap <= 1e-9:
                from dancebench.common.errors import RobotModelError

                raise RobotModelError(
                    f"{follower} must equal {leader} (one motor on {model.title}); they differ "
                    f"by up to {gap:.3g} rad"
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


@cache
def _principals(model: RobotModel) -> dict[str, tuple[int, float] | None]:
    return {j.name: _principal(j.axis) for j in model.joints}


_FEW = 32  #: below this many frames the 3x3 product is the quicker (less numpy overhead)


def _rotated(r_parent: np.ndarray, axis, angle: np.ndarray, principal) -> np.ndarray:
    """``r_parent @ R(axis, angle)``, (frames, 3, 3). About x, y or z (``principal``) the
    product is two columns mixed by cos and sin, with no 3x3 product: the same matrix to the
    last bits, in less time."""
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


def link_poses(model: RobotModel, q: Mapping[str, object], *, reuse: Mapping | None = None,
               changed: frozenset[str] = frozenset()) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{link: (R (frames,3,3), p (frames,3) [m])}`` of every link, in the root frame.

    Joints missing from ``q`` are at 0 rad; one joint of a mimic pair drives both.
    ``reuse``: the poses of an earlier call whose angles differ from ``q`` only in the joints
    ``changed``: every link not below one of them is taken from it (an iterative solve over
    the legs need not recompute the arms).
    """
    q = resolve_mimic(model, q, strict=False)
    principals = _principals(model)
    n = max((np.atleast_1d(v).shape[0] for v in q.values()), default=1)
    poses = {model.root_link: (np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)))}
    moved = {model.root_link: False}
    for j in model.joints:
        moved[j.child] = moved[j.parent] or j.name in changed
        if reuse is not None and not moved[j.child]:
            poses[j.child] = reuse[j.child]
            continue
        r_parent, p_parent = poses[j.parent]
        angle = np.broadcast_to(np.atleast_1d(q.get(j.name, 0.0)), (n,)).astype(float)
        p = p_parent + r_parent @ np.asarray(j.origin)
        poses[j.child] = (_rotated(r_parent, j.axis, angle, principals[j.name]), p)
    for f in model.fixed_frames:
        r_parent, p_parent = poses[f.parent]
        poses[f.name] = (r_parent, p_parent + r_parent @ np.asarray(f.origin))
    return poses


def frame_positions(model: RobotModel, q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{joint name or "LSole"/"RSole": position (frames, 3) [m]}`` in the root frame.

    A joint's frame is its child link's frame (the URDF convention the engines share).
    """
    poses = link_poses(model, q)
    out = {j.name: poses[j.child][1] for j in model.joints}
    out.update({f.name: poses[f.name][1] for f in model.fixed_frames})
    return out


def com_position(model: RobotModel, q: Mapping[str, object]) -> np.ndarray:
    """Whole-body centre of mass (frames, 3) [m] in the root frame."""
    poses = link_poses(model, q)
    weighted = sum(
        inertial.mass * (poses[link][1] + poses[link][0] @ np.asarray(inertial.com))
        for link, inertial in model.inertials.items()
    )
    return cast(np.ndarray, weighted / model.total_mass)  # a sum of arrays


def sole_corners(model: RobotModel, q: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``{"LSole"/"RSole": (frames, 4, 3) [m]}``: the corners of each sole, root frame."""
    poses = link_poses(model, q)
    return {
        f.name: poses[f.parent][1][:, None, :]
        + np.asarray(model.sole_corners[f.parent]) @ np.swapaxes(poses[f.parent][0], 1, 2)
        for f in model.fixed_frames
    }


def joints_above(model: RobotModel, link: str) -> list[str]:
    """The joints from ``link`` up to the root, nearest first (a link's frame moves with
    exactly these)."""
    of_child = {j.child: j for j in model.joints}
    out = []
    while link in of_child:
        out.append(of_child[link].name)
        link = of_child[link].parent
    return out


def sample_configurations(model: RobotModel, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """``n`` joint configurations drawn uniformly inside the joint limits [rad], each mimic
    joint equal to its leader. Returns ``{joint: (n,)}``."""
    rng = np.random.default_rng(seed)
    q = {j.name: rng.uniform(j.lower, j.upper, n) for j in model.joints}
    for follower, leader in model.mimic.items():
        q[follower] = q[leader].copy()
    return q
