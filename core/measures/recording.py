"""The measures of one backend run: similarity, joint limits, self-collisions, balance.

Input is a replay recording (:class:`dancebench.backends.replay.Recording`: plain arrays); output is
plain JSON-ready data whose names carry their units (``_mm``, ``_rad``, ``_s``, ``_N``).
README.md documents every field. Pure functions: no engine is touched here.

Balance definitions (dynamic mode):

- a foot is *in contact* when its normal floor force, averaged over ``COP_WINDOW_S``, exceeds
  ``CONTACT_FRACTION`` (2 %) of the robot's weight, or when its sole's lowest corner is within
  ``CONTACT_HEIGHT`` (2 mm) of the floor: rigid-contact engines drop a loaded foot's contacts
  for single steps, and split a double-support load between the feet arbitrarily (DART may put
  nearly all of it on one foot of a robot standing on both); the *support polygon* is the
  convex hull of the sole corners of the feet in contact (none: every point is outside);
- *margins* are signed distances of the CoM ground projection and of the centre of pressure
  (smoothed over ``COP_WINDOW_S``) to the polygon's edge: positive inside;
- *fallen*: torso tilt beyond 50 deg or torso height below 60 % of its first value
  (:mod:`dancebench.common.balance`); margins and slip are taken over the frames before the fall;
- *foot slip*: the largest horizontal travel of a sole centre during one contact phase.

The engine-free balance of the commanded trajectory is
:func:`dancebench.retarget.kinematic_balance.kinematic_balance`.
"""

from __future__ import annotations

import numpy as np

from dancebench.common import balance
from dancebench.common.numbers import finite_min_mm, fraction, mm
from dancebench.retarget.limits import joint_limit_violations, velocity_violations
from dancebench.retarget.similarity import normalised_similarity, similarity
from dancebench.robots import nao
from dancebench.robots.nao.kinematics import link_poses, sole_corners
from dancebench.robots.nao.labels import robot_points

CONTACT_FRACTION = 0.02  # of the weight: a foot carrying less is not in contact
COP_WINDOW_S = 0.03  # [s] centred moving average of the centre of pressure
CONTACT_HEIGHT = 0.002  # [m] dynamic mode: a sole this close to the floor is on it
# [rad] Engines enforce joint limits softly (constraint or penalty); a reached angle within this
# of a bound is the engine holding the limit, not a violation. Commanded angles: no tolerance.
REACHED_LIMIT_TOLERANCE = 0.01
FEET = ("LSole", "RSole")


def _angles(q: np.ndarray) -> dict[str, np.ndarray]:
    return dict(zip(nao.JOINT_NAMES, np.asarray(q).T, strict=True))


def pose_measures(q_target: np.ndarray, q_reached: np.ndarray, frames=None) -> dict:
    """Eq. 16 (mean and max over frames, mm), the normalised similarity (mean), and the mean
    joint-position error (mm) between target and reached poses.

    ``frames`` (T, 28, 3) [m], if given, are the reached frames as the engine reports them
    (kinematic mode); the position error is then measured on them, against NAO's kinematics.
    """
    target, reached = robot_points(_angles(q_target)), robot_points(_angles(q_reached))
    neutral = robot_points({})
    s = similarity(target, reached)
    normalised = normalised_similarity(target, reached, {k: v[0] for k, v in neutral.items()})
    if frames is None:
        error = np.mean([np.linalg.norm(target[k] - reached[k], axis=1) for k in target], axis=0)
    else:
        from dancebench.robots.nao.kinematics import frame_positions

        expected = frame_positions(_angles(q_target))
        error = np.mean(
            [np.linalg.norm(frames[:, i] - expected[name], axis=1)
             for i, name in enumerate(nao.FRAME_NAMES)], axis=0,
        )  # fmt: skip
    return {
        "eq16_mean_mm": {g: round(float(v.mean()), 6) for g, v in s.items()},
        "eq16_max_mm": {g: round(float(v.max()), 6) for g, v in s.items()},
        "normalised_mean": {g: round(float(np.mean(v[np.isfinite(v)])), 6) if
                            np.isfinite(v).any() else None for g, v in normalised.items()},
        "joint_position_error_mean_mm": mm(error.mean()),
        "joint_position_error_max_mm": mm(error.max()),
    }  # fmt: skip


def limit_measures(
    times: np.ndarray, q: np.ndarray, dq: np.ndarray | None = None, tolerance: float = 0.0
) -> dict:
    """Position and velocity limit violations of a joint trajectory (T, 26).

    Velocities are the engine's (``dq``) when given, else finite differences of ``q``;
    position overshoots up to ``tolerance`` [rad] are not counted.
    """
    angles = _angles(q)
    position = joint_limit_violations(angles, tolerance)
    bad_frames = sorted({k for v in position for k in v.frames})
    worst = max(position, key=lambda v: v.worst, default=None)
    if dq is None:
        fast = velocity_violations(times, angles)
        speed_frames = sorted({k for v in fast for k in v.intervals})
        worst_fast = max(fast, key=lambda v: v.peak - v.limit, default=None)
        worst_speed = (
            None if worst_fast is None else (worst_fast.joint, worst_fast.peak - worst_fast.limit)
        )
    else:
        limits = np.array([nao.limits()[name][2] for name in nao.JOINT_NAMES])
        excess = np.abs(dq) - limits
        speed_frames = sorted(np.flatnonzero((excess > 0).any(axis=1)).tolist())
        worst_speed = None
        if speed_frames:
            k, j = np.unravel_index(np.argmax(excess), excess.shape)
            worst_speed = (nao.JOINT_NAMES[j], float(excess[k, j]))
    return {
        "position_frames": len(bad_frames),
        "position_joints": sorted({v.joint for v in position}),
        "position_worst_joint": None if worst is None else worst.joint,
        "position_worst_rad": 0.0 if worst is None else round(worst.worst, 9),
        "velocity_frames": len(speed_frames),
        "velocity_worst_joint": None if worst_speed is None else worst_speed[0],
        "velocity_worst_rad_s": 0.0 if worst_speed is None else round(worst_speed[1], 9),
    }


def collision_measures(times: np.ndarray, collisions) -> dict:
    """Self-collision frames, the pairs involved, and the deepest penetration."""
    hit = [k for k, found in enumerate(collisions) if found]
    pairs: dict[str, int] = {}
    deepest = 0.0
    for found in collisions:
        for a, b, depth in found:
            key = f"{a}|{b}"
            pairs[key] = pairs.get(key, 0) + 1
            deepest = max(deepest, depth)
    return {
        "frames": len(hit),
        "fraction": round(len(hit) / max(len(collisions), 1), 6),
        "first_s": None if not hit else round(float(times[hit[0]]), 6),
        "pairs": dict(sorted(pairs.items())),
        "max_depth_mm": mm(deepest),
    }


def _world_soles(recording):
    """Sole corners (T, 2, 4, 3) and centres (T, 2, 3) in the world, from the reached pose."""
    q = _angles(recording.q)
    corners_torso = sole_corners(q)
    poses = link_poses(q)
    r, p = recording.base_rotation, recording.base_position
    corners = np.stack(
        [p[:, None, :] + np.einsum("tij,tkj->tki", r, corners_torso[f]) for f in FEET], axis=1
    )
    centres = np.stack([p + np.einsum("tij,tj->ti", r, poses[f][1]) for f in FEET], axis=1)
    return corners, centres


def smoothing_window(times: np.ndarray) -> int:
    """Samples in ``COP_WINDOW_S`` at the rate of ``times`` [s] (at least 1)."""
    if len(times) < 2:
        return 1
    return max(1, int(round(COP_WINDOW_S / max(float(np.median(np.diff(times))), 1e-9))))


def feet_in_contact(foot_force: np.ndarray, corners: np.ndarray, window: int) -> np.ndarray:
    """Which feet are on the floor (T, 2) bool, from the normal forces (T, 2) [N] and the
    sole corners in the world (T, 2, 4, 3) [m] (see the module docstring)."""
    weight = nao.total_mass() * balance.GRAVITY
    loaded = balance.smooth(foot_force, window) > CONTACT_FRACTION * weight
    return loaded | (corners[..., 2].min(axis=2) <= CONTACT_HEIGHT)


def dynamic_balance(recording) -> dict:
    """Balance measures of a dynamic-mode recording (see the module docstring)."""
    times = recording.times
    if len(times) == 0:
        return {"frames": 0}
    weight = nao.total_mass() * balance.GRAVITY
    corners, centres = _world_soles(recording)
    window = smoothing_window(times)
    in_contact = feet_in_contact(recording.foot_force, corners, window)
    # Standing height: the torso over the floor when the first commanded pose stands on it.
    first = sole_corners(_angles(recording.q_commanded[:1]))
    standing = -min(float(c[..., 2].min()) for c in first.values())
    fall = balance.fall_index(recording.base_rotation, recording.base_position[:, 2], standing)
    upright = slice(0, len(times) if fall is None else fall)
    polygons = balance.support_polygons(corners[upright], in_contact[upright])
    cop = balance.smooth(recording.cop[upright], window)
    com_margin = balance.margins(recording.com[upright, :2], polygons)
    cop_margin = balance.margins(cop[:, :2], polygons)
    slip = balance.foot_slip(centres[upright], in_contact[upright])
    total_force = recording.foot_force.sum(axis=1) + recording.other_force
    return {
        "fell": fall is not None,
        "fall_time_s": None if fall is None else round(float(times[fall]), 6),
        "com_margin_min_mm": finite_min_mm(com_margin),
        "com_outside_fraction": fraction(com_margin < 0),
        "cop_margin_min_mm": finite_min_mm(cop_margin[np.isfinite(cop[:, 0])]),
        "cop_outside_fraction": fraction(~(cop_margin >= 0)),
        "foot_slip_max_mm": {
            side: mm(slip[k]) if upright.stop else None
            for k, side in enumerate(("left", "right"))
        },
        "double_support_fraction": fraction(in_contact[upright].all(axis=1)),
        "floor_force_mean_N": round(float(total_force.mean()), 6),
        "weight_N": round(weight, 6),
        "torso_tilt_max_rad": round(float(balance.torso_tilt(recording.base_rotation).max()), 9),
    }


def timing(recording) -> dict:
    """Wall times and speeds; kept apart because they differ from run to run."""
    simulated = recording.n_steps * recording.settings.get("timestep_s", 0.0)
    loop = recording.loop_seconds
    return {
        "step_s": round(recording.step_seconds, 6),
        "harness_s": round(recording.other_seconds, 6),
        "collision_check_s": round(recording.collision_seconds, 6),
        "loop_s": round(loop, 6),
        "steps": recording.n_steps,
        "steps_per_s": round(recording.n_steps / loop, 3)
        if loop > 0 and recording.n_steps
        else None,
        "real_time_factor": round(simulated / loop, 6) if loop > 0 and simulated else None,
        "frames_per_s": round(len(recording.times) / loop, 3) if loop > 0 else None,
    }


def measures(recording) -> dict:
    """Every measure of one recording, without the timings (see :func:`timing`)."""
    out = {
        "frames": int(len(recording.times)),
        "error": recording.error,
        "pose": pose_measures(
            recording.q_commanded,
            recording.q,
            recording.frames if recording.mode == "kinematic" else None,
        ) if len(recording.times) else None,
        "limits_commanded": limit_measures(recording.times, recording.q_commanded),
        "limits_reached": limit_measures(
            recording.times, recording.q, recording.dq if recording.mode == "dynamic" else None,
            REACHED_LIMIT_TOLERANCE,
        ),
        "self_collisions": collision_measures(recording.times, recording.self_collisions),
    }  # fmt: skip
    if recording.mode == "dynamic":
        out["balance"] = dynamic_balance(recording)
    return out
