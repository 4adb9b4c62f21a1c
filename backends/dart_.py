"""DART backend (dartpy). The only module that imports ``dartpy``.

Self-collision uses DART's FCL detector with FCL's own primitives (DART's native and Bullet
detectors miss some cylinder pairs), one collision group per link of the shared pair list.
"""

from __future__ import annotations

import dartpy as dart
import numpy as np

from robots.nao import JOINT_NAMES
from robots.nao.collision_pairs import collision_pairs
from robots.nao.description import FIXED_FRAMES, GEOMETRY, JOINTS, ROOT_LINK
from robots.nao.urdf import urdf_path

from .base import Backend

_CHILD_OF = {j.name: j.child for j in JOINTS}
_STANDING_HEIGHT = 0.34  # [m] torso origin over the floor with the soles on it (legs straight)


class DartBackend(Backend):
    name = "dart"
    extra = "dart"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._world = dart.simulation.World()
        self._world.setTimeStep(self.timestep)
        self._robot = dart.utils.DartLoader().parseSkeleton(str(urdf_path()))
        if self._robot is None:
            raise RuntimeError(f"DART could not parse {urdf_path()}")
        self._world.addSkeleton(self._robot)
        # DART's loader starts a joint whose range excludes 0 at mid-range (the elbow rolls);
        # every backend starts at the zero pose. FreeJoint coordinates: rotation vector, then
        # translation.
        self._robot.setPositions(np.zeros(self._robot.getNumDofs()))
        self._robot.setPosition(5, _STANDING_HEIGHT)
        self._dof = {name: self._robot.getDof(name) for name in JOINT_NAMES}
        self._torso = self._robot.getBodyNode(ROOT_LINK)
        self._frame_body = {name: self._robot.getBodyNode(_CHILD_OF[name]) for name in JOINT_NAMES}
        self._detector = dart.collision.FCLCollisionDetector()
        self._detector.setPrimitiveShapeType(
            dart.collision.FCLCollisionDetector.PrimitiveShape.PRIMITIVE
        )
        groups = {}
        for link in GEOMETRY:
            groups[link] = self._detector.createCollisionGroup()
            groups[link].addShapeFramesOf(self._robot.getBodyNode(link))
        self._groups = groups  # kept alive: the pairs below refer to them
        self._pairs = [(a, b, groups[a], groups[b]) for a, b in collision_pairs()]
        self._option = dart.collision.CollisionOption()

    @staticmethod
    def engine_version() -> str:
        from importlib.metadata import version

        return version("dartpy")

    def _set_joint_positions(self, q: dict[str, float]) -> None:
        # The mimic joint is set too: DART enforces mimic only when it steps.
        for name, value in q.items():
            self._dof[name].setPosition(value)
            self._dof[name].setVelocity(0.0)

    def joint_positions(self) -> dict[str, float]:
        self._check_open()
        return {name: float(dof.getPosition()) for name, dof in self._dof.items()}

    def _frame_positions(self) -> dict[str, np.ndarray]:
        out = {
            name: np.asarray(body.getTransform(self._torso).translation())
            for name, body in self._frame_body.items()
        }
        for f in FIXED_FRAMES:  # the soles: fixed offsets from the ankle-roll link frames
            ankle = self._robot.getBodyNode(f.parent).getTransform(self._torso)
            out[f.name] = np.asarray(ankle.rotation()) @ np.asarray(f.origin) + np.asarray(
                ankle.translation()
            )
        return out

    def self_collisions(self) -> list[tuple[str, str, float]]:
        self._check_open()
        found = []
        for a, b, group_a, group_b in self._pairs:
            result = dart.collision.CollisionResult()
            if group_a.collide(group_b, self._option, result):
                depth = max(c.penetrationDepth for c in result.getContacts())
                if depth > 0.0:
                    found.append((a, b, float(depth)))
        return found

    def total_mass(self) -> float:
        self._check_open()
        return float(self._robot.getMass())

    def _close(self) -> None:
        self._pairs = self._groups = None
        self._world.removeAllSkeletons()
        self._world = self._robot = None
