"""What an engine made of the step plan: touchdowns, where the feet landed, the turn the plan did
not ask for.

The plan reaches the measures as a :class:`StepSchedule` (plain data, from
:mod:`dancebench.stepping`): the planned support per sample, each planned touchdown and the
torso's planned yaw.

- **Touchdowns** (``steps``): each planned touchdown is matched to the engine's sole contact:
  the sample nearest the planned time, within :data:`MATCH_WINDOW_S`, at which that foot
  touches the floor - its normal force (each sample's mean over its engine steps) over
  :data:`TOUCH_FRACTION` of the weight, or its sole's lowest corner within
  :data:`TOUCH_HEIGHT` of the floor - after :data:`OFF_SAMPLES` samples without (the foot was
  up). The moment the sole meets the floor, not when it has taken the weight: the plan lands
  a foot at rest and shifts the weight onto it afterwards (a soft contact carries next to
  nothing until then). ``timing_error_ms_max``: the largest
  ``|contact - planned|``; ``placement_error_mm_max``: the largest distance between where the
  foot landed relative to the other foot (its ankle over the floor, in the other foot's frame,
  :data:`SETTLE_S` after the contact) and where the plan put it relative to the other foot.
  Relative, as the plan defines a step: a robot that slid a little earlier still places its
  feet right.
- **Yaw drift** (``yaw_drift_deg``): the torso's turn since the start less the plan's, the
  largest in magnitude over the upright samples, signed (counter-clockwise positive).

Times in seconds; the world frame is the engine's (z-up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dancebench.common import balance
from dancebench.robots import kinematics

MATCH_WINDOW_S = 0.15  #: [s] a contact this close to a planned touchdown is its touchdown
TOUCH_FRACTION = 0.005  #: of the weight: a foot pressing more is touching the floor
TOUCH_HEIGHT = 0.0005  #: [m] a sole this close to the floor is touching it
OFF_SAMPLES = 3  #: samples a foot must have been off the floor before a touchdown
SETTLE_S = 0.05  #: [s] where a foot landed is read this long after its contact
_FEET = ("left", "right")


@dataclass(frozen=True)
class StepSchedule:
    """The plan as the measures need it.

    Attributes:
        support: Planned support code per trajectory sample (T,) (bit 1: left foot down,
            bit 2: right).
        touchdowns: ``(foot, land_s, (dx, dy, dtheta))`` of each planned step: the foot that
            lands, when [s], and where relative to the other foot (its frame) [m, m, rad].
        base_yaw: The torso's planned yaw per sample (T,) [rad].
    """

    support: np.ndarray
    touchdowns: tuple = field(default_factory=tuple)
    base_yaw: np.ndarray | None = None


def standing_schedule(n: int) -> StepSchedule:
    """The schedule of a dance that never lifts a foot or turns (``n`` samples)."""
    return StepSchedule(np.full(n, 3, dtype=int), (), np.zeros(n))


def yaw_of(rotation: np.ndarray) -> np.ndarray:
    """Heading (T,) [rad] of rotations (T, 3, 3): the angle of their x axis over the floor."""
    return np.arctan2(rotation[:, 1, 0], rotation[:, 0, 0])


def yaw_drift_deg(recording, schedule: StepSchedule | None, upright: int) -> float | None:
    """The largest (signed) turn of the torso over the first ``upright`` samples that the
    plan did not ask for [deg]."""
    if upright == 0:
        return None
    yaw = np.unwrap(yaw_of(recording.base_rotation[:upright]))
    planned = np.zeros(upright) if schedule is None or schedule.base_yaw is None \
        else np.unwrap(np.asarray(schedule.base_yaw, dtype=float)[:upright])  # fmt: skip
    drift = (yaw - yaw[0]) - (planned - planned[0])
    k = int(np.argmax(np.abs(drift)))
    return round(float(np.degrees(drift[k])), 6)


def _angles(recording):
    """(the recording's robot model, its reached angles: joint -> (T,) [rad])."""
    from dancebench.robots.registry import robot

    model = robot(getattr(recording, "robot", "nao"))  # the robot it was played with
    return model, dict(zip(model.joint_names, recording.q.T, strict=True))


def _foot_poses(recording) -> np.ndarray:
    """Each foot's world pose (T, 2, 3) (x, y, yaw) from the reached angles and base (the
    pose of the link its sole frame is on: NAO's ankle)."""
    model, angles = _angles(recording)
    poses = kinematics.link_poses(model, angles)
    out = np.zeros((len(recording.times), 2, 3))
    for j, link in enumerate(frame.parent for frame in model.fixed_frames):
        r = recording.base_rotation @ poses[link][0]
        p = recording.base_position + np.einsum("tij,tj->ti", recording.base_rotation,
                                                poses[link][1])  # fmt: skip
        out[:, j, :2], out[:, j, 2] = p[:, :2], yaw_of(r)
    return out


def _lowest_corner(recording) -> np.ndarray:
    """Height (T, 2) [m] of each sole's lowest corner over the floor, reached pose."""
    corners = kinematics.sole_corners(*_angles(recording))
    out = np.zeros((len(recording.times), 2))
    for j, name in enumerate(("LSole", "RSole")):
        z = recording.base_position[:, None, 2] + np.einsum(
            "tj,tkj->tk", recording.base_rotation[:, 2, :], corners[name])  # fmt: skip
        out[:, j] = z.min(axis=1)
    return out


def _relative(pose: np.ndarray, of: np.ndarray) -> np.ndarray:
    c, s = np.cos(of[2]), np.sin(of[2])
    d = pose[:2] - of[:2]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def step_measures(recording, schedule: StepSchedule, upright: int) -> dict:
    """``{"touchdowns", "timing_error_ms_max", "placement_error_mm_max"}`` of a dynamic
    recording against its plan (module docstring), over its first ``upright`` samples."""
    times = recording.times[:upright]
    out: dict[str, int | float | None] = {"touchdowns": 0, "timing_error_ms_max": None,
                                          "placement_error_mm_max": None}  # fmt: skip
    if upright < 2 or not schedule.touchdowns:
        return out
    weight = _angles(recording)[0].total_mass * balance.GRAVITY
    loaded = (recording.foot_force[:upright] > TOUCH_FRACTION * weight) \
        | (_lowest_corner(recording)[:upright] <= TOUCH_HEIGHT)  # fmt: skip
    rising = np.zeros_like(loaded)
    off = np.ones_like(loaded)
    for lag in range(1, OFF_SAMPLES + 1):
        off[lag:] &= ~loaded[:-lag]
    off[:OFF_SAMPLES] = False
    rising = loaded & off
    poses = _foot_poses(recording)[:upright]
    settle = max(1, int(round(SETTLE_S / max(float(np.median(np.diff(times))), 1e-9))))
    timing, placement = [], []
    for foot, land_s, step in schedule.touchdowns:
        j = _FEET.index(foot)
        near = np.flatnonzero(rising[:, j] & (np.abs(times - land_s) <= MATCH_WINDOW_S))
        if not len(near):
            continue
        k = int(near[np.argmin(np.abs(times[near] - land_s))])
        timing.append(abs(float(times[k]) - land_s))
        at = min(k + settle, upright - 1)
        landed = _relative(poses[at, j], poses[at, 1 - j])
        placement.append(float(np.linalg.norm(landed - np.asarray(step[:2], dtype=float))))
    if timing:
        out = {"touchdowns": len(timing),
               "timing_error_ms_max": round(1e3 * max(timing), 6),
               "placement_error_mm_max": round(1e3 * max(placement), 6)}  # fmt: skip
    return out


__all__ = ["MATCH_WINDOW_S", "OFF_SAMPLES", "SETTLE_S", "TOUCH_FRACTION",
           "TOUCH_HEIGHT", "StepSchedule", "standing_schedule", "step_measures",
           "yaw_drift_deg", "yaw_of"]  # fmt: skip
