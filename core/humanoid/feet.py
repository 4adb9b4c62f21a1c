"""Both feet of a standing key-pose where the neutral pose puts them: the leg joints moved
until the soles are flat, level and in place (:func:`plant_feet`), and how far a solution is
from that (:func:`sole_error`). ``problem`` is the key-pose solve's
(:class:`dancebench.humanoid.solve._Problem`: the model, its free joints ``names``, the
neutral soles' rotations ``sole0`` and separation ``separation0``, the joint bounds).
Root frame, z-up; metres, radians."""

from __future__ import annotations

import numpy as np

from dancebench.robots.kinematics import link_poses

_H = 1e-6  #: [rad] finite-difference step


def skew(r: np.ndarray) -> np.ndarray:
    """The rotation-vector part (..., 3) of rotation matrices (..., 3, 3) near identity."""
    return 0.5 * np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0],
                           r[..., 1, 0] - r[..., 0, 1]], axis=-1)  # fmt: skip


def plant_feet(problem, x: np.ndarray) -> np.ndarray:
    """The leg joints moved (Gauss-Newton, least change) so that the feet hold their places
    exactly: sole rotations and separation to 1e-10, the rest unchanged."""
    model = problem.model
    legs = [k for k, name in enumerate(problem.names) if name in model.leg_joints]
    left, right = model.fixed_frames

    def feet(xs: np.ndarray) -> np.ndarray:
        poses = link_poses(model, problem.angles(xs))
        return np.concatenate([
            skew(np.swapaxes(problem.sole0[0], -1, -2) @ poses[left.name][0]),
            skew(np.swapaxes(problem.sole0[1], -1, -2) @ poses[right.name][0]),
            poses[left.name][1] - poses[right.name][1] - problem.separation0], axis=1)  # fmt: skip

    out = x.copy()
    for k in range(len(out)):
        for _ in range(20):
            probe = np.repeat(out[k:k + 1], len(legs) + 1, axis=0)
            probe[1 + np.arange(len(legs)), legs] += _H
            r = feet(probe)
            if np.abs(r[0]).max() < 1e-10:
                break
            jac = ((r[1:] - r[0]) / _H).T
            out[k, legs] -= np.linalg.lstsq(jac, r[0], rcond=None)[0]
            out[k] = np.clip(out[k], problem.lower, problem.upper)
    return out


def sole_error(problem, poses) -> float:
    """[m] the largest distance of a right sole corner from where the left sole's placement
    and the neutral separation put it (both feet flat and in place: 0)."""
    model = problem.model
    left, right = model.fixed_frames
    corners = np.asarray(model.sole_corners[right.parent])
    placed = (poses[left.name][1] - problem.separation0)[:, None, :]
    r_left = poses[left.name][0] @ np.swapaxes(problem.sole0[0], -1, -2) @ problem.sole0[1]
    frame = poses[right.parent]
    offset = np.asarray(right.origin)
    actual = frame[1][:, None, :] + (corners @ np.swapaxes(frame[0], 1, 2))
    wanted = placed + ((corners - offset) @ np.swapaxes(r_left, 1, 2))
    return float(np.linalg.norm(actual - wanted, axis=-1).max())
