"""The NAO H25 V5 humanoid: public names, limits and model files.

``JOINT_NAMES`` (the 26 NAOqi joint names, in NAOqi's "Body" order) and :func:`limits` are
public API. Everything else about the robot lives in :mod:`dancebench.robots.nao.description`.
"""

from __future__ import annotations

import numpy as np

from .description import FIXED_FRAMES, INERTIALS, JOINTS, MIMIC, ROOT_LINK

JOINT_NAMES: tuple[str, ...] = tuple(j.name for j in JOINTS)

# Frames that `frame_positions()` of every backend reports: each joint's frame plus the soles.
FRAME_NAMES: tuple[str, ...] = JOINT_NAMES + tuple(f.name for f in FIXED_FRAMES)

_BY_NAME = {j.name: j for j in JOINTS}


def joint(name: str):
    """The :class:`~dancebench.robots.nao.description.Joint` called ``name`` (a NAOqi name)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        from dancebench.common.errors import RobotModelError

        raise RobotModelError(
            f"unknown NAO joint {name!r}; known joints: {', '.join(JOINT_NAMES)}"
        ) from None


_JOINT_OF_CHILD = {j.child: j for j in JOINTS}


def joints_above(link: str) -> list[str]:
    """The joints from ``link`` up to the root, nearest first (a link's frame moves with
    exactly these)."""
    out = []
    while link in _JOINT_OF_CHILD:
        out.append(_JOINT_OF_CHILD[link].name)
        link = _JOINT_OF_CHILD[link].parent
    return out


def limits() -> dict[str, tuple[float, float, float, float]]:
    """``{joint name: (lower [rad], upper [rad], velocity [rad/s], effort [N m])}``."""
    return {j.name: (j.lower, j.upper, j.velocity, j.effort) for j in JOINTS}


def sample_configurations(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """``n`` joint configurations drawn uniformly inside the joint limits [rad].

    RHipYawPitch equals LHipYawPitch (one motor). Returns ``{joint: (n,)}``.
    """
    rng = np.random.default_rng(seed)
    q = {j.name: rng.uniform(j.lower, j.upper, n) for j in JOINTS}
    for follower, leader in MIMIC.items():
        q[follower] = q[leader].copy()
    return q


def total_mass() -> float:
    """Total mass of the model [kg]."""
    return sum(i.mass for i in INERTIALS.values())


__all__ = [
    "FRAME_NAMES",
    "JOINT_NAMES",
    "MIMIC",
    "ROOT_LINK",
    "joint",
    "joints_above",
    "limits",
    "sample_configurations",
    "total_mass",
]
