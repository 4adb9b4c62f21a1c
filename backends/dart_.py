"""DART backend (dartpy). The only module that imports ``dartpy``.

Self-collision uses DART's FCL detector with FCL's own primitives (DART's native and Bullet
detectors miss some cylinder pairs), one collision group per link of the shared pair list.

The replay reads each step's floor contacts as DART's own list (``getContacts``) in one
inlined loop over the tick's steps and converts them once a tick. The harness's cost beside
the servo loop both loops share, per step (best of 6 in the loop, on the 2-core machine):
copying the contacts out ~9 us, their points and forces ~10-13 us (each crosses the bindings
one Eigen vector at a time, ~0.5 us, ~7 contacts), merging a tick's points by place
(``merged_contacts``: the parts are not asked of DART) ~6-9 us, the pose ~4 us: together
about 10-12 % of DART's 250-290 us step. dartpy exposes no per-body contact wrench (a body's
constraint impulse can be set, not read) and no bulk contact readout.
"""

from __future__ import annotations

import time
from itertools import combinations

import dartpy as dart
import numpy as np

from dancebench.common.errors import EngineError
from dancebench.robots.pairs import collision_pairs
from dancebench.robots.urdf import urdf_file

from .base import Backend, Sample, State, merged_contacts
from .fairness import DIVERGENCE_SPEED, FRICTION, GRAVITY, SERVO_TIME_CONSTANT


def _floor():
    """A 10 m x 10 m x 0.1 m box welded to the world with its top face at z = 0 (DART's URDF
    parser has no ground)."""
    floor = dart.dynamics.Skeleton("floor")
    joint, body = floor.createWeldJointAndBodyNodePair()
    node = body.createShapeNode(dart.dynamics.BoxShape([10.0, 10.0, 0.1]))
    node.createCollisionAspect()
    node.createDynamicsAspect().setFrictionCoeff(FRICTION)
    offset = dart.math.Isometry3()
    offset.set_translation([0.0, 0.0, -0.05])
    joint.setTransformFromParentBodyNode(offset)
    return floor


class DartBackend(Backend):
    name = "dart"
    extra = "dart"
    engine_key = "dart"
    #: ``lcp_solver``: DART's boxed-LCP contact solver, Dantzig (the protocol) or its other
    #: one, projected Gauss-Seidel.
    OPTIONS = {"lcp_solver": ("dantzig", "pgs")}

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._build()
        self._check_settings()
        self.reset()

    def _build(self) -> None:
        """A new world with the robot and the floor. DART's World.reset() keeps solver and
        collision caches, so a reset world does not repeat a run exactly: reset builds anew
        once the world has stepped."""
        self._stepped = False
        self._world = dart.simulation.World()
        self._world.setTimeStep(self.timestep)
        if self.options.get("lcp_solver") == "pgs":
            # dartpy cannot construct LCP solvers: the world's two swap places, PGS first
            # and Dantzig its fallback.
            solver = self._world.getConstraintSolver()
            dantzig, pgs = solver.getBoxedLcpSolver(), solver.getSecondaryBoxedLcpSolver()
            solver.setSecondaryBoxedLcpSolver(None)
            solver.setBoxedLcpSolver(pgs)
            solver.setSecondaryBoxedLcpSolver(dantzig)
        # DART's URDF parser has no capsule, and its FCL detector no CapsuleShape: each
        # capsule comes as the same solid, a cylinder and two end spheres.
        robot, names = self.robot, self.joint_names
        with urdf_file(robot, "composed") as urdf:
            self._robot = dart.utils.DartLoader().parseSkeleton(str(urdf))
        if self._robot is None:
            raise RuntimeError(f"DART could not parse the generated {robot.title} URDF")
        self._world.addSkeleton(self._robot)
        # DART's loader starts a joint whose range excludes 0 at mid-range (the elbow rolls);
        # every backend starts at the zero pose.
        self._robot.setPositions(np.zeros(self._robot.getNumDofs()))
        self._dof = {name: self._robot.getDof(name) for name in names}
        self._torso = self._robot.getBodyNode(robot.root_link)
        self._frame_body = {j.name: self._robot.getBodyNode(j.child) for j in robot.joints}
        self._detector = dart.collision.FCLCollisionDetector()
        self._detector.setPrimitiveShapeType(
            dart.collision.FCLCollisionDetector.PrimitiveShape.PRIMITIVE
        )
        # One group of every link with geometry, and a filter that lets only the shared pairs
        # through: a single collide() call per query.
        self._group = self._detector.createCollisionGroup()
        checked = {frozenset(pair) for pair in collision_pairs(robot)}
        self._filter = dart.collision.BodyNodeCollisionFilter()
        for link in robot.geometry:
            self._group.addShapeFramesOf(self._robot.getBodyNode(link))
        for a, b in combinations(sorted(robot.geometry), 2):
            if frozenset((a, b)) not in checked:
                self._filter.addBodyNodePairToBlackList(
                    self._robot.getBodyNode(a), self._robot.getBodyNode(b)
                )
        self._option = dart.collision.CollisionOption()
        self._option.collisionFilter = self._filter
        self._pair_order = {pair: k for k, pair in enumerate(collision_pairs(robot))}
        self._world.setGravity([0.0, 0.0, -GRAVITY])
        self._world.addSkeleton(_floor())
        self._dof_index = np.array([self._dof[n].getIndexInSkeleton() for n in names])
        servoed = [n for n in names if n not in robot.mimic]
        self._servo_index = np.array([self._dof[n].getIndexInSkeleton() for n in servoed])
        self._servo_target = np.array([names.index(n) for n in servoed])
        for name in names:
            joint = self._robot.getJoint(name)
            joint.setLimitEnforcement(True)  # DART ignores position limits unless asked
            # ...and then caps the servo's velocity at the joint's velocity limit, which no
            # other engine does: velocity limits are measured, not enforced (fairness.py).
            joint.setVelocityLowerLimit(0, -10 * DIVERGENCE_SPEED)
            joint.setVelocityUpperLimit(0, 10 * DIVERGENCE_SPEED)
            if name not in robot.mimic:
                joint.setActuatorType(dart.dynamics.ActuatorType.SERVO)
                effort = self._limits[name][3]
                joint.setForceLowerLimit(0, -effort)
                joint.setForceUpperLimit(0, effort)
        for k in range(self._robot.getNumBodyNodes()):
            for node in self._robot.getBodyNode(k).getShapeNodes():
                dynamics = node.getDynamicsAspect()
                if dynamics is not None:
                    dynamics.setFrictionCoeff(FRICTION)
        self._targets = np.zeros(len(names))
        self._robot_name = self._robot.getName()
        self._commands = np.zeros(self._robot.getNumDofs())

    @staticmethod
    def engine_version() -> str:
        from importlib.metadata import version

        return version("dartpy")

    def _set_joint_positions(self, q: dict[str, float]) -> None:
        # The mimic joint is set too: DART enforces mimic only when it steps.
        for name, value in q.items():
            self._dof[name].setPosition(value)
            self._dof[name].setVelocity(0.0)

    def _set_joint_velocities(self, dq: dict[str, float]) -> None:
        for name, value in dq.items():
            self._dof[name].setVelocity(value)

    def _set_base_pose(self, position: np.ndarray, rotation: np.ndarray) -> None:
        transform = dart.math.Isometry3()
        transform.set_rotation(rotation)
        transform.set_translation(position)
        positions = self._robot.getPositions()
        # FreeJoint coordinates: rotation vector, then translation (the torso is the root).
        positions[:6] = dart.dynamics.FreeJoint.convertToPositions(transform)
        velocities = self._robot.getVelocities()
        velocities[:6] = 0.0
        self._robot.setPositions(positions)
        self._robot.setVelocities(velocities)

    def _frame_positions(self) -> dict[str, np.ndarray]:
        out = {
            name: np.asarray(body.getTransform(self._torso).translation())
            for name, body in self._frame_body.items()
        }
        # the soles: fixed offsets from the foot (ankle-roll) link frames
        for f in self.robot.fixed_frames:
            ankle = self._robot.getBodyNode(f.parent).getTransform(self._torso)
            out[f.name] = np.asarray(ankle.rotation()) @ np.asarray(f.origin) + np.asarray(
                ankle.translation()
            )
        return out

    def self_collisions(self) -> list[tuple[str, str, float]]:
        self._check_open()
        result = dart.collision.CollisionResult()
        deepest: dict[tuple[str, str], float] = {}
        # The filter passes a skeleton's own pairs only while its self-collision check is on;
        # it is on just for this query, so the simulation never collides the robot with itself.
        self._robot.enableSelfCollisionCheck()
        try:
            hit = self._group.collide(self._option, result)
        finally:
            self._robot.disableSelfCollisionCheck()
        if hit:
            for contact in result.getContacts():
                names = sorted((
                    contact.collisionObject1.getShapeFrame().getBodyNodePtr().getName(),
                    contact.collisionObject2.getShapeFrame().getBodyNodePtr().getName(),
                ))  # fmt: skip
                pair = (names[0], names[1])
                if contact.penetrationDepth > 0.0 and pair in self._pair_order:
                    deepest[pair] = max(deepest.get(pair, 0.0), float(contact.penetrationDepth))
        return sorted(((a, b, d) for (a, b), d in deepest.items()),
                      key=lambda hit: self._pair_order[hit[:2]])  # fmt: skip

    # -- dynamic mode -----------------------------------------------------------------------
    def _reset(self, q: np.ndarray, base_position: np.ndarray) -> None:
        if self._stepped:
            self._close()
            self._build()
        positions = np.zeros(self._robot.getNumDofs())
        positions[3:6] = base_position  # FreeJoint: rotation vector, then translation
        positions[self._dof_index] = q
        self._robot.setPositions(positions)
        self._robot.setVelocities(np.zeros(self._robot.getNumDofs()))

    def _set_targets(self, q: np.ndarray) -> None:
        self._targets = q[self._servo_target]

    def _step(self, n: int) -> None:
        # World.step() clears the commands, and a velocity servo needs the current angle: the
        # servo command (qdot_des = (target - q) / tau) is recomputed before every step.
        robot, world, index, goal = self._robot, self._world, self._servo_index, self._targets
        commands = self._commands  # free base and mimic joint: never commanded
        self._stepped = True
        for _ in range(n):
            commands[index] = (goal - robot.getPositions()[index]) / SERVO_TIME_CONSTANT
            robot.setCommands(commands)
            world.step()

    def _tick_steps(self, targets, rows, n):
        # Backend._tick_steps with its per-step calls inlined (_set_targets, _timed_steps,
        # _guarded_step, _step of one step, _step_contacts): the same servo command as _step
        # from the same numbers, the same time and errors, the same contacts, merged as
        # mean_contacts merges them, with a few Python calls less per step (the harness's
        # cost beside DART's step is per-step Python and the bindings: ~40 us a step).
        goals = (rows if rows is not None else targets[None])[:, self._servo_target]
        robot, world, index = self._robot, self._world, self._servo_index
        commands, timestep, clock = self._commands, self.timestep, time.perf_counter
        self._stepped = True
        seconds, contacts = 0.0, []
        for i in range(n):
            goal = goals[i if rows is not None else 0]
            begin = clock()
            try:
                commands[index] = (goal - robot.getPositions()[index]) / SERVO_TIME_CONSTANT
                robot.setCommands(commands)
                world.step()
            except Exception as error:
                raise EngineError(
                    f"{self.name}: engine step failed at t={self._time:.3f} s: {error}"
                ) from error
            seconds += clock() - begin
            self._time += timestep
            # DART's own copies (the next step does not overwrite them), one list a tick
            contacts += world.getLastCollisionResult().getContacts()
        self._targets = goals[-1]
        return seconds, merged_contacts(*self._contact_arrays(contacts), n)

    def _pose(self):
        robot = self._robot
        transform = self._torso.getWorldTransform()
        rotation = transform.quaternion()
        return (
            robot.getPositions()[self._dof_index],
            robot.getVelocities()[self._dof_index],
            np.asarray(transform.translation()),
            np.array([rotation.w(), rotation.x(), rotation.y(), rotation.z()]),
        )

    def _sample(self) -> Sample:
        return Sample(*self._pose(), *self._floor_contacts())

    def _floor_contacts(self):
        return self._contact_arrays(self._step_contacts())

    def _step_contacts(self):
        # DART's own copies of the step's contacts (the next step does not overwrite them)
        return self._world.getLastCollisionResult().getContacts()

    def _contact_arrays(self, contacts):
        # Asking DART which body each contact is on costs ~6 us a contact through the
        # bindings, so the parts are left to the replay, which assigns contacts to the feet
        # from the reached pose after the run. Every contact in this world is robot-floor
        # (self-collision is off).
        # One concatenate of each kind of vector: cheaper than np.array stacking them or
        # indexing each force in Python (~25 % of this function's time).
        if not contacts:
            return np.zeros((0, 3)), np.zeros(0), None
        return (
            np.concatenate([c.point for c in contacts]).reshape(-1, 3),
            np.abs(np.concatenate([c.force for c in contacts])[2::3]),
            None,
        )

    def _robot_link(self, contact) -> str | None:
        """The robot link of a robot-floor contact, None for any other contact."""
        first = contact.collisionObject1.getShapeFrame().getBodyNodePtr()
        second = contact.collisionObject2.getShapeFrame().getBodyNodePtr()
        first_is_robot = first.getSkeleton().getName() == self._robot_name
        second_is_robot = second.getSkeleton().getName() == self._robot_name
        if first_is_robot == second_is_robot:
            return None
        return (first if first_is_robot else second).getName()

    def _joint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            self._robot.getPositions()[self._dof_index],
            self._robot.getVelocities()[self._dof_index],
        )

    def _state(self) -> State:
        transform = self._torso.getWorldTransform()
        links, points, forces = [], [], []
        for contact in self._world.getLastCollisionResult().getContacts():
            link = self._robot_link(contact)
            if link is None:
                continue
            links.append(link)
            points.append(np.asarray(contact.point))
            forces.append(abs(float(np.asarray(contact.force)[2])))
        q, dq = self._joint_arrays()
        return State(
            time=self._time,
            q=q,
            dq=dq,
            base_position=np.asarray(transform.translation()),
            base_rotation=np.asarray(transform.rotation()),
            com=np.asarray(self._robot.getCOM()),
            contact_links=tuple(links),
            contact_points=np.array(points).reshape(-1, 3),
            contact_forces=np.array(forces),
        )

    def _engine_settings(self) -> dict:
        solver = self._world.getConstraintSolver()
        secondary = solver.getSecondaryBoxedLcpSolver()
        return {
            "timestep_s": float(self._world.getTimeStep()),
            "gravity_m_s2": -float(np.asarray(self._world.getGravity())[2]),
            "lcp_solver": solver.getBoxedLcpSolver().getType(),
            "secondary_lcp_solver": None if secondary is None else secondary.getType(),
            "integrator": "semi-implicit Euler",
            "collision_detector": type(
                self._world.getConstraintSolver().getCollisionDetector()
            ).__name__,
            "servo_realisation": "SERVO actuators commanded qdot_des = (target - q) / tau "
            "before every step, force limits = effort limit; RHipYawPitch by mimic",
            "contact": f"rigid, primitives on a box floor, friction {FRICTION}",
        }

    def total_mass(self) -> float:
        self._check_open()
        return float(self._robot.getMass())

    def _close(self) -> None:
        self._group = self._filter = self._option = None
        self._world.removeAllSkeletons()
        self._world = self._robot = None
