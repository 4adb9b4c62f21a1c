"""MuJoCo backend. The only module that imports ``mujoco``.

The model is built with ``MjSpec`` straight from :mod:`dancebench.robots.nao.description` rather
than through MuJoCo's URDF importer, which welds the root to the world, fuses fixed links (the
torso's mass vanishes into the world body) and has no mimic joints. Building it here keeps
every body, gives a free joint, and turns the shared hip motor into a joint equality.

The replay's dynamic ticks run in C: ``mujoco.rollout`` steps up to 20 ticks in one call
with every step's interpolated controls, and per-body contact sensors against the floor copy
each step's contacts out (found, force in the contact frame, position: what ``d.contact``
and ``mj_contactForce`` give), reduced per tick by one batched matrix product to each part's
summed normal force and force-weighted position (``fairness.CONTACTS``). The state is the
step loop's bit for bit. Measured on the 2-core machine: mj_step about 19.5 us, 20.8 us with
the sensors; the Python step loop 21.5 us a step (2 us of it the loop's own), the old
per-step readout of ``d.contact`` 10.7 us and the warning check 1.3 us on top; now about
2.6 us a step of Python is left per tick, most of it the replay's recording.
"""

from __future__ import annotations

import logging
import math
import time

import mujoco
import mujoco.rollout
import numpy as np

from dancebench.common.errors import SimulationDiverged
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.pairs import collision_pairs

from .base import Backend, Sample, State, merged_contacts
from .fairness import (
    DIVERGENCE_SPEED,
    ENGINE_SETTINGS,
    FRICTION,
    GRAVITY,
    SERVO_TIME_CONSTANT,
    mujoco_servo_damping,
)

_log = logging.getLogger("dancebench.mujoco")
if mujoco.get_mju_user_warning() is None:
    # MuJoCo's default handler prints to stderr and appends to MUJOCO_LOG.TXT in the working
    # directory; divergence is raised as SimulationDiverged anyway, so log instead.
    mujoco.set_mju_user_warning(lambda message: _log.warning("%s", message))

# Robot geoms touch the floor but not each other: self-collision is measured on the shared
# pair list, not simulated (the fairness protocol). (contype & conaffinity) decides contact.
_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1
_FLOOR_CONTYPE, _FLOOR_CONAFFINITY = 1, 2
# a capsule or cylinder along x or y: MuJoCo's lie along z (x: +90 deg about y, y: -90 about x)
_AXIS_QUAT = {"x": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
              "y": (math.cos(math.pi / 4), -math.sin(math.pi / 4), 0.0, 0.0)}  # fmt: skip


_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}


def build_spec(
    timestep: float = 1e-3,
    *,
    robot: RobotModel = NAO,
    cone: str = "pyramidal",
    impratio: float = 1.0,
    noslip_iterations: int = 0,
    integrator: str = "discrete",
) -> mujoco.MjSpec:
    """The robot (NAO by default) on a floor plane as an ``MjSpec`` (free-floating root link,
    one site per frame).

    Every solver setting of the protocol (``fairness.ENGINE_SETTINGS["mujoco"]``) is set
    here explicitly; ``cone``, ``impratio`` and ``noslip_iterations`` are MuJoCo's documented
    alternatives for contact friction, ``integrator`` its other integrator for stiff
    actuators (``dancebench sensitivity``)."""
    protocol = ENGINE_SETTINGS["mujoco"]
    spec = mujoco.MjSpec()
    spec.modelname = robot.robot_name
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.compiler.degree = False  # ranges are radians (MJCF's default unit is degrees)
    spec.option.timestep = timestep
    spec.option.integrator = _INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = protocol["iterations"]
    spec.option.tolerance = protocol["tolerance"]
    spec.option.cone = _CONES[cone]
    spec.option.impratio = impratio
    spec.option.noslip_iterations = noslip_iterations
    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1]
    )
    floor.contype, floor.conaffinity = _FLOOR_CONTYPE, _FLOOR_CONAFFINITY
    floor.friction = [FRICTION, 0.005, 0.0001]  # sliding as the protocol; MuJoCo's defaults

    root = robot.root_link
    bodies = {root: spec.worldbody.add_body(name=root, pos=[0, 0, 0.4])}
    bodies[root].add_freejoint(name="root")
    for j in robot.joints:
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
        inertial = robot.inertials[name]
        ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia
        body.explicitinertial = True
        body.mass = inertial.mass
        body.ipos = list(inertial.com)
        body.fullinertia = [ixx, iyy, izz, ixy, ixz, iyz]  # MuJoCo's order
        for k, shape in enumerate(robot.geometry.get(name, ())):
            geom = body.add_geom(name=f"{name}_{k}", pos=list(shape.center))
            if shape.kind == "box":
                geom.type, geom.size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in shape.size]
            elif shape.kind in ("cylinder", "capsule"):
                geom.type = (mujoco.mjtGeom.mjGEOM_CYLINDER if shape.kind == "cylinder"
                             else mujoco.mjtGeom.mjGEOM_CAPSULE)  # fmt: skip
                geom.size = [shape.size[0], shape.size[1] / 2, 0]
                if shape.axis in _AXIS_QUAT:
                    geom.quat = list(_AXIS_QUAT[shape.axis])
            else:
                geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.size[0], 0, 0]
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY
            geom.friction = [FRICTION, 0.005, 0.0001]
    for f in robot.fixed_frames:
        bodies[f.parent].add_site(name=f.name, pos=list(f.origin))
    for j in robot.joints:
        if j.name in robot.mimic:  # the follower of the shared motor is driven by the equality
            continue
        actuator = spec.add_actuator(
            name=j.name,
            target=j.name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            forcerange=[-j.effort, j.effort],
        )
        kv = mujoco_servo_damping(j.name, robot)
        actuator.set_to_position(kp=kv / SERVO_TIME_CONSTANT, kv=kv)
    for follower, leader in robot.mimic.items():
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=follower,
            name2=leader,
            data=[0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * 7,  # polycoef: q1 = q2
            # The default time constant (20 ms) lets the loaded hip drift apart by 0.05 rad
            # and topples the robot; two time steps is MuJoCo's stiffest stable setting.
            solref=[2 * timestep, 1.0],
        )
    return spec


def _pair_spec(timestep: float, robot: RobotModel) -> mujoco.MjSpec:
    """The robot with no contacts but the shared self-collision pairs (for measuring)."""
    spec = build_spec(timestep, robot=robot)
    for geom in spec.geoms:
        geom.contype = geom.conaffinity = 0
    for a, b in collision_pairs(robot):
        for ka in range(len(robot.geometry[a])):
            for kb in range(len(robot.geometry[b])):
                spec.add_pair(geomname1=f"{a}_{ka}", geomname2=f"{b}_{kb}", margin=0.0)
    return spec


# Contact sensors of the replay's per-step floor readout: per robot body, one slot (found,
# force in the contact frame, position) for each contact its geoms can make with a plane, so
# none is left out (MuJoCo's plane collisions: a box's bottom 4 corners at most, a cylinder
# 4, a capsule 2, a sphere 1).
_CONTACT_SLOTS = {"box": 4, "cylinder": 4, "capsule": 2, "sphere": 1}
_SLOT = 7  # found (1), force (3: normal first), pos (3)
_BLOCK = 20  # replay ticks in one rollout (the replay stops at most that much after a fall)
_SLOT_DATA = sum(1 << int(f) for f in (mujoco.mjtConDataField.mjCONDATA_FOUND,
                                       mujoco.mjtConDataField.mjCONDATA_FORCE,
                                       mujoco.mjtConDataField.mjCONDATA_POS))  # fmt: skip


def _add_floor_sensors(spec: mujoco.MjSpec, robot: RobotModel) -> list[tuple[str, int]]:
    """One contact sensor per robot body with geometry against the floor (every contact
    in the model is one of these): MuJoCo then copies each step's floor contacts out in C,
    the same numbers as ``d.contact`` and ``mj_contactForce``. Returns (body, slots) in
    sensor order."""
    bodies = []
    for link, shapes in robot.geometry.items():
        slots = sum(_CONTACT_SLOTS[shape.kind] for shape in shapes)
        spec.add_sensor(name=f"floor_{link}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_BODY, objname=link,
                        reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="floor",
                        intprm=[_SLOT_DATA, 0, slots])  # reduce 0: every contact, in order
        bodies.append((link, slots))
    return bodies


def mjcf_string(robot: RobotModel = NAO) -> str:
    """The MuJoCo model as MJCF XML text (for ``dancebench export-robot --format mjcf``)."""
    spec = build_spec(robot=robot)
    spec.compile()
    return spec.to_xml()


class MuJoCoBackend(Backend):
    name = "mujoco"
    extra = "mujoco"
    engine_key = "mujoco"
    OPTIONS = {"cone": tuple(_CONES), "impratio": float, "noslip_iterations": int,
               "integrator": tuple(_INTEGRATORS)}  # fmt: skip

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        robot, names = self.robot, self.joint_names
        spec = build_spec(self.timestep, robot=robot, **self.options)
        sensors = _add_floor_sensors(spec, robot)
        self._model = spec.compile()
        self._check_settings()
        self._data = mujoco.MjData(self._model)
        m = self._model
        self._qpos = {n: m.jnt_qposadr[m.joint(n).id] for n in names}
        self._dof = {n: m.jnt_dofadr[m.joint(n).id] for n in names}
        self._site = {n: m.site(n).id for n in robot.frame_names}
        self._torso = m.body(robot.root_link).id
        geoms = {link: [m.geom(f"{link}_{k}").id for k in range(len(s))]
                 for link, s in robot.geometry.items()}  # fmt: skip
        self._pair_model = _pair_spec(self.timestep, robot).compile()
        self._pair_data = mujoco.MjData(self._pair_model)
        pm = self._pair_model
        self._pair_of = {}
        for a, b in collision_pairs(robot):
            for ga in geoms[a]:
                for gb in geoms[b]:
                    key = (pm.geom(m.geom(ga).name).id, pm.geom(m.geom(gb).name).id)
                    self._pair_of[key] = self._pair_of[key[::-1]] = (a, b)
        self._qpos_index = np.array([self._qpos[n] for n in names])
        self._dof_index = np.array([self._dof[n] for n in names])
        actuated = [n for n in names if n not in robot.mimic]
        self._ctrl_index = np.array([m.actuator(n).id for n in actuated])
        self._target_index = np.array([names.index(n) for n in actuated])
        self._geom_link = np.array([m.body(int(b)).name for b in m.geom_bodyid], dtype=object)
        self._floor = m.geom("floor").id
        self._force = np.zeros(6)
        self._pyramidal = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
        self._four_edge_contacts = self._pyramidal and bool((m.geom_condim == 3).all())
        # geom id -> 0 left foot, 1 right foot, 2 anything else
        self._geom_part = np.array(
            [robot.feet.index(n) if n in robot.feet else 2 for n in self._geom_link]
        )
        # every slot is 7 numbers and the sensors are the model's only ones: a step's
        # sensordata is (slots, 7) as it is
        assert m.nsensordata == _SLOT * sum(n for _, n in sensors)
        # each slot's part: 0 left foot, 1 right foot, 2 other
        part = np.repeat([robot.feet.index(b) if b in robot.feet else 2 for b, _ in sensors],
                         [n for _, n in sensors])  # fmt: skip
        self._slot_member = (part == np.arange(3)[:, None]).astype(float)  # (parts, slots)
        self._slot_part = part
        self._members: dict[int, np.ndarray] = {}  # n -> the same over n steps' slots
        self._part_arrays: dict[tuple, np.ndarray] = {}
        # columns of a full state (time, qpos, qvel, ...) read per tick
        qpos = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        self._state_q, self._state_dq = qpos + self._qpos_index, qpos + m.nq + self._dof_index
        self._state_base = slice(qpos, qpos + 7)  # the free joint: the torso pose
        self._state_qvel = slice(qpos + m.nq, qpos + m.nq + m.nv)
        self._state0 = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        self._warmstart0 = np.zeros(m.nv)
        self._rollout = mujoco.rollout.Rollout(nthread=0)  # on this thread
        self._warnings = self._data.warning.number  # a view: MuJoCo's warning counts
        self._control = np.empty(m.nu, dtype=int)  # actuator k servos joint_names[_control[k]]
        self._control[self._ctrl_index] = self._target_index
        # A subclass that changes _step (the tests' injected faults) keeps the step loop.
        self._roll_ticks = type(self)._step is MuJoCoBackend._step
        self.reset()

    @staticmethod
    def engine_version() -> str:
        return mujoco.__version__

    def _set_joint_positions(self, q: dict[str, float]) -> None:
        for name, value in q.items():
            self._data.qpos[self._qpos[name]] = value
        self._data.qvel[:] = 0.0
        mujoco.mj_kinematics(self._model, self._data)

    def _set_joint_velocities(self, dq: dict[str, float]) -> None:
        for name, value in dq.items():
            self._data.qvel[self._dof[name]] = value

    def _set_base_pose(self, position: np.ndarray, rotation: np.ndarray) -> None:
        d = self._data
        d.qpos[0:3] = position
        mujoco.mju_mat2Quat(d.qpos[3:7], rotation.ravel())  # (w, x, y, z)
        d.qvel[0:6] = 0.0
        mujoco.mj_kinematics(self._model, d)

    def _frame_positions(self) -> dict[str, np.ndarray]:
        d = self._data
        rotation = d.xmat[self._torso].reshape(3, 3)
        origin = d.xpos[self._torso]
        return {n: rotation.T @ (d.site_xpos[i] - origin) for n, i in self._site.items()}

    def self_collisions(self) -> list[tuple[str, str, float]]:
        self._check_open()
        # A second model of the same robot whose only collisions are the shared pairs (as
        # explicit MuJoCo contact pairs), so one mj_collision call finds every penetration
        # with MuJoCo's exact primitive distances; the simulated model never sees them.
        m, d = self._pair_model, self._pair_data
        d.qpos[:] = self._data.qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        deepest: dict[tuple[str, str], float] = {}
        for geom1, geom2, distance in zip(d.contact.geom1, d.contact.geom2, d.contact.dist,
                                          strict=True):  # fmt: skip
            if distance < 0.0:
                pair = self._pair_of[(int(geom1), int(geom2))]
                deepest[pair] = max(deepest.get(pair, 0.0), -float(distance))
        return [(a, b, deepest[(a, b)]) for a, b in collision_pairs(self.robot)
                if (a, b) in deepest]  # fmt: skip

    # -- dynamic mode -----------------------------------------------------------------------
    def _reset(self, q: np.ndarray, base_position: np.ndarray) -> None:
        d = self._data
        mujoco.mj_resetData(self._model, d)
        d.qpos[0:3] = base_position
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qpos_index] = q
        mujoco.mj_forward(self._model, d)

    def _set_targets(self, q: np.ndarray) -> None:
        self._data.ctrl[self._ctrl_index] = q[self._target_index]

    def _step(self, n: int) -> None:
        warning = self._data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        before = warning.number
        mujoco.mj_step(self._model, self._data, nstep=n)
        if warning.number != before:
            # MuJoCo met a non-finite acceleration and silently reset the state to the
            # model's reference pose: that is a diverged simulation, not a result.
            raise SimulationDiverged(
                f"{self.name}: non-finite acceleration, MuJoCo reset the simulation (t="
                f"{self._time:.3f} s)"
            )

    def _joint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        d = self._data
        return d.qpos[self._qpos_index].copy(), d.qvel[self._dof_index].copy()

    def _state(self) -> State:
        m, d = self._model, self._data
        # After mj_step the position-dependent quantities belong to the step's start:
        # recompute them for the current qpos.
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        contacts = d.contact
        geoms = contacts.geom
        on_floor = (geoms == self._floor).any(axis=1)
        robot_geoms = np.where(geoms[:, 0] == self._floor, geoms[:, 1], geoms[:, 0])[on_floor]
        forces = self._normal_forces(contacts)[on_floor]
        links = tuple(self._geom_link[robot_geoms])
        points = contacts.pos[on_floor]
        q, dq = self._joint_arrays()
        return State(
            time=self._time,
            q=q,
            dq=dq,
            base_position=d.xpos[self._torso].copy(),
            base_rotation=d.xmat[self._torso].reshape(3, 3).copy(),
            com=d.subtree_com[self._torso].copy(),
            contact_links=links,
            contact_points=np.array(points).reshape(-1, 3),
            contact_forces=np.maximum(forces, 0.0),
        )

    def _raw_joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._data.qpos, self._data.qvel  # views: free base included, no copies

    def _tick_speeds(self, sample: Sample) -> np.ndarray:
        return self._data.qvel  # a view: joints and free base

    def _pose(self):
        # The replay's per-tick readout, in as few numpy calls as possible: MuJoCo steps so
        # fast that a few microseconds here are percent of its speed. The free joint's qpos
        # is the torso pose.
        d = self._data
        qpos = d.qpos
        q, dq, base = qpos[self._qpos_index], d.qvel[self._dof_index], qpos[:7].copy()
        return q, dq, base[:3], base[3:]

    def _sample(self) -> Sample:
        return Sample(*self._pose(), *self._floor_contacts())

    def ticks(self, targets, counts, sync_every=None):
        # Up to _BLOCK ticks of as many steps in one rollout call: with the steps in C, the
        # Python of a tick (a few microseconds per numpy call) is the harness's cost, and most
        # of it is per call, not per tick. Same steps and samples as tick by tick.
        if not self._roll_ticks:
            yield from super().ticks(targets, counts, sync_every)
            return
        k = 0
        while k < len(counts):
            n, end = counts[k], k + 1
            last = min(len(counts), k + _BLOCK)
            if sync_every:  # the engine is where the caller expects it at a sync point
                last = min(last, (k // sync_every + 1) * sync_every)
            while end < last and counts[end] == n:
                end += 1
            if k == 0 or n <= 1:  # tick 0 (no start) and ticks of one step: one by one
                yield self.tick(targets[k], n, targets[k - 1] if k else None)
                k += 1
                continue
            yield from self._rolled_ticks(targets[k - 1 : end - 1], targets[k:end], n)
            k = end

    def _rolled_ticks(self, starts, ends, n):
        """Ticks from ``starts`` to ``ends`` (b, 26) of ``n`` steps each, in one rollout."""
        fractions = (np.arange(1, n + 1) / n)[:, None]  # as Backend.tick's, tick by tick
        rows = starts[:, None, :] + fractions * (ends - starts)[:, None, :]
        rolled = self._roll(rows.reshape(-1, rows.shape[-1]), states=True)
        if rolled is None:  # MuJoCo warned: these ticks one by one, as the step loop does
            for start, end in zip(starts, ends, strict=True):
                yield self.tick(end, n, start)
            return
        seconds, sensordata, states = rolled
        ends_at = states[n - 1 :: n]  # each tick's last step
        q = ends_at[:, self._state_q]
        dq = ends_at[:, self._state_dq]
        base = ends_at[:, self._state_base]
        speeds = ends_at[:, self._state_qvel]
        fine = (np.abs(speeds).max(axis=1) <= DIVERGENCE_SPEED).tolist()  # NaN: not fine
        slots = sensordata.reshape(len(ends), -1, _SLOT)
        sums, negative = self._contact_sums(slots, n)
        t, dt = self._time, self.timestep
        for i in range(len(ends)):
            for _ in range(n):  # as many additions as the step loop makes
                t += dt
            self._time = t
            if not fine[i]:  # the tick's divergence check, on its own state
                mujoco.mj_setState(self._model, self._data, states[(i + 1) * n - 1],
                                   mujoco.mjtState.mjSTATE_FULLPHYSICS)  # fmt: skip
                self._check_speed(speeds[i])
            contacts = self._tick_contacts(sums[i], negative[i], slots[i], n)
            yield Sample(q[i], dq[i], base[i, :3], base[i, 3:], *contacts), seconds / len(ends)

    def _tick_steps(self, targets, rows, n):
        # MuJoCo's rollout steps the tick in C, one call, with each step's controls and its
        # floor sensors copied out (Python per step costs a share of a 20 us step). The
        # steps are mj_step's own from the same full state and warm start: the same numbers
        # as the step loop.
        if not self._roll_ticks:
            return super()._tick_steps(targets, rows, n)
        rolled = self._roll(targets[None].repeat(n, axis=0) if rows is None else rows)
        if rolled is None:  # MuJoCo warned: this tick again, step by step
            return super()._tick_steps(targets, rows, n)
        seconds, sensordata, _ = rolled
        t, dt = self._time, self.timestep
        for _ in range(n):  # as many additions as the step loop makes
            t += dt
        self._time = t
        slots = sensordata.reshape(1, -1, _SLOT)
        sums, negative = self._contact_sums(slots, n)
        return seconds, self._tick_contacts(sums[0], negative[0], slots[0], n)

    def _roll(self, rows, states=False):
        """Steps servoing to ``rows`` (steps, 26), one rollout call from the current full
        state and warm start: (wall seconds, sensordata (steps, nsensordata), full states
        (steps, nstate) or None); None, the state restored, if MuJoCo warned (a warning
        stops a rollout where it occurs, the step loop raises on MuJoCo's state reset and
        runs on through the others)."""
        m, d = self._model, self._data
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        control = rows[:, self._control]
        mujoco.mj_getState(m, d, self._state0, full)
        self._warmstart0[:] = d.qacc_warmstart
        sensordata = np.empty((len(rows), m.nsensordata))
        out = np.empty((len(rows), len(self._state0))) if states else None
        begin = time.perf_counter()
        self._rollout.rollout([m], [d], self._state0[None], control, skip_checks=True,
                              nstep=len(rows), initial_warmstart=self._warmstart0[None],
                              state=out, sensordata=sensordata)  # fmt: skip
        seconds = time.perf_counter() - begin
        if self._warnings.any():
            mujoco.mj_setState(m, d, self._state0, full)
            d.qacc_warmstart[:] = self._warmstart0
            # and the counts the step loop's check starts from: MuJoCo's reset on a bad
            # acceleration zeroes them before counting it, so a 1 left here would hide it
            self._warnings[:] = 0
            return None
        return seconds, sensordata, out

    def _contact_sums(self, slots, n):
        """Per tick of the floor sensors' ``slots`` (ticks, n steps x slots, 7: found, force in
        the contact frame, position; all 0 in a slot without a contact): each part's sums of
        found, force and position and of force x position, (ticks, 6, 7) as lists, in one
        matrix product; and whether the tick has a negative force (MuJoCo's are >= 0)."""
        member = self._members.get(n)
        if member is None:  # each part's indicator over n steps' slots
            member = self._members[n] = np.tile(self._slot_member, n)
        forces = slots[:, :, 1]
        weights = np.empty((len(slots), 6, member.shape[1]))
        weights[:, :3] = member
        np.multiply(member, forces[:, None, :], out=weights[:, 3:])
        return np.matmul(weights, slots).tolist(), (forces < 0.0).any(axis=1).tolist()

    def _tick_contacts(self, total, negative, slots, n):
        """:func:`~dancebench.backends.base.mean_contacts` of one tick from its
        :meth:`_contact_sums` ``total`` (and its ``slots``, for the general case)."""
        out, parts = [], []
        for part in range(3):
            found, force = total[part][:2]
            if found > 0.0:
                if force <= 0.0:
                    break  # a part that carried nothing: below
                out.append([x / force for x in total[3 + part][4:]] + [force / n])
                parts.append(part)
        else:
            if not negative:
                out = np.array(out).reshape(-1, 4)
                known = self._part_arrays.get(tuple(parts))
                if known is None:  # read-only: shared by the samples with these parts
                    known = self._part_arrays[tuple(parts)] = np.array(parts, dtype=int)
                    known.setflags(write=False)
                return out[:, :3], out[:, 3], known
        # the general case, as mean_contacts: weights >= 0, and a part on the floor without
        # force has no force-weighted place (0/0) but the plain mean of its points
        filled = slots[:, 0] > 0.0
        return merged_contacts(slots[filled, 4:], slots[filled, 1],
                               np.tile(self._slot_part, n)[filled], n)  # fmt: skip

    def _floor_contacts(self):
        # every floor contact is the robot's (robot-robot is off)
        d = self._data
        n = d.ncon
        if n == 0:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=int)
        contacts = d.contact
        first = contacts.efc_address[0]
        if self._four_edge_contacts and first >= 0 and d.nefc - first == 4 * n:
            # condim 3, pyramidal: 4 edge rows per contact, contiguous, contacts last (a
            # contact MuJoCo excludes has no rows; then the count does not add up).
            forces = d.efc_force[first : first + 4 * n].reshape(n, 4).sum(axis=1)
        else:
            forces = self._normal_forces(contacts)
        geoms = contacts.geom
        parts = self._geom_part[geoms[:, 0] + geoms[:, 1] - self._floor]
        return contacts.pos.copy(), forces, parts

    def _normal_forces(self, contacts) -> np.ndarray:
        """Normal force [N] of every active contact."""
        if not self._pyramidal:
            # An elliptic cone's first constraint row is the normal force (mj_contactForce).
            return self._data.efc_force[contacts.efc_address].copy()
        # A pyramidal cone's normal force is the sum of its 2 (dim - 1) edge forces (what
        # mj_contactForce computes), here for all contacts at once.
        rows = np.where(contacts.dim == 1, 1, 2 * (contacts.dim - 1))
        cumulative = np.concatenate(([0.0], np.cumsum(self._data.efc_force)))
        start = contacts.efc_address
        # An excluded contact (in the margin's gap, exactly touching) has no constraint rows
        # (efc_address -1) and carries no force.
        active = start >= 0
        end = np.where(active, start + rows, 0)
        start = np.where(active, start, 0)
        return cumulative[end] - cumulative[start]

    def _contact_force(self, i: int) -> float:
        mujoco.mj_contactForce(self._model, self._data, i, self._force)
        return float(self._force[0])

    def _engine_settings(self) -> dict:
        o = self._model.opt
        return {
            "timestep_s": float(o.timestep),
            "gravity_m_s2": -float(o.gravity[2]),
            "integrator": mujoco.mjtIntegrator(o.integrator).name,
            "solver": mujoco.mjtSolver(o.solver).name,
            "iterations": int(o.iterations),
            "tolerance": float(o.tolerance),
            "cone": mujoco.mjtCone(o.cone).name,
            "impratio": float(o.impratio),
            "noslip_iterations": int(o.noslip_iterations),
            "servo_realisation": "position actuators, kp = kv / tau, "
            f"kv = {dict(zip(('legs', 'upper body'), self.robot.servo_damping, strict=True))} "
            "N m s/rad by joint, forcerange = effort limit"
            + "".join(f"; {a} by joint equality" for a in self.robot.mimic),
            "contact": f"soft (solref/solimp defaults), primitives on a plane, friction {FRICTION}",
        }

    def total_mass(self) -> float:
        self._check_open()
        return float(self._model.body_mass.sum())

    def _close(self) -> None:
        if getattr(self, "_rollout", None) is not None:
            self._rollout.close()
            self._rollout = None
        self._model = self._data = None
