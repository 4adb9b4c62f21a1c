"""Self-collision distances of any robot, on its shared pair list, in numpy.

Every collision primitive of the robot's description (:mod:`dancebench.robots.model`) in the
root frame, and the signed distance between each pair of links
(:func:`dancebench.robots.pairs.collision_pairs`): the least over their primitives, with the
exact kernels NAO's collision repair uses
(:func:`dancebench.refine.collision_repair.primitive_distance`; two spheres: centre distance
less the radii). Vectorised over poses. Metres, root frame.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.refine.collision_repair import primitive_distance
from dancebench.robots.kinematics import link_poses
from dancebench.robots.model import RobotModel
from dancebench.robots.pairs import collision_pairs

_AXIS = {"x": 0, "y": 1, "z": 2}


def primitives(model: RobotModel, poses: Mapping) -> dict[str, list[tuple]]:
    """``link -> [(kind, centre (n, 3) [m], rotation (n, 3, 3), size), ...]`` of every
    primitive (size as :func:`dancebench.refine.collision_repair.link_boxes`: half-extents
    of a box, radius of a sphere, (radius, half-length, axis index) of a capsule)."""
    out: dict[str, list[tuple]] = {}
    for link, shapes in model.geometry.items():
        rotation, position = poses[link]
        rotation = np.broadcast_to(rotation, (len(position), 3, 3))
        for shape in shapes:
            centre = position + rotation @ np.asarray(shape.center)
            if shape.kind == "box":
                size: object = np.asarray(shape.size) / 2
            elif shape.kind == "capsule":
                size = (shape.size[0], shape.size[1] / 2, _AXIS[shape.axis])
            elif shape.kind == "sphere":
                size = shape.size[0]
            else:  # the descriptions have no bare cylinders (engines disagree on them)
                raise ValueError(f"{model.name}: {link}: no distance kernel for a {shape.kind}")
            out.setdefault(link, []).append((shape.kind, centre, rotation, size))
    return out


def _distance(a: tuple, b: tuple) -> np.ndarray:
    if a[0] == b[0] == "sphere":
        return np.linalg.norm(a[1] - b[1], axis=-1) - a[3] - b[3]
    return primitive_distance(a, b)


def pair_distances(model: RobotModel, angles: Mapping[str, object] | None = None, *,
                   poses: Mapping | None = None,
                   pairs: tuple[tuple[str, str], ...] | None = None) -> np.ndarray:  # fmt: skip
    """Signed distance (n, pairs) [m] between the links of each pair (default: the robot's
    whole list) in ``angles`` (joint -> (n,) [rad]) or their ``poses``; negative =
    overlapping."""
    if poses is None:
        poses = link_poses(model, angles or {})
    shapes = primitives(model, poses)
    pairs = collision_pairs(model) if pairs is None else pairs
    columns = []
    for a, b in pairs:
        columns.append(np.min([_distance(sa, sb) for sa in shapes[a] for sb in shapes[b]],
                              axis=0))  # fmt: skip
    n = len(next(iter(poses.values()))[1])
    return np.stack(columns, axis=1) if columns else np.zeros((n, 0))
