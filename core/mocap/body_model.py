"""The human body model of the paper's Fig. 4a and the body-centred frame the TGA uses.

Eighteen labelled points (:data:`LABELS`) stand for the dancer. Which node of a motion-capture
skeleton gives each point is data: a rig map in ``core/mocap/rigs/`` (see
:mod:`dancebench.mocap.rigs`).

Body-centred frame (:func:`to_body_frame`), per frame:

- origin at CHIP (the centre of the hips);
- z is the world's up axis, unchanged;
- y is the horizontal projection of LHIP - RHIP, normalised (the dancer's left);
- x = y x z, the horizontal direction the pelvis faces (forward).

Only the heading is taken out, so where the dancer stands and which way they face no longer
matter, but tilt stays: a torso leaning forward keeps CSH ahead of CHIP, and a crouch keeps
HEAD low. Removing the full pelvis rotation would erase the lean the robot has to reproduce.
All positions are metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dancebench.common.errors import SkeletonMapError
from dancebench.mocap.labels import LABELS
from dancebench.mocap.rigs import Rig, resolve_rig


def body_points(motion, rig: Rig | str | Path | None = None) -> dict[str, np.ndarray]:
    """The body model's points for every frame of a motion.

    Args:
        motion: A :class:`dancebench.mocap.load.Motion` (anything with ``joint_names`` and
            ``positions`` of shape (frames, nodes, 3) and ``path``).
        rig: Rig map, bundled rig name or TOML path; None takes the motion's own ``rig``
            (the one it was loaded with) or else detects one from the joint names.

    Returns:
        Label -> positions in the motion's frame (metres, z-up world). Shape (frames, 3)
        each, in :data:`LABELS` order.

    Raises:
        SkeletonMapError: no rig fits the skeleton.
    """
    source = getattr(motion, "path", "skeleton")
    rig = resolve_rig(motion.joint_names, rig or getattr(motion, "rig", None), source)
    return {label: rig.evaluate(label, motion.joint_names, motion.positions) for label in LABELS}


def body_frame(points: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Origin and axes of the body-centred frame (see the module docstring).

    Args:
        points: Needs CHIP, LHIP and RHIP, each shape (frames, 3), metres, z-up world.

    Returns:
        origin: CHIP. Shape (frames, 3).
        rotation: World-from-body rotation, columns x (forward), y (left), z (up).
            Shape (frames, 3, 3).

    Raises:
        SkeletonMapError: the hip line is vertical in some frame, so no heading exists.
    """
    left = np.asarray(points["LHIP"], dtype=float) - points["RHIP"]
    left[:, 2] = 0.0
    norm = np.linalg.norm(left, axis=1)
    if (bad := np.flatnonzero(norm < 1e-9)).size:
        raise SkeletonMapError(f"hip line LHIP-RHIP is vertical at frame {bad[0]}: no heading")
    y = left / norm[:, None]
    z = np.broadcast_to([0.0, 0.0, 1.0], y.shape)
    x = np.cross(y, z)
    return np.asarray(points["CHIP"], dtype=float), np.stack([x, y, z], axis=-1)


def to_body_frame(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Express every point in the body-centred frame. Same keys, each shape (frames, 3), metres."""
    origin, rotation = body_frame(points)
    # p_body = R^T (p_world - origin), as a row-vector product for all frames at once
    return {
        label: np.einsum("fab,fa->fb", rotation, np.asarray(p, dtype=float) - origin)
        for label, p in points.items()
    }
