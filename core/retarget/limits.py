"""A robot's joint-position and joint-velocity limits: what a trajectory violates, and clamping.

Limits are the vendor's (NAO's :func:`dancebench.robots.nao.limits`; another robot's
``robot.limits()``): position [rad] and velocity [rad/s]. Every function takes ``robot=`` (a
:class:`~dancebench.robots.model.RobotModel`, NAO by default). A shared motor is reported once:
NAO's RHipYawPitch always equals LHipYawPitch and has the same limits, so its violations are
reported under LHipYawPitch.

Angles are points on a circle: an angle outside a joint's range is measured to, and clamped
to, the bound it is nearer to modulo 2 pi. A knee extracted at -3.1 rad (folded past
straight the wrong way round, i.e. 3.18 rad of bend) is 1.07 rad beyond the 2.11 rad upper
bound, not 3.0 rad below the -0.09 rad lower one, and is clamped to fully bent.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import RetargetError
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

_LIMITS = NAO.limits()
_ROBOT_LIMITS: dict[str, dict[str, tuple[float, float, float, float]]] = {"nao": _LIMITS}


def _limits_of(robot: RobotModel) -> dict[str, tuple[float, float, float, float]]:
    if robot.name not in _ROBOT_LIMITS:
        _ROBOT_LIMITS[robot.name] = robot.limits()
    return _ROBOT_LIMITS[robot.name]


@dataclass(frozen=True)
class LimitViolation:
    """A joint outside its position range.

    Attributes:
        joint: NAOqi joint name.
        bound: "lower" or "upper".
        limit: The bound [rad].
        worst: Largest distance beyond the bound [rad], > 0.
        frames: Indices of the frames (or key-poses) beyond it, increasing.
    """

    joint: str
    bound: str
    limit: float
    worst: float
    frames: tuple[int, ...]


@dataclass(frozen=True)
class VelocityViolation:
    """A joint faster than its velocity limit.

    Attributes:
        joint: NAOqi joint name.
        limit: The vendor's maximum speed [rad/s].
        peak: Largest speed reached [rad/s].
        intervals: Indices ``k`` of the sample intervals ``[t_k, t_k+1]`` that exceed it.
    """

    joint: str
    limit: float
    peak: float
    intervals: tuple[int, ...]


def _known(angles: Mapping[str, object], robot: RobotModel) -> dict[str, np.ndarray]:
    unknown = sorted(set(angles) - set(_limits_of(robot)))
    if unknown:
        raise RetargetError(f"unknown {robot.name.upper()} joint(s) {', '.join(unknown)}")
    return {name: np.atleast_1d(np.asarray(v, dtype=float)) for name, v in angles.items()}


def _reported(angles: dict[str, np.ndarray], robot: RobotModel) -> list[str]:
    return [name for name in angles if name not in robot.mimic]


def beyond_limits(name: str, q: np.ndarray, *,
                  robot: RobotModel = NAO) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """How far [rad] each angle lies below the lower and above the upper bound of ``name``.

    Each angle outside the range counts against the nearer bound modulo 2 pi (module
    docstring); the other entry is 0, as are both inside the range.
    """
    lower, upper = _limits_of(robot)[name][:2]
    below = np.mod(lower - q, 2.0 * np.pi)
    above = np.mod(q - upper, 2.0 * np.pi)
    outside = ~((q >= lower) & (q <= upper))
    nearer_lower = below < above
    return (np.where(outside & nearer_lower, below, 0.0),
            np.where(outside & ~nearer_lower, above, 0.0))  # fmt: skip


def joint_limit_violations(
    angles: Mapping[str, object], tolerance: float = 0.0, *, robot: RobotModel = NAO
) -> list[LimitViolation]:
    """Every joint outside its range, with how far and in which frames.

    Args:
        angles: Joint -> angles [rad], scalar or shape (frames,).
        tolerance: Overshoot [rad] not counted (0: any).

    Returns:
        One entry per joint and bound violated, in the order of ``angles``.
    """
    out = []
    values = _known(angles, robot)
    for name in _reported(values, robot):
        lower, upper = _limits_of(robot)[name][:2]
        below, above = beyond_limits(name, values[name], robot=robot)
        for bound, limit, beyond in (("lower", lower, below), ("upper", upper, above)):
            frames = np.flatnonzero(beyond > tolerance)
            if frames.size:
                out.append(LimitViolation(name, bound, limit, float(beyond.max()),
                                          tuple(int(f) for f in frames)))  # fmt: skip
    return out


def clamp_to_limits(angles: Mapping[str, object], *,
                    robot: RobotModel = NAO) -> dict[str, np.ndarray]:  # fmt: skip
    """The angles moved into each joint's range [rad]; same keys, shapes (frames,).

    An angle outside goes to the nearer bound modulo 2 pi; one inside is unchanged.
    RHipYawPitch stays equal to LHipYawPitch: both have the same range.
    """
    out = {}
    for name, q in _known(angles, robot).items():
        lower, upper = _limits_of(robot)[name][:2]
        below, above = beyond_limits(name, q, robot=robot)
        out[name] = np.where(below > 0, lower, np.where(above > 0, upper, q))
    return out


def velocity_violations(
    times: np.ndarray, angles: Mapping[str, object], margin: float = 1.0, *,
    robot: RobotModel = NAO,
) -> list[VelocityViolation]:
    """Joints whose speed between samples exceeds ``margin`` x the vendor's velocity limit.

    Speeds are the mean speed over each sample interval, ``|q[k+1] - q[k]| / (t[k+1] - t[k])``;
    at the 100 Hz of :mod:`dancebench.retarget.trajectory` the fastest interval is within 1 % of
    the peak of a sine transition of 0.15 s (a quarter-beat at 100 bpm), wherever the samples fall.

    Args:
        times: Sample times [s], strictly increasing. Shape (samples,).
        angles: Joint -> angles [rad], each shape (samples,).
        margin: Fraction of the limit allowed (1.0 = the limit itself).

    Raises:
        RetargetError: times not strictly increasing, or shapes that do not match.
    """
    times = np.asarray(times, dtype=float)
    step = np.diff(times)
    if times.ndim != 1 or (step <= 0).any():
        raise RetargetError("trajectory times must be one strictly increasing sequence")
    out = []
    values = _known(angles, robot)
    for name in _reported(values, robot):
        q = values[name]
        if q.shape != times.shape:
            raise RetargetError(f"{name} has shape {q.shape}, times have {times.shape}")
        speed = np.abs(np.diff(q)) / step
        limit = _limits_of(robot)[name][2]
        fast = np.flatnonzero(speed > margin * limit)
        if fast.size:
            out.append(VelocityViolation(name, limit, float(speed.max()),
                                         tuple(int(k) for k in fast)))  # fmt: skip
    return out


__all__ = [
    "LimitViolation", "VelocityViolation", "clamp_to_limits", "joint_limit_violations",
    "velocity_violations",
]  # fmt: skip
