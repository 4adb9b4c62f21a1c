"""Forward kinematics of a joint tree, vectorised over frames, and the Y-up to z-up turn.

The kernels here know nothing about files: they take parent indices, offsets and per-frame
local translations/rotations as numpy arrays and return world positions. Units are whatever
the inputs use (the BVH file's, until :mod:`core.mocap` scales them to metres).
"""

from __future__ import annotations

import numpy as np

from core.bvh import POSITION_CHANNELS, BvhFile

# Proper rotation taking a Y-up frame (x, y, z) to z-up (z, x, y). For a BVH character that
# faces +Z with its left on +X (both bundled rigs), this gives x forward, y left, z up.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a coordinate axis.

    Args:
        axis: "X", "Y" or "Z".
        angle: Angles [rad]. Shape (frames,).

    Returns:
        Shape (frames, 3, 3), acting on column vectors.
    """
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = {
        "X": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "Y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "Z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def euler_to_matrix(angles: np.ndarray, axes: str) -> np.ndarray:
    """Compose intrinsic rotations in the given axis order, ``R = R_a1 @ R_a2 @ ...``.

    Args:
        angles: Angles [rad], one column per axis. Shape (frames, len(axes)).
        axes: Axis letters in application order, e.g. "ZXY" (the BVH channel order).

    Returns:
        Shape (frames, 3, 3).
    """
    result = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3))
    for k, axis in enumerate(axes):
        result = result @ axis_rotation(axis, angles[:, k])
    return result


def forward_kinematics(
    parents: tuple[int, ...],
    offsets: np.ndarray,
    translations: np.ndarray | None,
    rotations: list[np.ndarray | None],
) -> np.ndarray:
    """World positions of every node of a tree, for all frames at once.

    Node ``j`` sits at ``offsets[j] + translations[:, j]`` in its parent's frame, and its own
    frame is the parent's turned by ``rotations[j]``:
    ``p_j = p_parent + R_parent @ (offset_j + t_j)``, ``R_j = R_parent @ rotations[j]``.

    Args:
        parents: Parent index per node, -1 for roots, ``parents[j] < j``.
        offsets: Shape (nodes, 3).
        translations: Extra per-frame translation. Shape (frames, nodes, 3), or None.
        rotations: Per node, local rotations of shape (frames, 3, 3), or None for identity
            (End Sites and channel-less joints; skipping them is most of the speed).

    Returns:
        World positions. Shape (frames, nodes, 3).
    """
    n_nodes = len(parents)
    n_frames = (
        translations.shape[0]
        if translations is not None
        else next(r.shape[0] for r in rotations if r is not None)
    )
    positions = np.empty((n_frames, n_nodes, 3))
    frames_world: list[np.ndarray | None] = [None] * n_nodes  # None: identity
    for j, parent in enumerate(parents):
        local = offsets[j] if translations is None else offsets[j] + translations[:, j]
        if parent < 0:
            positions[:, j] = local
            frames_world[j] = rotations[j]
            continue
        parent_frame = frames_world[parent]
        if parent_frame is None:
            positions[:, j] = positions[:, parent] + local
        else:
            positions[:, j] = positions[:, parent] + (parent_frame @ local[..., None])[..., 0]
        if rotations[j] is None:
            frames_world[j] = parent_frame
        elif parent_frame is None:
            frames_world[j] = rotations[j]
        else:
            frames_world[j] = parent_frame @ rotations[j]
    return positions


def bvh_local_motion(bvh: BvhFile) -> tuple[np.ndarray | None, list[np.ndarray | None]]:
    """Per-frame local translations and rotations of every BVH node.

    Returns:
        translations: Position-channel values (file units), shape (frames, nodes, 3), or None
            when no node has position channels.
        rotations: Per node, shape (frames, 3, 3) composed in the node's channel order, or
            None for nodes without rotation channels.
    """
    motion = bvh.motion
    translations = None
    rotations: list[np.ndarray | None] = []
    for j, channels in enumerate(bvh.channels):
        start = bvh.channel_start[j]
        axes, columns = "", []
        for k, channel in enumerate(channels):
            if channel in POSITION_CHANNELS:
                if translations is None:
                    translations = np.zeros((bvh.n_frames, len(bvh.names), 3))
                translations[:, j, "XYZ".index(channel[0])] = motion[:, start + k]
            else:
                axes += channel[0]
                columns.append(start + k)
        rotations.append(euler_to_matrix(np.radians(motion[:, columns]), axes) if axes else None)
    return translations, rotations


def bvh_world_positions(bvh: BvhFile) -> np.ndarray:
    """World positions of every BVH node in file units and file axes. Shape (frames, nodes, 3)."""
    translations, rotations = bvh_local_motion(bvh)
    return forward_kinematics(bvh.parents, bvh.offsets, translations, rotations)


def y_up_to_z_up(points: np.ndarray) -> np.ndarray:
    """Turn points from a Y-up frame to the z-up frame (a proper rotation, not a mirror).

    ``(x, y, z)`` Y-up becomes ``(z, x, y)`` z-up. Shape (..., 3) in, same shape out.
    """
    return points[..., [2, 0, 1]]
