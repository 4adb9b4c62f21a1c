"""Collision primitives of our own, fitted to a vendor's collision meshes (used by
:mod:`dancebench.robots.vendor_import`).

The vendor meshes are never copied: their vertices are read from the MJCF compiled by MuJoCo
(``mesh_vert``, already scaled, placed by each geom's ``geom_xpos``/``geom_xmat``) at the zero
pose, where every one of our link frames is parallel to the world, so a vertex's coordinates
in our link frame are its world position minus the link origin's. The primitives are
deterministic functions of those points.
"""

from __future__ import annotations

import numpy as np

AXES = "xyz"


def geom_points(model, data, geom: int, samples: int = 24) -> np.ndarray:
    """World points [m] (n, 3) of collision geom ``geom``: a mesh's vertices, or points on the
    surface of a cylinder/capsule/sphere/box primitive."""
    import mujoco

    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    T = mujoco.mjtGeom
    if kind == int(T.mjGEOM_MESH):
        m = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[m], model.mesh_vertnum[m]
        local = np.asarray(model.mesh_vert[start : start + count], dtype=float)
    elif kind in (int(T.mjGEOM_CYLINDER), int(T.mjGEOM_CAPSULE)):
        t = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
        ring = np.stack([size[0] * np.cos(t), size[0] * np.sin(t)], axis=1)
        local = np.concatenate([np.column_stack([ring, np.full(len(t), z)])
                                for z in (-size[1], size[1])])  # fmt: skip
        if kind == int(T.mjGEOM_CAPSULE):
            local = np.concatenate([local, [[0, 0, size[1] + size[0]], [0, 0, -size[1] - size[0]]]])
    elif kind == int(T.mjGEOM_SPHERE):
        local = np.concatenate([np.eye(3), -np.eye(3)]) * size[0]
    elif kind == int(T.mjGEOM_BOX):
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = local * size
    else:
        raise ValueError(f"geom {geom}: unsupported collision geom type {kind}")
    return local @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom]


def nearest_axis(points: np.ndarray) -> int:
    """Index of the frame axis (0 x, 1 y, 2 z) nearest the points' principal axis."""
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return int(np.argmax(np.abs(vectors[:, -1])))


def fit_capsule(points: np.ndarray, axis: int | None = None, pct: float = 90.0,
                shrink: float = 0.0) -> dict:  # fmt: skip
    """A capsule along the frame axis nearest the principal one, centred on the points'
    bounding box: the radius the ``pct`` percentile of the points' distances from that axis,
    the segment the extent along the axis less the radius at each end (its end caps reach
    the extent) and less ``shrink`` [m] at each end (to clear a neighbour at a joint); a
    sphere of that radius where the segment would be shorter than 1 mm."""
    axis = nearest_axis(points) if axis is None else axis
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    others = [i for i in range(3) if i != axis]
    radius = float(np.percentile(np.linalg.norm((points - centre)[:, others], axis=1), pct))
    half = max(0.0, (hi[axis] - lo[axis]) / 2 - radius - shrink)
    if half < 0.5e-3:  # no segment to speak of: a sphere (a capsule must have a length)
        return {"kind": "sphere", "size": [radius], "center": list(centre)}
    return {"kind": "capsule", "size": [radius, 2 * half], "center": list(centre),
            "axis": AXES[axis]}  # fmt: skip


def fit_sphere(points: np.ndarray, pct: float = 90.0) -> dict:
    """A sphere at the points' bounding-box centre, radius the ``pct`` percentile distance."""
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = float(np.percentile(np.linalg.norm(points - centre, axis=1), pct))
    return {"kind": "sphere", "size": [radius], "center": list(centre)}


def fit_box(points: np.ndarray, pct: float = 2.0) -> dict:
    """A box spanning the ``pct``..``100 - pct`` percentiles of the points on each axis."""
    lo, hi = np.percentile(points, pct, axis=0), np.percentile(points, 100 - pct, axis=0)
    return {"kind": "box", "size": list(hi - lo), "center": list((lo + hi) / 2)}
