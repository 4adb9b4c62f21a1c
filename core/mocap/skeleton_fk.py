"""Forward kinematics of a joint tree, vectorised over frames, and the Y-up to z-up turn.

The kernels here know nothing about files: they take parent indices, offsets and per-frame
local translations/rotations as numpy arrays and return world positions. Units are whatever
the inputs use (the BVH file's, until :mod:`dancebench.mocap.load` scales them to metres).
"""

from __future__ import annotations

import numpy as np

from dancebench.mocap.bvh import POSITION_CHANNELS, BvhFile

# Proper rotation taking a Y-up frame (x, y, z) to z-up (z, x, y). For a BVH character that
# faces +Z with its left on +X (both bundled rigs), this gives x forward, y left, z up.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


# The plane (i, j) each axis turns, ordered so that R[i, j] = -sin and R[j, i] = +sin.
_PLANE = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a coordinate axis.

    Args:
        axis: "X", "Y" or "Z".
        angle: Angles [rad]. Any shape (...).

    Returns:
        Shape (..., 3, 3), acting on column vectors.
    """
    c, s = np.cos(angle), np.sin(angle)
    result = np.zeros(np.shape(angle) + (3, 3))
    i, j = _PLANE[axis]
    k = 3 - i - j
    result[..., k, k] = 1.0
    result[..., i, i] = c
    result[..., j, j] = c
    result[..., i, j] = -s
    result[..., j, i] = s
    return result


def matvec3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for stacks of 3x3 matrices (..., 3, 3) and vectors (..., 3)."""
    return a[..., 0] * v[..., 0, None] + a[..., 1] * v[..., 1, None] + a[..., 2] * v[..., 2, None]


def _turn(a, b, c, s):
    """``(a c + b s, b c - a s)``, skipping the work where a or b is still a literal 0 or 1."""
    if isinstance(a, float) and isinstance(b, float):  # an identity row: (1, 0) or (0, 1)
        return (c, -s) if a else (s, c) if b else (0.0, 0.0)
    return a * c + b * s, b * c - a * s


def euler_to_matrix(angles: np.ndarray, axes: str) -> np.ndarray:
    """Compose intrinsic rotations in the given axis order, ``R = R_a1 @ R_a2 @ ...``.

    Args:
        angles: Angles [rad], last axis one entry per letter of ``axes``. Shape (..., k).
        axes: Axis letters in application order, e.g. "ZXY" (the BVH channel order).

    Returns:
        Shape (..., 3, 3).
    """
    # One contiguous array per matrix entry, starting from the identity: right-multiplying
    # by a turn about one axis only mixes two columns, so each step is six multiply-adds
    # on whole arrays (no 3x3 products, no strided access until the final assembly).
    per_axis = np.moveaxis(np.asarray(angles, dtype=float), -1, 0)
    cos, sin = np.cos(per_axis), np.sin(per_axis)
    m: list[list] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    for k, axis in enumerate(axes):
        i, j = _PLANE[axis]
        for row in m:
            row[i], row[j] = _turn(row[i], row[j], cos[k], sin[k])
    result = np.empty(per_axis.shape[1:] + (3, 3))
    for r in range(3):
        for c in range(3):
            result[..., r, c] = m[r][c]
    return result


def tree_levels(parents: tuple[int, ...]) -> list[np.ndarray]:
    """Node indices grouped by depth (roots first): a level only needs the levels above."""
    depth = np.zeros(len(parents), dtype=int)
    for j, parent in enumerate(parents):
        depth[j] = depth[parent] + 1 if parent >= 0 else 0
    return [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]


def forward_kinematics(
    parents: tuple[int, ...],
    offsets: np.ndarray,
    translations: np.ndarray | None,
    rotations: np.ndarray,
) -> np.ndarray:
    """World positions of every node of a tree, for all frames at once.

    Node ``j`` sits at ``offsets[j] + translations[j]`` in its parent's frame, and its own
    frame is the parent's turned by ``rotations[j]``:
    ``p_j = p_parent + R_parent @ (offset_j + t_j)``, ``R_j = R_parent @ rotations[j]``.
    The tree is walked one depth level at a time, each step handling every node of that
    level in every frame. Inputs are node-major so that a level's nodes are whole
    contiguous blocks (3x faster than frame-major here).

    Args:
        parents: Parent index per node, -1 for roots, ``parents[j] < j``.
        offsets: Shape (nodes, 3).
        translations: Extra per-frame translation. Shape (nodes, frames, 3), or None.
        rotations: Local rotations. Shape (nodes, frames, 3, 3).

    Returns:
        World positions. Shape (frames, nodes, 3).
    """
    parent_index = np.asarray(parents)
    local = np.broadcast_to(offsets[:, None, :], rotations.shape[:2] + (3,))
    if translations is not None:
        local = local + translations
    has_children = np.zeros(len(parents), dtype=bool)
    has_children[parent_index[parent_index >= 0]] = True
    positions = np.empty(rotations.shape[:2] + (3,))
    frames_world = np.empty_like(rotations)
    for level in tree_levels(parents):
        parent = parent_index[level]
        if parent[0] < 0:  # a level of roots holds only roots
            positions[level] = local[level]
            frames_world[level] = rotations[level]
            continue
        positions[level] = positions[parent] + matvec3(frames_world[parent], local[level])
        inner = level[has_children[level]]  # leaves' own frames are never needed
        if inner.size:
            frames_world[inner] = frames_world[parent_index[inner]] @ rotations[inner]
    return positions.transpose(1, 0, 2)


def bvh_local_motion(bvh: BvhFile) -> tuple[np.ndarray | None, np.ndarray]:
    """Per-frame local translations and rotations of every BVH node, node-major.

    Returns:
        translations: Position-channel values (file units), shape (nodes, frames, 3), or None
            when no node has position channels.
        rotations: Shape (nodes, frames, 3, 3), each node's channels composed in its order;
            identity for End Sites and joints without rotation channels.
    """
    n_nodes, n_frames = len(bvh.names), bvh.n_frames
    translations = None
    rotations = np.empty((n_nodes, n_frames, 3, 3))
    rotations[:] = np.eye(3)
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, channels in enumerate(bvh.channels):
        start = bvh.channel_start[j]
        axes, columns = "", []
        for k, channel in enumerate(channels):
            if channel in POSITION_CHANNELS:
                if translations is None:
                    translations = np.zeros((n_nodes, n_frames, 3))
                translations[j, :, "XYZ".index(channel[0])] = bvh.motion[:, start + k]
            else:
                axes += channel[0]
                columns.append(start + k)
        if axes:
            nodes, node_columns = by_order.setdefault(axes, ([], []))
            nodes.append(j)
            node_columns.append(columns)
    # Joints sharing a channel order are rotated together: (joints, frames, axes) at once.
    for axes, (nodes, node_columns) in by_order.items():
        angles = np.radians(bvh.motion[:, np.array(node_columns)]).transpose(1, 0, 2)
        rotations[nodes] = euler_to_matrix(angles, axes)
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
