"""The NAO H25 V5 humanoid: public names, limits and model files.

``JOINT_NAMES`` (the 26 NAOqi joint names, in NAOqi's "Body" order) and :func:`limits` are
public API. Everything else about the robot lives in :mod:`dancebench.robots.nao.description`.
"""

from __future__ import annotations

import numpy as np

from dancebench.robots import kinematics as _kinematics

from .description import MIMIC, MODEL, ROOT_LINK

JOINT_NAMES: tuple[str, ...] = MODEL.joint_names

# Frames that `frame_positions()` of every backend reports: each joint's frame plus the soles.
FRAME_NAMES: tuple[str, ...] = MODEL.frame_names



def joint(name: str):
    """The :class:`~dancebench.robots.model.Joint` called ``name`` (a NAOqi name)."""
    return MODEL.joint(name)


def joints_above(link: str) -> list[str]:
    """The joints from ``link`` up to the root, nearest first (a link's frame moves with
    exactly these)."""
    return _kinematics.joints_above(MODEL, link)


def limits() -> dict[str, tuple[float, float, float, float]]:
    """``{joint name: (lower [rad], upper [rad], velocity [rad/s], effort [N m])}``."""
    return MODEL.limits()


def sample_configurations(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """``n`` joint configurations drawn uniformly inside the joint limits [rad].

    RHipYawPitch equals LHipYawPitch (one motor). Returns ``{joint: (n,)}``.
    """
    return _kinematics.sample_configurations(MODEL, n, seed)


def total_mass() -> float:
    """Total mass of the model [kg]."""
    return MODEL.total_mass


__all__ = [
    "FRAME_NAMES",
    "JOINT_NAMES",
    "MIMIC",
    "MODEL",
    "ROOT_LINK",
    "joint",
    "joints_above",
    "limits",
    "sample_configurations",
    "total_mass",
]
