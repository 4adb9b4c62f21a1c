"""The humanoids dancebench knows, by name: ``nao`` (the default), ``op3`` and ``g1``.

NAO is described in Python (:mod:`dancebench.robots.nao.description`); the others are
``robots/<name>/model.json``, generated from their vendors' files by
:mod:`dancebench.robots.vendor_import` (each folder's README gives the sources).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from dancebench.common.errors import RobotModelError

from .model import RobotModel, load_model

DEFAULT_ROBOT = "nao"
ROBOT_NAMES = ("nao", "op3", "g1")  #: in listing order


@cache
def robot(name: str) -> RobotModel:
    """The model called ``name`` (one of :data:`ROBOT_NAMES`)."""
    if name == "nao":
        from .nao.description import MODEL

        return MODEL
    if name not in ROBOT_NAMES:
        raise RobotModelError(
            f"--robot: unknown robot {name!r}; known robots: {', '.join(ROBOT_NAMES)}"
        )
    return load_model(Path(__file__).parent / name / "model.json")


def dof(model: RobotModel) -> int:
    """Independently driven joints: the joints less the ones that copy another (one motor)."""
    return len(model.joints) - len(model.mimic)


def standing_height(model: RobotModel) -> float:
    """[m] from the soles to the top of the highest collision primitive, standing in the
    neutral pose (z-up; the soles' corners are the floor)."""
    from .kinematics import link_poses, sole_corners

    poses = link_poses(model, model.neutral)
    floor = min(float(c[0, :, 2].min()) for c in sole_corners(model, model.neutral).values())
    top = -np.inf
    for link, shapes in model.geometry.items():
        rotation, origin = poses[link][0][0], poses[link][1][0]
        for shape in shapes:
            centre = origin + rotation @ np.asarray(shape.center)
            if shape.kind == "box":
                half = np.asarray(shape.size) / 2
                reach = float(np.abs(rotation[2]) @ half)
            elif shape.kind == "sphere":
                reach = shape.size[0]
            else:  # capsule (end spheres) or cylinder (end discs): its axis' half and radius
                column = rotation[:, {"x": 0, "y": 1, "z": 2}[shape.axis]]
                half_length, radius = shape.size[1] / 2, shape.size[0]
                rim = radius if shape.kind == "capsule" else radius * float(
                    np.sqrt(max(0.0, 1.0 - column[2] ** 2)))
                reach = abs(float(column[2])) * half_length + rim
            top = max(top, float(centre[2]) + reach)
    return top - floor


def summary(model: RobotModel) -> dict[str, object]:
    """The listing of ``dancebench robots``: name, dof, height_m, mass_kg, licence, source."""
    return {
        "name": model.name,
        "dof": dof(model),
        "height_m": round(standing_height(model), 4),
        "mass_kg": round(model.total_mass, 4),
        "licence": model.provenance.licence,
        "source": model.provenance.source,
    }
