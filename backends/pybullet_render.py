"""Pictures of NAO, rendered headless on the CPU by PyBullet's TinyRenderer (``getCameraImage``).

For ``dancebench video``: pose the model (the same URDF the PyBullet backend loads, its
collision primitives doubling as visuals) at joint angles and a torso pose, colour it, and take
a picture. The only other module that imports ``pybullet``; it simulates nothing.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from dancebench.common.errors import BackendNotFound
from dancebench.common.stdio import quiet_stderr
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.urdf import urdf_file

try:
    with quiet_stderr():
        import pybullet
except ImportError as error:  # pragma: no cover - the clear error is the command's
    pybullet = None
    _MISSING = str(error)

FLOOR_RGBA = (0.86, 0.86, 0.82, 1.0)
HIT_RGBA = (0.89, 0.0, 0.23, 1.0)  # a link in a colliding pair


def _rgba(colour: str) -> tuple[float, float, float, float]:
    colour = colour.lstrip("#")
    return cast(tuple[float, float, float, float],
                (*(int(colour[k : k + 2], 16) / 255 for k in (0, 2, 4)), 1.0))  # fmt: skip


class Renderer:
    """One PyBullet client in DIRECT mode holding a robot (NAO unless ``robot`` says another
    :class:`~dancebench.robots.model.RobotModel`) and a floor."""

    def __init__(self, width: int, height: int, robot=None) -> None:
        if pybullet is None:
            raise BackendNotFound(f"rendering needs PyBullet ({_MISSING}): pip install "
                                  "'dancebench[video]'")  # fmt: skip
        self.width, self.height = int(width), int(height)
        self._client = pybullet.connect(pybullet.DIRECT)
        p = self._call
        floor = p("createVisualShape", pybullet.GEOM_BOX, halfExtents=[3, 3, 0.005],
                  rgbaColor=FLOOR_RGBA)  # fmt: skip
        p("createMultiBody", 0, -1, floor, [0, 0, -0.005])
        self.model = NAO if robot is None else robot
        with urdf_file(self.model) as urdf:
            self._robot = p("loadURDF", str(urdf), useFixedBase=False)
        self._joint: dict[str, int] = {}
        self._links: dict[str, int] = {self.model.root_link: -1}
        for i in range(p("getNumJoints", self._robot)):
            info = p("getJointInfo", self._robot, i)
            self._links[info[12].decode()] = i
            if info[2] == pybullet.JOINT_REVOLUTE:
                self._joint[info[1].decode()] = i
        inertial = p("getDynamicsInfo", self._robot, -1)
        self._inertial_position = np.asarray(inertial[3])  # base COM in the torso frame
        self._inertial_orientation = inertial[4]
        self._colours: dict[int, tuple] = {}

    def _call(self, name: str, *args, **kwargs):
        return getattr(pybullet, name)(*args, physicsClientId=self._client, **kwargs)

    def pose(self, q: np.ndarray, base_position: np.ndarray, base_rotation: np.ndarray) -> None:
        """Joint angles (n,) [rad], torso origin (3,) [m] and orientation (3, 3), world."""
        for name, angle in zip(self.model.joint_names, q, strict=True):
            self._call("resetJointState", self._robot, self._joint[name], float(angle))
        r = np.asarray(base_rotation)
        position = np.asarray(base_position) + r @ self._inertial_position
        quat = _quaternion_xyzw(r)
        _, orientation = self._call("multiplyTransforms", [0, 0, 0], quat, [0, 0, 0],
                                    self._inertial_orientation)  # fmt: skip
        self._call("resetBasePositionAndOrientation", self._robot, position.tolist(),
                   orientation)  # fmt: skip

    def colour(self, body: str, hit_links=()) -> None:
        """Every link ``body`` (#rrggbb) except ``hit_links`` (link names), which go red."""
        base, hit = _rgba(body), set(hit_links)
        for link, index in self._links.items():
            rgba = HIT_RGBA if link in hit else base
            if self._colours.get(index) != rgba:
                self._call("changeVisualShape", self._robot, index, rgbaColor=rgba)
                self._colours[index] = rgba

    def picture(self, target: np.ndarray, yaw_deg: float = 35.0) -> np.ndarray:
        """(height, width, 3) uint8 of the scene looking at ``target`` (3,) [m]."""
        view = self._call("computeViewMatrixFromYawPitchRoll", [float(v) for v in target],
                          1.7, yaw_deg, -12.0, 0.0, 2)  # fmt: skip
        projection = self._call("computeProjectionMatrixFOV", 35.0, self.width / self.height,
                                0.05, 10.0)  # fmt: skip
        _, _, rgba, _, _ = self._call("getCameraImage", self.width, self.height, view,
                                      projection, renderer=pybullet.ER_TINY_RENDERER)  # fmt: skip
        return np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[..., :3]

    def close(self) -> None:
        if self._client is not None:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _quaternion_xyzw(r: np.ndarray) -> list[float]:
    """Unit quaternion (x, y, z, w) of rotation matrix ``r`` (Shepperd: divide by the largest
    of the four candidates, so no half turn loses precision)."""
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    candidates = [trace, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        w = np.sqrt(1 + trace) / 2
        q = [(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w),
             (r[1, 0] - r[0, 1]) / (4 * w), w]  # fmt: skip
    else:
        i, j, m = (k - 1, k % 3, (k + 1) % 3)
        v = np.zeros(3)
        v[i] = np.sqrt(max(1e-12, 1 + 2 * r[i, i] - trace)) / 2
        v[j] = (r[j, i] + r[i, j]) / (4 * v[i])
        v[m] = (r[m, i] + r[i, m]) / (4 * v[i])
        q = [*v, (r[m, j] - r[j, m]) / (4 * v[i])]
    quaternion = np.asarray(q, dtype=float)
    return (quaternion / np.linalg.norm(quaternion)).tolist()
