"""Generate the URDF of a robot model that PyBullet and DART load (``export-robot`` writes it).

The file is produced from a :class:`~dancebench.robots.model.RobotModel`; it has no meshes,
only our own primitive collision shapes, which double as visuals.

Capsules, three ways (``capsules=``): "native" writes URDF's ``<capsule>`` (PyBullet reads
it); "composed" writes the same solid as a cylinder and a sphere at each end (plain URDF, for
tools without capsules, and DART, whose URDF parser has no capsule and whose FCL detector
no CapsuleShape: ``export-robot``, the DART backend); "omitted" leaves them out.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import cast
from xml.sax.saxutils import quoteattr

from dancebench.common.atomic import write_text

from .model import RobotModel, Shape

SOLE_LINK_MASS = 1e-6  # [kg] token mass of the exported sole links (see urdf_string)


def _vec(values) -> str:
    return " ".join(repr(float(v)) for v in values)


CAPSULE_MODES = ("native", "composed", "omitted")


def _capsule_parts(shape: Shape) -> list[Shape]:
    """A capsule as the union of its cylinder and its two end spheres (the same solid)."""
    radius, length = shape.size
    axis = {"x": 0, "y": 1, "z": 2}[shape.axis]
    ends = []
    for sign in (-1.0, 1.0):
        centre = list(shape.center)
        centre[axis] += sign * length / 2
        ends.append(Shape("sphere", (radius,), cast(tuple[float, float, float], tuple(centre))))
    return [Shape("cylinder", (radius, length), shape.center, shape.axis), *ends]


def _shape_xml(shape: Shape, capsules: str = "native") -> str:
    if shape.kind == "capsule" and capsules != "native":
        if capsules == "omitted":
            return ""
        return "".join(_shape_xml(part) for part in _capsule_parts(shape))
    # URDF cylinders and capsules lie along z; an x-axis one is turned +90 deg about y, a
    # y-axis one -90 deg about x.
    rpy: tuple[float, float, float] = (0, 0, 0)
    if shape.kind in ("cylinder", "capsule") and shape.axis == "x":
        rpy = (0.0, math.pi / 2, 0.0)
    elif shape.kind in ("cylinder", "capsule") and shape.axis == "y":
        rpy = (-math.pi / 2, 0.0, 0.0)
    if shape.kind == "box":
        geometry = f'<box size="{_vec(shape.size)}"/>'
    elif shape.kind == "cylinder":
        geometry = f'<cylinder radius="{shape.size[0]!r}" length="{shape.size[1]!r}"/>'
    elif shape.kind == "capsule":
        geometry = f'<capsule radius="{shape.size[0]!r}" length="{shape.size[1]!r}"/>'
    elif shape.kind == "sphere":
        geometry = f'<sphere radius="{shape.size[0]!r}"/>'
    else:
        raise ValueError(f"unknown shape kind {shape.kind!r}")
    origin = f'<origin xyz="{_vec(shape.center)}" rpy="{_vec(rpy)}"/>'
    return (
        f"    <visual>{origin}<geometry>{geometry}</geometry></visual>\n"
        f"    <collision>{origin}<geometry>{geometry}</geometry></collision>\n"
    )


def _link_xml(model: RobotModel, name: str, capsules: str = "native") -> str:
    body = ""
    inertial = model.inertials.get(name)
    if inertial is not None:
        ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia
        body += (
            f'    <inertial><origin xyz="{_vec(inertial.com)}" rpy="0 0 0"/>'
            f'<mass value="{inertial.mass!r}"/>'
            f'<inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" '
            f'iyz="{iyz!r}" izz="{izz!r}"/></inertial>\n'
        )
    for shape in model.geometry.get(name, ()):
        body += _shape_xml(shape, capsules)
    return f"  <link name={quoteattr(name)}>\n{body}  </link>\n"


@cache
def urdf_string(model: RobotModel, *, sole_links: bool = False, capsules: str = "composed") -> str:
    """The robot as URDF text (root link ``model.root_link``); ``capsules`` one of
    :data:`CAPSULE_MODES` (module docstring).

    ``sole_links`` adds ``LSole``/``RSole`` links on fixed joints, for tools that want the
    sole frames in the file. They carry a token inertial (1 mg): PyBullet and DART give a link
    without one 1 kg. The engines here load the file without them and compute the soles from
    the ankle frames instead.
    """
    if capsules not in CAPSULE_MODES:
        raise ValueError(f"capsules must be one of {CAPSULE_MODES}, got {capsules!r}")
    parts = [f'<?xml version="1.0"?>\n<robot name="{model.robot_name}">\n',
             _link_xml(model, model.root_link, capsules)]  # fmt: skip
    for j in model.joints:
        parts.append(_link_xml(model, j.child, capsules))
        mimic = (
            f'    <mimic joint="{model.mimic[j.name]}" multiplier="1" offset="0"/>\n'
            if (j.name in model.mimic)
            else ""
        )
        parts.append(
            f'  <joint name="{j.name}" type="revolute">\n'
            f'    <parent link="{j.parent}"/><child link="{j.child}"/>\n'
            f'    <origin xyz="{_vec(j.origin)}" rpy="0 0 0"/><axis xyz="{_vec(j.axis)}"/>\n'
            f'    <limit lower="{j.lower!r}" upper="{j.upper!r}" velocity="{j.velocity!r}" '
            f'effort="{j.effort!r}"/>\n{mimic}  </joint>\n'
        )
    for f in model.fixed_frames if sole_links else ():
        parts.append(
            f'  <link name="{f.name}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<mass value="{SOLE_LINK_MASS!r}"/><inertia ixx="1e-12" ixy="0" ixz="0" '
            'iyy="1e-12" iyz="0" izz="1e-12"/></inertial></link>\n'
        )
        parts.append(
            f'  <joint name="{f.name}_fixed" type="fixed">\n'
            f'    <parent link="{f.parent}"/><child link="{f.name}"/>\n'
            f'    <origin xyz="{_vec(f.origin)}" rpy="0 0 0"/>\n  </joint>\n'
        )
    parts.append("</robot>\n")
    return "".join(parts)


@contextmanager
def urdf_file(model: RobotModel, capsules: str = "native") -> Iterator[Path]:
    """A generated URDF file for an engine that loads from disk, removed (with its temporary
    folder) when the block ends: engines read it while loading, and a process that builds
    many engines must not leave a ``dancebench-<robot>-*`` folder in the temp folder for each.
    ``capsules`` as in :func:`urdf_string`."""
    directory = Path(tempfile.mkdtemp(prefix=f"dancebench-{model.name}-"))
    try:
        yield write_text(directory / f"{model.name}.urdf", urdf_string(model, capsules=capsules))
    finally:
        shutil.rmtree(directory, ignore_errors=True)
