"""The plan in time: each sole's path, the support polygon, and the ZMP reference through the
support feet.

Swing (each step): the sole stays flat; it rises over the first :data:`SWING_RAMP_S` (at most
half the swing) as the first half of ``height * 16 s^2 (1 - s)^2`` (at rest vertically at
the lift, 41 % up after 40 % of the ramp), stays at its height, and comes down the same way
over the last ramp; it moves over the floor - position and yaw - along a minimum-jerk blend
from 40 % into the first ramp to 40 % before the end of the last, so it leaves and meets the
floor vertically, clear of it before it travels. A 0.25 s swing is one ``16 s^2 (1 - s)^2``
bump; a long one (a foot held up for seconds) still touches down within a ramp's time. (A
minimum-jerk rise, not accelerating at the lift, was tried: it clears the floor later, and
the checks fell back on two of four clips.)

ZMP reference (Kajita's: through the support feet): during a single support, on the support
foot's *ZMP point*, :data:`ZMP_FORWARD` ahead of its ankle and :data:`ZMP_INWARD` inboard of
its line (inside the sole by 23 mm or more everywhere: the sole runs 47 mm back, 110 forward,
38 in and 50 out of the ankle; no sole is loaded outboard of its ankle, where a compliant
contact lets it pivot, and the torso sways no further than it must, so the swing leg keeps
its ankle's roll range); during a double
support it moves between the two feet's points by a minimum-jerk blend - straight to the next
support foot when the double support is shorter than two :data:`SHIFT_S`, else to the
midpoint and, :data:`SHIFT_S` before the next lift, on to the next support foot - so it stays
inside the hull of both soles, transfers included. It starts and ends at the midpoint. (Held
on the support foot 30 ms before each lift and after each touchdown instead, the transfer
squeezed into the rest of a 0.1 s double support set NAO ringing at 12 Hz in PyBullet.)

Times in seconds; world frame z-up, the floor z = 0; poses (x, y, yaw) [m, m, rad].
"""

from __future__ import annotations

import numpy as np

from dancebench.stepping.footsteps import compose
from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot

ZMP_FORWARD = NAO_STEPPING.zmp_forward  #: [m] NAO's ZMP point of a support foot, ahead of its ankle
ZMP_INWARD = NAO_STEPPING.zmp_inward  #: [m] ... and inboard of the ankle's line (7 mm)
SHIFT_S = 0.30  #: [s] a weight transfer's longest duration (shorter double supports: all)
SWING_RAMP_S = 0.15  #: [s] a swing foot rises and comes down over this (at most half the swing)


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """``10 s^3 - 15 s^4 + 6 s^5`` on [0, 1], clipped: 0 to 1 at rest at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def lift_profile(s: np.ndarray) -> np.ndarray:
    """The swing's height over its apex, ``16 s^2 (1 - s)^2`` (0 outside [0, 1])."""
    s = np.asarray(s, dtype=float)
    inside = (s > 0.0) & (s < 1.0)
    return np.where(inside, 16.0 * s * s * (1.0 - s) ** 2, 0.0)


def swing_profile(t: np.ndarray, lift_s: float, land_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The swing's height over its apex (0..1) and its travel (0..1) at times ``t`` [s]
    (module docstring)."""
    ramp = min(SWING_RAMP_S, 0.5 * (land_s - lift_s))
    rise = np.clip((t - lift_s) / ramp, 0.0, 1.0)
    fall = np.clip((land_s - t) / ramp, 0.0, 1.0)
    height = np.minimum(lift_profile(0.5 * rise), lift_profile(0.5 * fall))
    height = np.where((rise >= 1.0) & (fall >= 1.0), 1.0, height)
    start, stop = lift_s + 0.4 * ramp, land_s - 0.4 * ramp
    travel = minimum_jerk((t - start) / max(stop - start, 1e-9))
    return height, travel


def foot_tracks(plan, times: np.ndarray) -> dict[str, np.ndarray]:
    """Each sole's world pose over ``times`` (T,) [s]: ``{"left", "right": (T, 4)}`` as
    (x, y, z, yaw) [m, m, m, rad] of the sole frame (the ankle's projection on the sole)."""
    times = np.asarray(times, dtype=float)
    out = {}
    for foot in ("left", "right"):
        track = np.tile(np.append(np.asarray(plan.start[foot])[:2], [0.0, plan.start[foot][2]]),
                        (len(times), 1))  # fmt: skip
        for step in (s for s in plan.steps if s.foot == foot):
            begin, end = np.asarray(step.start), np.asarray(step.end)
            during = (times > step.lift_s) & (times < step.land_s)
            t = times[during]
            height, blend = swing_profile(t, step.lift_s, step.land_s)
            track[during, 0:2] = begin[:2] + (end[:2] - begin[:2]) * blend[:, None]
            track[during, 2] = step.height_m * height
            track[during, 3] = begin[2] + (end[2] - begin[2]) * blend
            after = times >= step.land_s
            track[after, 0:2], track[after, 2], track[after, 3] = end[:2], 0.0, end[2]
        out[foot] = track
    return out


def zmp_point(pose: np.ndarray, foot: str, robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:
    """The ZMP point (2,) [m] of the ``foot`` ("left", "right") supporting at ``pose``
    (another robot's: where NAO's is on its sole, :mod:`dancebench.stepping.robot`)."""
    inward = -robot.zmp_inward if foot == "left" else robot.zmp_inward
    return compose(np.asarray(pose, dtype=float),
                   np.array([robot.zmp_forward, inward, 0.0]))[:2]  # fmt: skip


def zmp_reference(plan, times: np.ndarray, tracks: dict,
                  robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:  # fmt: skip
    """The ZMP reference (T, 2) [m] of the module docstring, at ``times`` (T,) [s], given the
    feet's :func:`foot_tracks`."""
    times = np.asarray(times, dtype=float)
    poses = {f: tracks[f][:, [0, 1, 3]] for f in tracks}

    def point(foot, t):
        k = int(np.clip(np.searchsorted(times, t), 0, len(times) - 1))
        return zmp_point(poses[foot][k], foot, robot)

    def middle(t):
        return 0.5 * (point("left", t) + point("right", t))

    # (time, point) knots the reference passes through; held in between single supports
    knots = [(float(times[0]), middle(times[0]))]
    previous_land = float(times[0])
    for step in plan.steps:
        support = "right" if step.foot == "left" else "left"
        target = point(support, step.lift_s)
        gap = step.lift_s - previous_land
        if gap >= 2 * SHIFT_S:
            knots.append((previous_land + SHIFT_S, middle(previous_land + SHIFT_S)))
            knots.append((step.lift_s - SHIFT_S, middle(step.lift_s - SHIFT_S)))
        knots.append((step.lift_s, target))
        knots.append((step.land_s, target))
        previous_land = step.land_s
    end = float(times[-1])
    if end - previous_land > SHIFT_S:
        knots.append((previous_land + SHIFT_S, middle(end)))
    knots.append((end, middle(end)))
    out = np.empty((len(times), 2))
    knot_t = np.array([k[0] for k in knots])
    knot_p = np.array([k[1] for k in knots])
    k = np.clip(np.searchsorted(knot_t, times, side="right") - 1, 0, len(knots) - 2)
    span = np.maximum(knot_t[k + 1] - knot_t[k], 1e-12)
    blend = minimum_jerk((times - knot_t[k]) / span)
    out[:] = knot_p[k] + (knot_p[k + 1] - knot_p[k]) * blend[:, None]
    return out


def support_polygons(plan, times: np.ndarray, tracks: dict,
                     robot: SteppingRobot = NAO_STEPPING) -> list[np.ndarray]:  # fmt: skip
    """The planned support polygon (convex hull of the soles in support) at each time."""
    from dancebench.common.balance import support_polygons as hulls

    support = plan.support_at(times)
    corners = np.zeros((len(times), 2, 4, 3))
    for j, foot in enumerate(("left", "right")):
        poses = tracks[foot][:, [0, 1, 3]]
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        local = robot.outlines[foot]
        corners[:, j, :, 0] = poses[:, :1] + c[:, None] * local[:, 0] - s[:, None] * local[:, 1]
        corners[:, j, :, 1] = poses[:, 1:2] + s[:, None] * local[:, 0] + c[:, None] * local[:, 1]
    contact = np.stack([(support & 1) > 0, (support & 2) > 0], axis=1)
    return hulls(corners, contact)


__all__ = ["SHIFT_S", "SWING_RAMP_S", "ZMP_FORWARD", "ZMP_INWARD", "foot_tracks",
           "lift_profile", "minimum_jerk", "support_polygons", "swing_profile", "zmp_point",
           "zmp_reference"]  # fmt: skip
