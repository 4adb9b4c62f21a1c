"""Beat-synchronous robot motion from the key-poses (paper sec. 3.3).

The key-poses, one per metrical class, are placed on the metrical grid of the meter: the
key-pose of class c at every metrical point of class c (at quarter-beat resolution, 2 beats
a bar: 8 points a bar). They repeat every bar for the whole length of the music/motion; the
grid is continued at its first and last step before the first and after the last beat, so
the whole ``[0, duration_s]`` is covered; the dance starts at rest, holding the key-pose of the
first metrical point at or after 0 s until then. Between consecutive points each joint angle moves
by sine interpolation, ``q(s) = q_a + (q_b - q_a) (1 - cos(pi s)) / 2`` for
``s = (t - t_a) / (t_b - t_a)``: it starts and ends at rest on the beat grid, and its peak
speed is ``pi |q_b - q_a| / (2 (t_b - t_a))``.

Control rate: :data:`DEFAULT_RATE_HZ` = 100 Hz, the 10 ms cycle of NAO's DCM (the motor
loop a real NAO takes joint commands at), and 10 steps of the benchmark's 1 ms engine step.
At 100 bpm a quarter-beat lasts 150 ms, so a transition gets 15 samples.

Times are seconds from the start of the motion file (the meter's time base), angles radians.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import RetargetError
from dancebench.keyposes.synthesis import KeyPoses
from dancebench.meter.beats import Meter, grid_points
from dancebench.retarget.analytic import nao_angles
from dancebench.retarget.limits import (
    LimitViolation,
    VelocityViolation,
    clamp_to_limits,
    joint_limit_violations,
    velocity_violations,
)
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

DEFAULT_RATE_HZ = 100.0


def sine_blend(s: np.ndarray) -> np.ndarray:
    """The sine interpolation weight, 0 at s = 0 and 1 at s = 1, with zero slope at both."""
    return 0.5 - 0.5 * np.cos(np.pi * s)


def keypose_schedule(
    meter: Meter, duration_s: float, resolution: str = "quarter"
) -> tuple[np.ndarray, np.ndarray, int]:
    """When each key-pose is reached: the metrical grid continued over ``[0, duration_s]``.

    Returns:
        times: Increasing [s], the first at or before 0, the last at or after duration_s.
        classes: Metrical class (= key-pose index) at each time.
        n_classes: Classes per bar.

    Raises:
        MeterError: unknown resolution. RetargetError: a non-positive duration.
    """
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise RetargetError(f"duration must be a positive number of seconds, got {duration_s!r}")
    times, classes, n_classes = grid_points(meter, resolution)
    first_step, last_step = times[1] - times[0], times[-1] - times[-2]
    before = np.arange(int(np.ceil(max(times[0], 0.0) / first_step - 1e-9)), 0, -1)
    after = np.arange(1, int(np.ceil(max(duration_s - times[-1], 0.0) / last_step - 1e-9)) + 1)
    times = np.concatenate([times[0] - first_step * before, times, times[-1] + last_step * after])
    classes = np.concatenate(
        [(classes[0] - before) % n_classes, classes, (classes[-1] + after) % n_classes]
    )
    return times, classes, n_classes


def build_trajectory(
    keypose_angles: Mapping[str, np.ndarray],
    meter: Meter,
    duration_s: float,
    rate_hz: float = DEFAULT_RATE_HZ,
    *,
    resolution: str = "quarter",
    robot: RobotModel = NAO,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Joint trajectories through the key-poses, beat-synchronous, sampled at ``rate_hz``.

    Args:
        keypose_angles: NAOqi joint -> angle of each key-pose [rad], shape (n_classes,).
            Joints not given stay at 0. Give them clamped
            (:func:`dancebench.retarget.limits.clamp_to_limits`): sine interpolation between
            in-range angles stays in range.
        meter: The beat grid (:mod:`dancebench.meter.beats`).
        duration_s: Length of the music/motion [s].
        rate_hz: Samples per second.
        resolution: Metrical resolution of the key-poses ("quarter": 8 classes at 2 beats/bar).

    Returns:
        times: ``k / rate_hz`` for k = 0 .. floor(duration_s * rate_hz) [s]. Shape (T,).
        angles: Every joint of ``robot`` (NAO's 26 NAOqi joints) -> shape (T,) [rad].

    Raises:
        RetargetError: unknown joints, a key-pose count that is not the number of classes,
            a bad rate or duration.
    """
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise RetargetError(f"rate must be a positive number of Hz, got {rate_hz!r}")
    names = robot.joint_names
    if unknown := sorted(set(keypose_angles) - set(names)):
        raise RetargetError(f"unknown {robot.name.upper()} joint(s) {', '.join(unknown)}")
    key_times, key_classes, n_classes = keypose_schedule(meter, duration_s, resolution)
    table = np.zeros((n_classes, len(names)))
    for j, name in enumerate(names):
        if name in keypose_angles:
            values = np.asarray(keypose_angles[name], dtype=float)
            if values.shape != (n_classes,):
                raise RetargetError(
                    f"{name}: {values.shape} key-pose angles for {n_classes} metrical classes"
                )
            table[:, j] = values
    times = np.arange(int(np.floor(duration_s * rate_hz + 1e-9)) + 1) / rate_hz
    k = np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, key_times.size - 2)
    s = (times - key_times[k]) / (key_times[k + 1] - key_times[k])
    # the dance starts at rest: before the first metrical point at or after 0 s, hold that
    # point's key-pose (a grid continued before 0 s would start mid-transition, at up to
    # 7.8 rad/s on the bundled salsa, from a robot standing still)
    first = int(np.searchsorted(key_times, 0.0, side="left"))
    if first > 0:
        early = times < key_times[first]
        k[early], s[early] = first - 1, 1.0
    start, end = table[key_classes[k]], table[key_classes[k + 1]]
    angles = start + (end - start) * sine_blend(s)[:, None]
    # never past either key-pose, not even by a rounding error (which could cross a limit)
    angles = np.clip(angles, np.minimum(start, end), np.maximum(start, end))
    return times, {name: angles[:, j].copy() for j, name in enumerate(names)}


@dataclass(frozen=True)
class DanceTrajectory:
    """A robot dance and what it asks of NAO.

    Attributes:
        times: Sample times [s], shape (T,).
        angles: All 26 NAOqi joints -> (T,) [rad], within the joint limits.
        keypose_angles: Joint -> (n_classes,) [rad], the clamped key-poses.
        limit_violations: What the extracted key-poses asked beyond the joint ranges
            (frames are key-pose indices), before clamping.
        velocity_violations: Where the trajectory is faster than NAO's velocity limits.
        rate_hz: Samples per second.
    """

    times: np.ndarray
    angles: dict[str, np.ndarray]
    keypose_angles: dict[str, np.ndarray]
    limit_violations: tuple[LimitViolation, ...]
    velocity_violations: tuple[VelocityViolation, ...]
    rate_hz: float


def dance_trajectory(
    keyposes: KeyPoses,
    meter: Meter,
    duration_s: float,
    rate_hz: float = DEFAULT_RATE_HZ,
    *,
    resolution: str = "quarter",
) -> DanceTrajectory:
    """The whole of sec. 3.3 for adapted key-poses: extract, report, clamp, interpolate, check.

    Args:
        keyposes: Adapted key-poses (:func:`dancebench.keyposes.adapt.adapt_to_nao`).
        meter, duration_s, rate_hz, resolution: As :func:`build_trajectory`.
    """
    raw = nao_angles(keyposes.points)
    clamped = clamp_to_limits(raw)
    times, angles = build_trajectory(clamped, meter, duration_s, rate_hz, resolution=resolution)
    return DanceTrajectory(
        times=times,
        angles=angles,
        keypose_angles=clamped,
        limit_violations=tuple(joint_limit_violations(raw)),
        velocity_violations=tuple(velocity_violations(times, angles)),
        rate_hz=float(rate_hz),
    )


__all__ = [
    "DEFAULT_RATE_HZ", "DanceTrajectory", "build_trajectory", "dance_trajectory",
    "keypose_schedule", "sine_blend",
]  # fmt: skip


def keypose_trajectory(keypose_angles, meter: Meter, duration_s: float, asked=(), *,
                       robot: RobotModel = NAO):  # fmt: skip
    """A :class:`DanceTrajectory` of ``robot`` (NAO by default) through key-pose angles that
    are already within the joint limits (optimised or refined ones); ``asked``: the limit
    violations of what they were made from (none for the optimiser's)."""
    times, angles = build_trajectory(keypose_angles, meter, duration_s, DEFAULT_RATE_HZ,
                                     robot=robot)  # fmt: skip
    return DanceTrajectory(
        times=times,
        angles=angles,
        keypose_angles={k: np.array(v) for k, v in keypose_angles.items()},
        limit_violations=tuple(asked),
        velocity_violations=tuple(velocity_violations(times, angles, robot=robot)),
        rate_hz=DEFAULT_RATE_HZ,
    )
