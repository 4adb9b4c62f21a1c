"""The engine-independent interface every physics backend implements.

Conventions: world frame z-up, metres, radians, seconds. Joint names are NAOqi names
(:data:`robots.nao.JOINT_NAMES`). ``frame_positions`` is expressed in the torso frame (torso
origin at 0, identity orientation), so it does not depend on where the floating base is.
Values returned to callers are copies; nobody can mutate an engine's state through them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from core.errors import RobotModelError
from robots.nao import FRAME_NAMES, JOINT_NAMES
from robots.nao.kinematics import resolve_mimic

DEFAULT_TIMESTEP = 1e-3  # [s] the fairness protocol's step for every engine


class Backend(ABC):
    """One NAO in one engine, on a ground plane, with a floating base."""

    name: ClassVar[str]
    #: the pip extra that installs this backend's engine
    extra: ClassVar[str]

    def __init__(self, *, timestep: float = DEFAULT_TIMESTEP) -> None:
        if not (timestep > 0 and math.isfinite(timestep)):
            raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
        self.timestep = float(timestep)
        self._closed = False

    # -- identity ---------------------------------------------------------------------------
    @staticmethod
    @abstractmethod
    def engine_version() -> str:
        """Version string of the engine package."""

    # -- kinematic mode ---------------------------------------------------------------------
    def set_joint_positions(self, q: Mapping[str, float]) -> None:
        """Teleport the joints to ``q`` [rad] (NAOqi names; missing joints keep their value).

        Velocities are zeroed. RHipYawPitch follows LHipYawPitch (one motor).
        """
        self._check_open()
        values = {name: float(v) for name, v in resolve_mimic(_validated(q)).items()}
        self._set_joint_positions(values)

    @abstractmethod
    def _set_joint_positions(self, q: dict[str, float]) -> None: ...

    @abstractmethod
    def joint_positions(self) -> dict[str, float]:
        """Current joint angles [rad], all 26 NAOqi joints."""

    def frame_positions(self) -> dict[str, np.ndarray]:
        """``{frame: (3,) [m]}`` for every NAOqi joint frame and ``LSole``/``RSole``, in the
        torso frame."""
        self._check_open()
        return {name: np.array(p, dtype=float) for name, p in self._frame_positions().items()}

    @abstractmethod
    def _frame_positions(self) -> dict[str, np.ndarray]: ...

    @abstractmethod
    def self_collisions(self) -> list[tuple[str, str, float]]:
        """Penetrating pairs of the shared list, as ``(link_a, link_b, depth [m] > 0)``."""

    @abstractmethod
    def total_mass(self) -> float:
        """Total mass of the loaded model [kg]."""

    # -- lifetime ---------------------------------------------------------------------------
    def close(self) -> None:
        """Release the engine. Calling it again does nothing."""
        if not self._closed:
            self._closed = True
            self._close()

    @abstractmethod
    def _close(self) -> None: ...

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{self.name} backend is closed")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # best effort; explicit close() is the contract
        try:
            self.close()
        except Exception:
            pass


def _validated(q: Mapping[str, float]) -> Mapping[str, float]:
    unknown = sorted(set(q) - set(JOINT_NAMES))
    if unknown:
        raise RobotModelError(
            f"unknown NAO joint(s) {', '.join(unknown)}; known: {', '.join(JOINT_NAMES)}"
        )
    bad = {k: v for k, v in q.items() if not math.isfinite(float(v))}
    if bad:
        raise RobotModelError(f"joint angles must be finite, got {bad}")
    return q


__all__ = ["DEFAULT_TIMESTEP", "FRAME_NAMES", "JOINT_NAMES", "Backend"]
