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
- *foot slip*: the largest horizontal travel of a sole centre during one contact phase (of a
  stepping dance: while the plan has that foot in support);
- *yaw drift*: the torso's turn the plan did not ask for (:mod:`dancebench.measures.steps`,
  which also matches the planned touchdowns to the engine's contacts).

Frames measured: in dynamic mode the pose, limit and collision measures are taken over the
frames while upright (before the fall, ``frames_measured``); a robot down from the first frame
has none and those measures are None (n/a). In kinematic mode the pose measures compare the
commanded labels with the labels read from the engine's own frame positions (what the engine
does with the model), not the commanded angles read back through NAO's kinematics (which would
be 0 mm by construction).

Reached velocities beyond a limit by up to ``REACHED_VELOCITY_TOLERANCE`` are the engine's
constraint residual, not counted. A reached velocity beyond its limit at a frame whose commanded
velocity is within it is a *servo overshoot* (``velocity_overshoot_frames``): the servo, not the
dance, went too fast.

The engine-free balance of the commanded trajectory is
:func:`dancebench.retarget.kinematic_balance.kinematic_balance`.
"""

from __future__ import annotations

import numpy as np

from dancebench.common import balance
from dancebench.common.numbers import finite_min_mm, fraction, mm
from dancebench.measures.steps import standing_schedule, step_measures, yaw_drift_deg
from dancebench.retarget.limits import joint_limit_violations, velocity_violations
from dancebench.retarget.similarity import normalised_similarity, similarity
from dancebench.robots.kinematics import frame_positions, link_poses, sole_corners
from dancebench.robots.labels import MIDPOINTS, robot_points
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

CONTACT_FRACTION = balance.CONTACT_FRACTION  # of the weight: a foot carrying less is not in contact
COP_WINDOW_S = 0.03  # [s] centred moving average of the centre of pressure
CONTACT_HEIGHT = 0.002  # [m] dynamic mode: a sole this close to the floor is on it
# [rad] Engines enforce joint limits softly (constraint or penalty); a reached angle within this
# of a bound is the engine holding the limit, not a violation. Commanded angles: no tolerance.
REACHED_LIMIT_TOLERANCE = 0.01
# [rad/s] Likewise for reached velocities: DART's velocity constraints leave residuals of ~1e-8
# rad/s; 0.05 rad/s is about 1 % of NAO's velocity limits (4.2-9.5 rad/s).
REACHED_VELOCITY_TOLERANCE = 0.05
FEET = ("LSole", "RSole")


def _angles(q: np.ndarray, model: RobotModel = NAO) -> dict[str, np.ndarray]:
    return dict(zip(model.joint_names, np.asarray(q).T, strict=True))


def model_of(recording) -> RobotModel:
    """The :class:`~dancebench.robots.model.RobotModel` a recording was played with."""
    from dancebench.robots.registry import robot

    return robot(getattr(recording, "robot", "nao"))


def frame_labels(frames: np.ndarray, q_target: np.ndarray,
                 model: RobotModel = NAO) -> dict[str, np.ndarray]:  # fmt: skip
    """The body-model labels {label: (T, 3)} [m, torso frame] from frame positions (T, F, 3)
    in the robot's ``frame_names`` order (an engine's own readout).

    A label at a link's origin (every NAO label but LFOOT/RFOOT: a joint frame,
    :mod:`dancebench.robots.nao.labels`) is that frame. The foot points lie ahead on the sole,
    and the engines report no frame there: they are the engine's sole frame plus the
    point's distance ahead along the commanded foot's forward axis, made perpendicular to the
    engine's own link-to-sole direction (so a foot the engine tilts moves its point). Another
    label off its link's origin (OP3's hand on its forearm) is the engine's frame of the link
    plus the offset turned by the commanded link's rotation.
    """
    index = {name: k for k, name in enumerate(model.frame_names)}
    frame_of = {j.child: j.name for j in model.joints}
    commanded = link_poses(model, _angles(q_target, model))
    soles = {f.parent: f for f in model.fixed_frames}
    out = {}
    for label, (link, offset) in model.labels.items():
        origin = frames[:, index[frame_of[link]]]
        if link in soles and label.endswith("FOOT"):
            sole = frames[:, index[soles[link].name]]
            down = sole - origin
            down /= np.maximum(np.linalg.norm(down, axis=1, keepdims=True), 1e-12)
            forward = commanded[link][0][:, :, 0]
            forward = forward - np.sum(forward * down, axis=1, keepdims=True) * down
            forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-12)
            out[label] = sole + offset[0] * forward
        elif any(offset):
            out[label] = origin + commanded[link][0] @ np.asarray(offset)
        else:
            out[label] = origin
    for label, (a, b) in MIDPOINTS.items():
        out[label] = 0.5 * (out[a] + out[b])
    return out


def pose_measures(q_target: np.ndarray, q_reached: np.ndarray, frames=None,
                  model: RobotModel = NAO) -> dict:  # fmt: skip
    """Eq. 16 (mean and max over frames, mm), the normalised similarity (mean), and the mean
    joint-position error (mm) between target and reached poses of ``model``.

    ``frames`` (T, F, 3) [m], if given, are the reached frames as the engine reports them
    (kinematic mode): the reached labels and the position error are then measured on them,
    against the model's kinematics of the target angles. The normalised similarity's zero is
    the robot's neutral pose (NAO's: every joint at 0).
    """
    target = robot_points(model, _angles(q_target, model))
    reached = (robot_points(model, _angles(q_reached, model)) if frames is None
               else frame_labels(np.asarray(frames), q_target, model))  # fmt: skip
    neutral = robot_points(model, model.neutral)
    s = similarity(target, reached)
    normalised = normalised_similarity(target, reached, {k: v[0] for k, v in neutral.items()})
    if frames is None:
        error = np.mean([np.linalg.norm(target[k] - reached[k], axis=1) for k in target], axis=0)
    else:
        expected = frame_positions(model, _angles(q_target, model))
        error = np.mean(
            [np.linalg.norm(frames[:, i] - expected[name], axis=1)
             for i, name in enumerate(model.frame_names)], axis=0,
        )  # fmt: skip
    return {
        "eq16_mean_mm": {g: round(float(v.mean()), 6) for g, v in s.items()},
        "eq16_max_mm": {g: round(float(v.max()), 6) for g, v in s.items()},
        "normalised_mean": {g: round(float(np.mean(v[np.isfinite(v)])), 6) if
                            np.isfinite(v).any() else None for g, v in normalised.items()},
        "joint_position_error_mean_mm": mm(error.mean()),
        "joint_position_error_max_mm": mm(error.max()),
    }  # fmt: skip


def commanded_speed(times: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per frame and joint (T, 26) [rad/s]: the faster of the mean speeds over the sample
    intervals either side of the frame (0 for a single frame)."""
    if len(times) < 2:
        return np.zeros_like(q)
    speed = np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None]
    padded = np.vstack([speed[:1], speed, speed[-1:]])
    return np.maximum(padded[:-1], padded[1:])


def limit_measures(
    times: np.ndarray, q: np.ndarray, dq: np.ndarray | None = None, tolerance: float = 0.0,
    velocity_tolerance: float = 0.0, q_commanded: np.ndarray | None = None,
    model: RobotModel = NAO,
) -> dict:
    """Position and velocity limit violations of a joint trajectory (T, n) of ``model``.

    Velocities are the engine's (``dq``) when given, else finite differences of ``q``;
    position overshoots up to ``tolerance`` [rad] and velocity overshoots up to
    ``velocity_tolerance`` [rad/s] are not counted. With ``q_commanded`` (and ``dq``), a
    frame beyond a velocity limit whose commanded speed on that joint is within the limit
    counts as a servo overshoot (``velocity_overshoot_frames``).
    """
    angles = _angles(q, model)
    position = joint_limit_violations(angles, tolerance, robot=model)
    bad_frames = sorted({k for v in position for k in v.frames})
    worst = max(position, key=lambda v: v.worst, default=None)
    if dq is None:
        fast = velocity_violations(times, angles, robot=model)
        speed_frames = sorted({k for v in fast for k in v.intervals})
        worst_fast = max(fast, key=lambda v: v.peak - v.limit, default=None)
        worst_speed = (
            None if worst_fast is None else (worst_fast.joint, worst_fast.peak - worst_fast.limit)
        )
    else:
        limits = np.array([model.limits()[name][2] for name in model.joint_names])
        excess = np.abs(dq) - limits
        beyond = excess > velocity_tolerance
        speed_frames = sorted(np.flatnonzero(beyond.any(axis=1)).tolist())
        worst_speed = None
        if speed_frames:
            k, j = np.unravel_index(np.argmax(excess), excess.shape)
            worst_speed = (model.joint_names[j], float(excess[k, j]))
        if q_commanded is not None:
            asked = commanded_speed(times, np.asarray(q_commanded)) <= limits
            overshoot = (beyond & asked).any(axis=1)
            overshoot_frames = int(overshoot.sum())
    out = {
        "position_frames": len(bad_frames),
        "position_joints": sorted({v.joint for v in position}),
        "position_worst_joint": None if worst is None else worst.joint,
        "position_worst_rad": 0.0 if worst is None else round(worst.worst, 9),
        "velocity_frames": len(speed_frames),
        "velocity_worst_joint": None if worst_speed is None else worst_speed[0],
        "velocity_worst_rad_s": 0.0 if worst_speed is None else round(worst_speed[1], 9),
    }
    if dq is not None and q_commanded is not None:
        out["velocity_overshoot_frames"] = overshoot_frames
    return out


def collision_measures(times: np.ndarray, collisions) -> dict:
    """Self-collision frames, the pairs involved, and the deepest penetration."""
    hit = [k for k, found in enumerate(collisions) if found]
    pairs: dict[str, int] = {}
    depths: dict[str, float] = {}
    deepest = 0.0
    for found in collisions:
        for a, b, depth in found:
            key = f"{a}|{b}"
            pairs[key] = pairs.get(key, 0) + 1
            depths[key] = max(depths.get(key, 0.0), depth)
            deepest = max(deepest, depth)
    return {
        "frames": len(hit),
        "fraction": round(len(hit) / len(collisions), 6) if len(collisions) else None,
        "first_s": None if not hit else round(float(times[hit[0]]), 6),
        "pairs": dict(sorted(pairs.items())),
        "pair_depth_mm": {k: mm(v) for k, v in sorted(depths.items())},
        "max_depth_mm": mm(deepest),
    }


def _world_soles(recording, model: RobotModel = NAO):
    """Sole corners (T, 2, 4, 3) and centres (T, 2, 3) in the world, from the reached pose."""
    q = _angles(recording.q, model)
    corners_torso = sole_corners(model, q)
    poses = link_poses(model, q)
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


def feet_in_contact(foot_force: np.ndarray, corners: np.ndarray, window: int,
                    mass: float = NAO.total_mass) -> np.ndarray:  # fmt: skip
    """Which feet are on the floor (T, 2) bool, from the normal forces (T, 2) [N] and the
    sole corners in the world (T, 2, 4, 3) [m] of a robot of ``mass`` [kg] (see the module
    docstring)."""
    weight = mass * balance.GRAVITY
    loaded = balance.smooth(foot_force, window) > CONTACT_FRACTION * weight
    return loaded | (corners[..., 2].min(axis=2) <= CONTACT_HEIGHT)


def dynamic_balance(recording, schedule=None) -> dict:
    """Balance measures of a dynamic-mode recording (see the module docstring); with the
    plan's ``schedule`` (:class:`dancebench.measures.steps.StepSchedule`) a foot's slip counts
    only while it is in planned support, and the yaw drift is taken against the plan's turn."""
    times = recording.times
    if len(times) == 0:
        return {"frames": 0}
    model = model_of(recording)
    weight = model.total_mass * balance.GRAVITY
    corners, centres = _world_soles(recording, model)
    window = smoothing_window(times)
    in_contact = feet_in_contact(recording.foot_force, corners, window, model.total_mass)
    # Standing height: the torso over the floor when the first commanded pose stands on it.
    first = sole_corners(model, _angles(recording.q_commanded[:1], model))
    standing = -min(float(c[..., 2].min()) for c in first.values())
    fall = balance.fall_index(recording.base_rotation, recording.base_position[:, 2], standing)
    upright = slice(0, len(times) if fall is None else fall)
    polygons = balance.support_polygons(corners[upright], in_contact[upright])
    cop = balance.smooth(recording.cop[upright], window)
    com_margin = balance.margins(recording.com[upright, :2], polygons)
    cop_margin = balance.margins(cop[:, :2], polygons)
    planted = in_contact[upright]
    if schedule is not None:
        planned = np.asarray(schedule.support)[upright]
        planted = planted & np.stack([(planned & 1) > 0, (planned & 2) > 0], axis=1)
    slip = balance.foot_slip(centres[upright], planted)
    total_force = recording.foot_force.sum(axis=1) + recording.other_force
    return {
        "fell": fall is not None,
        "fall_time_s": None if fall is None else round(float(times[fall]), 6),
        "com_margin_min_mm": finite_min_mm(com_margin),
        "com_outside_fraction": fraction(com_margin < 0),
        "cop_margin_min_mm": finite_min_mm(cop_margin[np.isfinite(cop[:, 0])]),
        "cop_margin_min_s": _time_of_min(times[upright], cop_margin, np.isfinite(cop[:, 0])),
        "cop_outside_fraction": fraction(~(cop_margin >= 0)),
        "foot_slip_max_mm": {
            side: mm(slip[k]) if upright.stop else None
            for k, side in enumerate(("left", "right"))
        },
        "double_support_fraction": fraction(in_contact[upright].all(axis=1)),
        "floor_force_mean_N": round(float(total_force.mean()), 6),
        "weight_N": round(weight, 6),
        "torso_tilt_max_rad": round(float(balance.torso_tilt(recording.base_rotation).max()), 9),
        "yaw_drift_deg": yaw_drift_deg(recording, schedule, upright.stop),
    }


def _time_of_min(times: np.ndarray, margin: np.ndarray, valid: np.ndarray) -> float | None:
    """[s] the frame of the smallest finite ``margin`` among ``valid`` frames (the one
    ``finite_min_mm`` reports), None without one: where a report looks for the cause."""
    candidates = valid & np.isfinite(margin)
    if not candidates.any():
        return None
    k = np.flatnonzero(candidates)[int(np.argmin(margin[candidates]))]
    return round(float(times[k]), 6)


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


def upright_frames(recording) -> int:
    """Frames measured: all in kinematic mode; in dynamic mode those before the fall."""
    if recording.mode != "dynamic" or not len(recording.times):
        return len(recording.times)
    model = model_of(recording)
    first = sole_corners(model, _angles(recording.q_commanded[:1], model))
    standing = -min(float(c[..., 2].min()) for c in first.values())
    fall = balance.fall_index(recording.base_rotation, recording.base_position[:, 2], standing)
    return len(recording.times) if fall is None else fall


def measures(recording, schedule=None) -> dict:
    """Every measure of one recording, without the timings (see :func:`timing`); ``schedule``:
    the step plan the dance was made with (:class:`dancebench.measures.steps.StepSchedule`;
    None: a dance that neither steps nor turns).

    Pose, limit and collision measures are over the upright frames (``frames_measured``);
    None when there is none (a robot down from the first frame).
    """
    n = upright_frames(recording)
    model = model_of(recording)
    times, q_cmd, q = recording.times[:n], recording.q_commanded[:n], recording.q[:n]
    dynamic = recording.mode == "dynamic"
    out = {
        "frames": int(len(recording.times)),
        "frames_measured": int(n),
        "error": recording.error,
        "pose": pose_measures(q_cmd, q, None if dynamic else recording.frames[:n],
                              model) if n else None,
        "limits_commanded": limit_measures(times, q_cmd, model=model) if n else None,
        "limits_reached": limit_measures(
            times, q, recording.dq[:n] if dynamic else None, REACHED_LIMIT_TOLERANCE,
            REACHED_VELOCITY_TOLERANCE, q_cmd if dynamic else None, model,
        ) if n else None,
        "self_collisions": collision_measures(times, recording.self_collisions[:n]),
    }  # fmt: skip
    if dynamic:
        out["stopped_after_fall_s"] = recording.stopped_after_fall_s
        out["balance"] = dynamic_balance(recording, schedule)
        out["steps"] = step_measures(recording, schedule or standing_schedule(
            len(recording.times)), n)  # fmt: skip
    return out
