"""PyBullet backend. The only module that imports ``pybullet``.

The replay reads each step's floor contacts with one ``getContactPoints(robot, plane)``
(3-10 us) and makes arrays of a tick's tuples once (with the merge, 100-200 us a tick): about
3 % of PyBullet's 420-750 us step.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from dancebench.common.rotations import matrix_to_quaternion
from dancebench.common.stdio import quiet_stderr, quiet_stdout
from dancebench.robots.model import PYBULLET_SOLVERS
from dancebench.robots.pairs import collision_pairs
from dancebench.robots.urdf import urdf_file

from .base import Backend, Sample, State, merged_contacts
from .fairness import (
    DANTZIG_CFM,
    DIVERGENCE_SPEED,
    ENGINE_SETTINGS,
    FRICTION,
    GRAVITY,
    SERVO_TIME_CONSTANT,
)

with quiet_stderr():  # pybullet prints its build time on import
    import pybullet

class PyBulletBackend(Backend):
    name = "pybullet"
    extra = "pybullet"
    engine_key = "pybullet"
    #: ``solver_iterations``: the sequential-impulse iterations; ``erp``: the contact error
    #: reduction parameter (``contactERP``), PyBullet's documented contact alternatives;
    #: ``solver``: ``si`` or ``dantzig`` (default: the robot's ``pybullet_solver``).
    OPTIONS = {"solver_iterations": int, "erp": float, "solver": PYBULLET_SOLVERS}

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._client = pybullet.connect(pybullet.DIRECT)
        self._p = _Client(self._client)
        protocol = ENGINE_SETTINGS["pybullet"]
        self._p.setPhysicsEngineParameter(
            fixedTimeStep=self.timestep,
            numSolverIterations=self.options.get(
                "solver_iterations", protocol["numSolverIterations"]
            ),
            numSubSteps=protocol["numSubSteps"],
            deterministicOverlappingPairs=1,
        )
        if "erp" in self.options:
            self._p.setPhysicsEngineParameter(contactERP=self.options["erp"])
        self._solver = str(self.options.get("solver", self.robot.pybullet_solver))
        if self._solver == "dantzig":
            # The MLCP solver needs a little regularisation: without it G1's contacts and
            # servos form a singular system and it rocks as under the unconverged iterations.
            with quiet_stdout():  # PyBullet prints the switch on the C stdout
                self._p.setPhysicsEngineParameter(
                    constraintSolverType=pybullet.CONSTRAINT_SOLVER_LCP_DANTZIG,
                    globalCFM=DANTZIG_CFM)  # fmt: skip
        self._plane = self._p.createMultiBody(0, self._p.createCollisionShape(pybullet.GEOM_PLANE))
        # Inertias from the file, not recomputed from the collision primitives. The
        # self-collision flag is needed for getClosestPoints between the robot's own links;
        # the contacts themselves are filtered out below, because self-collision is measured
        # on the shared pair list, not simulated (the fairness protocol).
        robot = self.robot
        names = self.joint_names
        with urdf_file(robot, "native") as urdf:  # PyBullet reads URDF capsules
            self._robot = self._p.loadURDF(
                str(urdf),
                useFixedBase=False,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_SELF_COLLISION,
            )
        self._joint_index: dict[str, int] = {}
        self._link_index: dict[str, int] = {robot.root_link: -1}
        for i in range(self._p.getNumJoints(self._robot)):
            info = self._p.getJointInfo(self._robot, i)
            self._link_index[info[12].decode()] = i
            if info[2] == pybullet.JOINT_REVOLUTE:
                self._joint_index[info[1].decode()] = i
        self._frame_link = {j.name: self._link_index[j.child] for j in robot.joints}
        self._pairs = [
            (a, b, self._link_index[a], self._link_index[b]) for a, b in collision_pairs(robot)
        ]
        for a, b in combinations(self._link_index.values(), 2):
            self._p.setCollisionFilterPair(self._robot, self._robot, a, b, 0)
        self._pairs_on = False
        self._frame_names = list(robot.frame_names)
        self._frame_links = list(self._frame_link.values())
        self._sole_rows = [self._frame_links.index(self._link_index[f.parent])
                           for f in robot.fixed_frames]  # fmt: skip
        self._pair_keys = [(a, b, (min(ia, ib), max(ia, ib))) for a, b, ia, ib in self._pairs]
        local = self._p.getDynamicsInfo(self._robot, -1)
        self._com_in_torso = (local[3], local[4])
        self._torso_in_com = self._p.invertTransform(*self._com_in_torso)
        self._link_name = {i: name for name, i in self._link_index.items()}
        self._link_part = {self._link_index[link]: k for k, link in enumerate(robot.feet)}
        self._indices = [self._joint_index[name] for name in names]
        self._zeros = [0.0] * len(names)
        self._position_gains = [self.timestep / SERVO_TIME_CONSTANT] * len(names)
        self._velocity_gains = [1.0] * len(names)
        self._efforts = [self._limits[name][3] for name in names]
        self._mass_links = list(range(self._p.getNumJoints(self._robot)))
        self._link_masses = np.array(
            [self._p.getDynamicsInfo(self._robot, i)[0] for i in self._mass_links]
        )
        self._base_mass = local[0]
        self._mass = self._base_mass + float(self._link_masses.sum())
        self._p.setGravity(0, 0, -GRAVITY)
        for link in (-1, *self._mass_links):
            # PyBullet silently caps joint speeds at 100 rad/s, which would hide a diverging
            # simulation from the divergence check; lift the cap well above it.
            # PyBullet also damps every link's velocity by default (0.04): a free fall drops
            # 1.5 % short of 1/2 g t^2; no other engine damps, so neither does this one.
            self._p.changeDynamics(
                self._robot, link, lateralFriction=FRICTION,
                maxJointVelocity=10 * DIVERGENCE_SPEED, linearDamping=0.0, angularDamping=0.0,
            )  # fmt: skip
        self._p.changeDynamics(self._plane, -1, lateralFriction=FRICTION)
        self._check_settings()
        self.reset()

    @staticmethod
    def engine_version() -> str:
        from importlib.metadata import version

        return version("pybullet")

    def _set_joint_positions(self, q: dict[str, float]) -> None:
        self._p.resetJointStatesMultiDof(
            self._robot,
            [self._joint_index[name] for name in q],
            [[value] for value in q.values()],
            [[0.0]] * len(q),
        )

    def _set_joint_velocities(self, dq: dict[str, float]) -> None:
        for name, value in dq.items():
            index = self._joint_index[name]
            position = self._p.getJointState(self._robot, index)[0]
            self._p.resetJointState(self._robot, index, position, value)

    def _set_base_pose(self, position: np.ndarray, rotation: np.ndarray) -> None:
        w, x, y, z = matrix_to_quaternion(rotation)
        # PyBullet places the base by its inertial frame, not by the torso link frame.
        com = self._p.multiplyTransforms(tuple(position), (x, y, z, w), *self._com_in_torso)
        self._p.resetBasePositionAndOrientation(self._robot, *com)
        self._p.resetBaseVelocity(self._robot, (0, 0, 0), (0, 0, 0))

    def _torso_pose(self):
        """World pose of the torso link frame (PyBullet reports the base's inertial frame)."""
        # pybullet itself, not through _Client: this runs at every tick
        client = self._client
        com_pos, com_orn = pybullet.getBasePositionAndOrientation(self._robot,
                                                                  physicsClientId=client)
        return pybullet.multiplyTransforms(com_pos, com_orn, *self._torso_in_com,
                                           physicsClientId=client)  # fmt: skip

    def _frame_positions(self) -> dict[str, np.ndarray]:
        torso_position, torso_orientation = self._torso_pose()
        to_torso = np.array(self._p.getMatrixFromQuaternion(torso_orientation)).reshape(3, 3)
        states = self._p.getLinkStates(self._robot, self._frame_links,
                                       computeForwardKinematics=True)  # fmt: skip
        world = np.array([state[4] for state in states])
        for f, k in zip(self.robot.fixed_frames, self._sole_rows, strict=True):
            # the soles: fixed offsets from the ankle-roll link frames
            ankle = np.array(self._p.getMatrixFromQuaternion(states[k][5])).reshape(3, 3)
            world = np.vstack([world, world[k] + ankle @ np.asarray(f.origin)])
        local = (world - np.asarray(torso_position)) @ to_torso
        return dict(zip(self._frame_names, local, strict=True))

    def self_collisions(self) -> list[tuple[str, str, float]]:
        self._check_open()
        # One broad-phase pass over the shared pairs (their filters switched on only while
        # measuring, so the simulation never feels them) instead of one query per pair.
        self._measure_pairs(True)
        self._p.performCollisionDetection()
        deepest: dict[tuple[int, int], float] = {}
        for point in self._p.getContactPoints(self._robot, self._robot):
            # PyBullet also returns points up to its collision margin apart: keep penetrations.
            if point[8] < 0.0:
                key = (min(point[3], point[4]), max(point[3], point[4]))
                deepest[key] = max(deepest.get(key, 0.0), -point[8])
        return [
            (a, b, float(deepest[key]))
            for a, b, key in self._pair_keys
            if key in deepest
        ]

    def _measure_pairs(self, on: bool) -> None:
        """Switch the shared pairs' collision filters on (measuring) or off (simulating)."""
        if self._pairs_on != on:
            for _, _, ia, ib in self._pairs:
                self._p.setCollisionFilterPair(self._robot, self._robot, ia, ib, int(on))
            self._pairs_on = on

    # -- dynamic mode -----------------------------------------------------------------------
    def _reset(self, q: np.ndarray, base_position: np.ndarray) -> None:
        self._measure_pairs(False)
        # PyBullet places the base by its inertial frame, not by the torso link frame.
        com = self._p.multiplyTransforms(tuple(base_position), (0, 0, 0, 1), *self._com_in_torso)
        self._p.resetBasePositionAndOrientation(self._robot, *com)
        self._p.resetBaseVelocity(self._robot, (0, 0, 0), (0, 0, 0))
        for index, value in zip(self._indices, q, strict=True):
            self._p.resetJointState(self._robot, index, float(value), 0.0)

    def _set_targets(self, q: np.ndarray) -> None:
        # pybullet itself, not through _Client: this runs at every step
        pybullet.setJointMotorControlArray(
            self._robot,
            self._indices,
            pybullet.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=self._zeros,
            positionGains=self._position_gains,
            velocityGains=self._velocity_gains,
            forces=self._efforts,
            physicsClientId=self._client,
        )

    def _step(self, n: int) -> None:
        if self._pairs_on:
            self._measure_pairs(False)
        for _ in range(n):
            pybullet.stepSimulation(physicsClientId=self._client)

    def _joint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        states = self._p.getJointStates(self._robot, self._indices)
        return (np.array([s[0] for s in states]), np.array([s[1] for s in states]))

    def _state(self) -> State:
        q, dq = self._joint_arrays()
        position, orientation = self._torso_pose()
        com_base = self._p.getBasePositionAndOrientation(self._robot)[0]
        # computeForwardKinematics: otherwise the link frames are those of the last step's
        # start, one step behind the joint and base states read here
        links = self._p.getLinkStates(self._robot, self._mass_links, computeForwardKinematics=True)
        com = self._base_mass * np.asarray(com_base) + self._link_masses @ np.array(
            [s[0] for s in links]
        )
        contacts = self._p.getContactPoints(self._robot, self._plane)
        return State(
            time=self._time,
            q=q,
            dq=dq,
            base_position=np.array(position),
            base_rotation=np.array(self._p.getMatrixFromQuaternion(orientation)).reshape(3, 3),
            com=com / self._mass,
            contact_links=tuple(self._link_name[c[3]] for c in contacts),
            contact_points=np.array([c[6] for c in contacts]).reshape(-1, 3),
            contact_forces=np.array([max(c[9], 0.0) for c in contacts]),
        )

    def _pose(self):
        # The per-tick readout: three calls; the CoM is derived afterwards from the pose.
        states = pybullet.getJointStates(self._robot, self._indices, physicsClientId=self._client)
        position, orientation = self._torso_pose()
        x, y, z, w = orientation
        return (
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            np.array(position),
            np.array([w, x, y, z]),
        )

    def _sample(self) -> Sample:
        return Sample(*self._pose(), *self._floor_contacts())

    def _floor_contacts(self):
        return self._contact_arrays(self._step_contacts())

    def _step_contacts(self):
        # the engine's tuples as they are, made arrays once a tick (_mean_step_contacts)
        return pybullet.getContactPoints(self._robot, self._plane, physicsClientId=self._client)

    def _mean_step_contacts(self, steps):
        return merged_contacts(*self._contact_arrays([c for step in steps for c in step]),
                               len(steps))  # fmt: skip

    def _contact_arrays(self, contacts):
        return (
            np.array([c[6] for c in contacts]).reshape(-1, 3),
            np.array([max(c[9], 0.0) for c in contacts]),
            np.array([self._link_part.get(c[3], 2) for c in contacts], dtype=int),
        )

    def _engine_settings(self) -> dict:
        parameters = self._p.getPhysicsEngineParameters()
        return {
            "timestep_s": float(parameters["fixedTimeStep"]),
            "gravity_m_s2": -float(parameters["gravityAccelerationZ"]),
            "numSolverIterations": int(parameters["numSolverIterations"]),
            "numSubSteps": int(parameters["numSubSteps"]),
            "integrator": "semi-implicit Euler (Featherstone multibody)",
            "solver": ("MLCP, Dantzig, global CFM " + f"{DANTZIG_CFM:g}"
                       if self._solver == "dantzig" else "sequential impulse"),
            "servo_realisation": "POSITION_CONTROL, positionGain = dt/tau, velocityGain = 1, "
            "force = effort limit; both hip yaw-pitch joints servoed (no mimic in PyBullet)",
            "contact": "rigid, plane + primitives, lateral friction "
            f"{FRICTION}, contact ERP "
            f"{self.options.get('erp', 'default (not readable from PyBullet)')}",
        }

    def total_mass(self) -> float:
        self._check_open()
        links = [-1, *range(self._p.getNumJoints(self._robot))]
        return float(sum(self._p.getDynamicsInfo(self._robot, i)[0] for i in links))

    def _close(self) -> None:
        if pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)


class _Client:
    """Binds ``physicsClientId`` so each backend instance talks to its own simulation."""

    def __init__(self, client: int) -> None:
        self._client = client

    def __getattr__(self, name):
        function = getattr(pybullet, name)

        def bound(*args, **kwargs):
            return function(*args, physicsClientId=self._client, **kwargs)

        return bound
