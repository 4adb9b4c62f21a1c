"""MuJoCo backend. The only module that imports ``mujoco``.

The model is built with ``MjSpec`` straight from :mod:`robots.nao.description` rather than
through MuJoCo's URDF importer, which welds the root to the world, fuses fixed links (the
torso's mass vanishes into the world body) and has no mimic joints. Building it here keeps
every body, gives a free joint, and turns the shared hip motor into a joint equality.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from robots.nao import JOINT_NAMES
from robots.nao.collision_pairs import collision_pairs
from robots.nao.description import FIXED_FRAMES, GEOMETRY, INERTIALS, JOINTS, MIMIC, ROOT_LINK

from .base import Backend

_STANDING_HEIGHT = 0.34  # [m] torso origin over the floor with the soles on it (legs straight)
# Robot geoms touch the floor but not each other: self-collision is measured on the shared
# pair list, not simulated (the fairness protocol). (contype & conaffinity) decides contact.
_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1
_FLOOR_CONTYPE, _FLOOR_CONAFFINITY = 1, 2
_X_AXIS_QUAT = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)  # z -> x


def build_spec(timestep: float = 1e-3) -> mujoco.MjSpec:
    """The NAO on a floor plane as an ``MjSpec`` (free-floating torso, one site per frame)."""
    spec = mujoco.MjSpec()
    spec.modelname = "nao_h25_v5_dancebench"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1]
    )
    floor.contype, floor.conaffinity = _FLOOR_CONTYPE, _FLOOR_CONAFFINITY

    bodies = {ROOT_LINK: spec.worldbody.add_body(name=ROOT_LINK, pos=[0, 0, _STANDING_HEIGHT])}
    bodies[ROOT_LINK].add_freejoint(name="root")
    for j in JOINTS:
        body = bodies[j.parent].add_body(name=j.child, pos=list(j.origin))
        body.add_joint(
            name=j.name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(j.axis),
            range=[j.lower, j.upper],
        )
        body.add_site(name=j.name, pos=[0, 0, 0])
        bodies[j.child] = body
    for name, body in bodies.items():
        inertial = INERTIALS[name]
        ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia
        body.explicitinertial = True
        body.mass = inertial.mass
        body.ipos = list(inertial.com)
        body.fullinertia = [ixx, iyy, izz, ixy, ixz, iyz]  # MuJoCo's order
        for k, shape in enumerate(GEOMETRY.get(name, ())):
            geom = body.add_geom(name=f"{name}_{k}", pos=list(shape.center))
            if shape.kind == "box":
                geom.type, geom.size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in shape.size]
            elif shape.kind == "cylinder":
                geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
                geom.size = [shape.size[0], shape.size[1] / 2, 0]
                if shape.axis == "x":
                    geom.quat = list(_X_AXIS_QUAT)
            else:
                geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.size[0], 0, 0]
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY
    for f in FIXED_FRAMES:
        bodies[f.parent].add_site(name=f.name, pos=list(f.origin))
    for follower, leader in MIMIC.items():
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=follower,
            name2=leader,
            data=[0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * 7,  # polycoef: q1 = q2
        )
    return spec


def mjcf_string() -> str:
    """The MuJoCo model as MJCF XML text (for ``dancebench export-robot --format mjcf``)."""
    spec = build_spec()
    spec.compile()
    return spec.to_xml()


class MuJoCoBackend(Backend):
    name = "mujoco"
    extra = "mujoco"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._model = build_spec(self.timestep).compile()
        self._data = mujoco.MjData(self._model)
        m = self._model
        self._qpos = {n: m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES}
        self._dof = {n: m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES}
        self._site = {n: m.site(n).id for n in (*JOINT_NAMES, *(f.name for f in FIXED_FRAMES))}
        self._torso = m.body(ROOT_LINK).id
        geoms = {
            link: [m.geom(f"{link}_{k}").id for k in range(len(s))] for link, s in GEOMETRY.items()
        }
        self._pairs = [(a, b, geoms[a], geoms[b]) for a, b in collision_pairs()]
        self._fromto = np.zeros(6)
        mujoco.mj_forward(m, self._data)

    @staticmethod
    def engine_version() -> str:
        return mujoco.__version__

    def _set_joint_positions(self, q: dict[str, float]) -> None:
        for name, value in q.items():
            self._data.qpos[self._qpos[name]] = value
        self._data.qvel[:] = 0.0
        mujoco.mj_kinematics(self._model, self._data)

    def joint_positions(self) -> dict[str, float]:
        self._check_open()
        return {n: float(self._data.qpos[a]) for n, a in self._qpos.items()}

    def _frame_positions(self) -> dict[str, np.ndarray]:
        d = self._data
        rotation = d.xmat[self._torso].reshape(3, 3)
        origin = d.xpos[self._torso]
        return {n: rotation.T @ (d.site_xpos[i] - origin) for n, i in self._site.items()}

    def self_collisions(self) -> list[tuple[str, str, float]]:
        self._check_open()
        found = []
        for a, b, geoms_a, geoms_b in self._pairs:
            distance = min(
                mujoco.mj_geomDistance(self._model, self._data, ga, gb, 0.0, self._fromto)
                for ga in geoms_a
                for gb in geoms_b
            )
            if distance < 0.0:
                found.append((a, b, float(-distance)))
        return found

    def total_mass(self) -> float:
        self._check_open()
        return float(self._model.body_mass.sum())

    def _close(self) -> None:
        self._model = self._data = None
