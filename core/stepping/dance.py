"""The stepping dance: the refined dance with feet - NAO shifts its weight and steps at the beat
like the dancer, balanced by the ZMP.

1. The step plan (:mod:`.plan`) from the human's support per metrical class, each sole's path
   and the ZMP reference through the support feet (:mod:`.swing`).
2. The upper body (arms, head) of the eq. 16-optimal retargeting, by sine interpolation on
   the beat grid as :mod:`dancebench.retarget.trajectory` plays any key-poses.
3. The torso's height: the adapted key-poses' (the waist over the lower ankle, at NAO's
   segment lengths), on the beat grid, within :data:`TORSO_RANGE`; its bounce around the mean
   scaled down as a whole where needed to stay within :data:`VERTICAL_ACCELERATION` (a CoM
   falling at a fraction of g unloads the soles by that fraction).
4. The CoM from the ZMP reference by preview control (:mod:`.preview`, Kajita 2003) for the
   CoM's mean height, then the whole-body solve (:mod:`.whole_body`) per sample: the soles
   exactly on their paths, the CoM on its path, the torso at its height, pitched 0 and rolled
   :data:`TORSO_LEAN` toward a lone support foot (:func:`torso_lean`). Upright, NAO's stance
   hip roll motor (3.35 N m) must hold the upper body hanging beside it and was measured at
   75-124 % of its limit in single support on the bundled clips, its saturation rolling the
   sole onto its edge in the engines; leaning 0.2 rad puts the upper body over the stance hip
   (:mod:`.leg_effort`, which the check applies).
5. The dynamics filter (Kajita et al. 2003, sec. 4; :data:`FILTER_ROUNDS` rounds): the whole
   body's ZMP (multibody, :func:`dancebench.robots.nao.momentum.multibody_zmp`: the arms'
   and legs' angular momentum and the vertical motion included) of the solved motion is
   compared with the reference, preview control turns the error into a CoM correction, and
   the body is solved again. The cart-table model's error is what is corrected, not ignored;
   it is smoothed over :data:`ERROR_SMOOTH_S` first (the CoM cannot usefully follow faster).

The world frame is the engines': the torso starts at the origin, yaw 0 (``Backend.reset``
stands the robot there), the floor is z = 0. Angles in radians, positions in metres, times in
seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dancebench.common.balance import GRAVITY
from dancebench.retarget.trajectory import DEFAULT_RATE_HZ, build_trajectory
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.nao.momentum import com_and_angular_momentum, multibody_zmp
from dancebench.stepping import preview, swing, whole_body
from dancebench.stepping.plan import StepPlan, plan_steps
from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot

TORSO_HEIGHT = NAO_STEPPING.torso_height  #: [m] the torso origin's height in NAO's stance (0.305)
#: [m] its height stays within (0.28, 0.318) (straight legs: 0.333 m); another robot's:
#: :mod:`dancebench.stepping.robot`
TORSO_RANGE = NAO_STEPPING.torso_range
VERTICAL_ACCELERATION = 0.15 * GRAVITY  #: [m/s^2] largest vertical acceleration of the bounce
FILTER_ROUNDS = 2  #: dynamics-filter corrections after the first solve
UPDATE_ITERATIONS = 3  #: Newton steps of each re-solve (warm-started from the last one)
TORSO_LEAN = NAO_STEPPING.torso_lean  #: [rad] NAO's torso roll toward a lone support foot (0.2)
#: [m] *within reach* (the refinement's first attempt), the torso stays this far under
#: TORSO_RANGE's top less the lean's raise of the far hip, in every support: a dancer
#: standing tall leans the swing leg near straight at its lift and touchdown, which the
#: engines feel. Measured on the bundled salsa lead: PyBullet's CoP 0.5 mm from a sole's
#: edge 70 ms after a lift-off at the dancer's height, 5.0 / 8.2 / 9.0 mm with the ceiling
#: 0 / 3 / 5 mm under (MuJoCo 11-13, DART 16-21 mm throughout). A lower torso bends the
#: stance knees further, over their torque on some clips: there the refinement dances at the
#: dancer's height.
LEAN_REACH_MARGIN = 0.005
LEAN_SMOOTH_S = 0.3  #: [s] the lean's smoothing window (:func:`torso_lean`)
ERROR_SMOOTH_S = 0.05  #: [s] the dynamics filter's ZMP error smoothed over this first
SERVO_TAU_S = 0.005  #: [s] the engines' servo time constant (backends.fairness SERVO_TIME_CONSTANT)


@dataclass(frozen=True)
class SteppingDance:
    """The commanded stepping dance and what made it.

    Attributes:
        times: (T,) [s] at :data:`DEFAULT_RATE_HZ`.
        q: (T, n) [rad] joint angles, in the robot's joint order (NAO's: JOINT_NAMES).
        base_position, base_yaw: The torso's planned world position (T, 3) [m] and yaw (T,)
            [rad] (the engines' world: it starts at the origin, yaw 0).
        plan: The :class:`dancebench.stepping.plan.StepPlan`.
        tracks: Each sole's planned world pose (T, 4) (x, y, z, yaw).
        zmp_reference: (T, 2) [m] world.
        zmp: The solved motion's whole-body ZMP (T, 2) [m] world.
        com: Its CoM (T, 3) [m] world.
        ik_residual: Largest whole-body-solve residual per sample (T,) [m or rad] (a swing
            sole's orientation apart).
        swing_tilt: Largest orientation error of a swing sole per sample (T,) [rad].
        seconds: Wall time [s].
    """

    times: np.ndarray
    q: np.ndarray
    base_position: np.ndarray
    base_yaw: np.ndarray
    plan: StepPlan
    tracks: dict
    zmp_reference: np.ndarray
    zmp: np.ndarray
    com: np.ndarray
    ik_residual: np.ndarray
    swing_tilt: np.ndarray
    seconds: float
    robot: SteppingRobot = NAO_STEPPING  #: whose dance (``q`` in its joints' order)

    @property
    def angles(self) -> dict[str, np.ndarray]:
        return dict(zip(self.robot.model.joint_names, self.q.T, strict=True))


def torso_heights(points: dict, meter, duration_s: float, times: np.ndarray,
                  lift_m: float = 0.0, bounce: float = 1.0,
                  robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:  # fmt: skip
    """The torso's height (T,) [m] over the floor at ``times``: the bounce of the module
    docstring (step 3), from the adapted key-poses ``points`` (label -> (n, 3) [m], NAO's
    segment lengths, body frame z up): each one's waist over its lower ankle, plus NAO's hip
    offset under the torso and its ankle over the sole. A *taller stance* (the refinement's
    fallback) raises the mean by ``lift_m`` and keeps ``bounce`` of the motion around it,
    still within :data:`TORSO_RANGE`: straighter knees carry the body with less torque.
    Another ``robot``: its key-poses at its segment lengths, its hips, soles and range."""
    torso_range = robot.torso_range
    waist = np.asarray(points["CHIP"])[:, 2] - np.minimum(np.asarray(points["LANK"])[:, 2],
                                                         np.asarray(points["RANK"])[:, 2])
    per_class = waist + robot.hip_below_torso + robot.ankle_over_sole
    wanted = build_trajectory({"LHipPitch": per_class}, meter, duration_s)[1]["LHipPitch"]
    if len(wanted) != len(times):
        wanted = np.interp(times, np.arange(len(wanted)) / DEFAULT_RATE_HZ, wanted)
    wanted = np.clip(wanted, *torso_range)
    middle = float(np.mean(wanted))
    deviation = bounce * (wanted - middle)
    middle = min(middle + lift_m, torso_range[1])
    if len(times) > 2:
        acceleration = np.gradient(np.gradient(deviation, times), times)
        peak = float(np.max(np.abs(acceleration)))
        if peak > VERTICAL_ACCELERATION:
            deviation = deviation * (VERTICAL_ACCELERATION / peak)
    return np.clip(middle + deviation, *torso_range)


def _soles(tracks: dict) -> dict:
    return {"LSole": tracks["left"][:, :3], "RSole": tracks["right"][:, :3],
            "LSole_yaw": tracks["left"][:, 3], "RSole_yaw": tracks["right"][:, 3]}  # fmt: skip


def whole_body_zmp(times, q, base_position, base_yaw, base_roll=None,
                   model: RobotModel = NAO):  # fmt: skip
    """CoM (T, 3) [m] and whole-body ZMP (T, 2) [m] in the world of a floating-base motion
    of ``model`` (joint angles (T, n), torso position (T, 3), yaw (T,), roll (T,) or None for
    upright); NaN where the floor would carry under 2 % of the weight."""
    from dancebench.common.balance import CONTACT_FRACTION

    angles = dict(zip(model.joint_names, q.T, strict=True))
    com, momentum = com_and_angular_momentum(
        times, angles, None, base=(whole_body.base_rotations(base_yaw, base_roll), base_position),
        model=model)  # fmt: skip
    acceleration = np.gradient(np.gradient(com, times, axis=0), times, axis=0)
    rate = np.gradient(momentum, times, axis=0)
    return com, multibody_zmp(com, acceleration, rate, GRAVITY, CONTACT_FRACTION,
                              mass=model.total_mass)  # fmt: skip


def torso_lean(reference: np.ndarray, tracks: dict, lean: float | None = None,
               robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:  # fmt: skip
    """The torso's roll (T,) [rad]: ``lean`` toward the foot the ZMP reference is on, in
    proportion to how far across it is - the reference's offset from the two ZMP points'
    midpoint along the line between them, over half their distance, clipped to [-1, 1] -
    so it follows the weight transfers' minimum-jerk blends. Positive roll tips the torso's
    top toward its right (-y)."""
    lean = robot.torso_lean if lean is None else lean
    left = swing.zmp_point(tracks["left"][:, [0, 1, 3]].T, "left", robot).T
    right = swing.zmp_point(tracks["right"][:, [0, 1, 3]].T, "right", robot).T
    across = left - right
    half = np.maximum(0.5 * np.linalg.norm(across, axis=1), 1e-6)
    # (reference - midpoint) . (across / |across|) / half, |across| = 2 half
    offset = np.einsum("ti,ti->t", reference - 0.5 * (left + right), across)
    side = np.clip(offset / (2.0 * half * half), -1.0, 1.0)
    # two passes of a moving average over LEAN_SMOOTH_S: the lean's rate stays bounded
    # where a short double support moves the reference across in 0.1 s
    width = max(1, int(round(LEAN_SMOOTH_S * DEFAULT_RATE_HZ)))
    for _ in range(2):
        padded = np.concatenate([np.full(width, side[0]), side, np.full(width, side[-1])])
        side = np.convolve(padded, np.ones(width) / width, mode="same")[width:-width]
    return -lean * side


def _smoothed(values: np.ndarray, window_s: float) -> np.ndarray:
    """``values`` (T, ...) at :data:`DEFAULT_RATE_HZ` through two passes of a centred moving
    average ``window_s`` [s] wide, the ends held."""
    width = int(round(window_s * DEFAULT_RATE_HZ))
    if width < 2:
        return values
    out = np.asarray(values, dtype=float)
    kernel = np.ones(width) / width
    for _ in range(2):
        padded = np.concatenate([np.repeat(out[:1], width, axis=0), out,
                                 np.repeat(out[-1:], width, axis=0)])  # fmt: skip
        out = np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="same"), 0,
                                  padded)[width:-width]  # fmt: skip
    return out


def servo_lag(times: np.ndarray, values: np.ndarray, tau: float = SERVO_TAU_S) -> np.ndarray:
    """``values`` (T, ...) sampled at ``times`` as a first-order servo of time constant
    ``tau`` [s] follows them (the fairness protocol's servo, tracking the samples linearly
    interpolated: the exact response to a ramp between samples)."""
    values = np.asarray(values, dtype=float)
    times = np.asarray(times, dtype=float)
    if len(values) < 2:
        return values.copy()
    dt = np.diff(times)
    slope = np.diff(values, axis=0) / dt.reshape(-1, *([1] * (values.ndim - 1)))
    # y' = (r - y) / tau with r ramping by slope from values[k-1]: the lag e = y - r obeys
    # e[k] = d e[k-1] - (1 - d) tau slope[k], d = exp(-dt / tau), e[0] = 0
    error = np.zeros_like(values)
    if np.ptp(dt) <= 1e-12 * dt[0]:  # a regular grid: one linear filter over all samples
        from scipy.signal import lfilter

        decay = float(np.exp(-dt[0] / tau))
        error[1:] = lfilter([1.0], [1.0, -decay], -(1.0 - decay) * tau * slope, axis=0)
    else:
        decays = np.exp(-dt / tau)
        for k in range(1, len(values)):
            error[k] = decays[k - 1] * error[k - 1] - (1.0 - decays[k - 1]) * tau * slope[k - 1]
    return values + error


def executed_zmp(times, solution, model: RobotModel = NAO):
    """The CoM and whole-body ZMP (world) of the motion the engines' servos make of a solved
    motion: every joint, the torso's position and its yaw lagged by the protocol's first-order
    servo (:func:`servo_lag`). The dynamics filter corrects the ZMP of that motion: the arms'
    fast swings reach the engines 5 ms late, and their share of the ZMP with them."""
    roll = None if solution.base_roll is None else servo_lag(times, solution.base_roll)
    return whole_body_zmp(times, servo_lag(times, solution.q),
                          servo_lag(times, solution.base_position),
                          servo_lag(times, solution.base_yaw), roll, model)  # fmt: skip


def stepping_dance(keypose_angles: dict, points: dict, tga, meter, duration_s: float,
                   plan: StepPlan | None = None, stance: tuple[float, float] = (0.0, 1.0),
                   within_reach: bool = False,
                   robot: SteppingRobot = NAO_STEPPING) -> SteppingDance:  # fmt: skip
    """The stepping dance (module docstring).

    Args:
        keypose_angles: Joint -> (n_classes,) [rad]: the key-poses whose upper body is danced
            (the legs are the whole-body solve's).
        points: The adapted key-poses, label -> (n_classes, 3) [m] (the bounce).
        tga: The TGA representation, with its ``support``
            (:class:`dancebench.keyposes.support.MetricalSupport`).
        meter, duration_s: The beat grid and the dance's length [s].
        plan: The step plan (default :func:`dancebench.stepping.plan.plan_steps`'s).
        stance: ``(lift_m, bounce)`` of :func:`torso_heights` (default: the dancer's).
        within_reach: The torso under the lean's reach (:data:`LEAN_REACH_MARGIN`).
        robot: Who dances (default NAO; ``keypose_angles`` and ``points`` are its own).
    """
    begin = time.perf_counter()
    model = robot.model
    plan = plan_steps(meter, duration_s, tga.support, robot) if plan is None else plan
    times, upper_angles = build_trajectory(keypose_angles, meter, duration_s, robot=model)
    upper = np.stack([upper_angles[name] if name in upper_angles
                      else np.full(len(times), model.neutral.get(name, 0.0))
                      for name in model.joint_names], axis=1)  # fmt: skip
    tracks = swing.foot_tracks(plan, times)
    reference = swing.zmp_reference(plan, times, tracks, robot)
    torso_z = torso_heights(points, meter, duration_s, times, *stance, robot=robot)
    soles = _soles(tracks)
    # the CoM's height over the floor for the cart-table model: standing at the mean height
    standing = whole_body.solve(upper[:1], {k: v[:1] for k, v in soles.items()},
                                reference[:1], np.full(1, robot.torso_height), model=model)
    com_height = float(whole_body.world_state(standing.q, standing.base_position,
                                              standing.base_yaw, model=model)["com"][0, 2])
    dt = 1.0 / DEFAULT_RATE_HZ
    target = preview.track(reference, dt, com_height).position
    support = plan.support_at(times)
    in_air = np.stack([(support & 1) == 0, (support & 2) == 0], axis=1)
    roll = torso_lean(reference, tracks, robot=robot)
    # rolled by phi about its origin, the torso lifts one hip by its half spacing x sin(phi):
    # lowered by as much in a double support, that hip stays where upright it would be (a
    # leg near straight can still reach the floor); not in a single support, where that leg
    # swings and a lower torso would bend the stance knee further under the body's weight
    both = _smoothed((support == 3).astype(float), LEAN_SMOOTH_S)
    torso_z = torso_z - robot.hip_half_spacing * np.abs(np.sin(roll)) * both
    if within_reach:
        torso_z = np.minimum(torso_z, robot.torso_range[1] - LEAN_REACH_MARGIN * robot.scale
                             - robot.hip_half_spacing * np.abs(np.sin(roll)))  # fmt: skip
    solution = whole_body.solve(upper, soles, target, torso_z, in_air=in_air, torso_roll=roll,
                                model=model)  # fmt: skip
    com, zmp = executed_zmp(times, solution, model)
    for _ in range(FILTER_ROUNDS):
        error = _smoothed(np.nan_to_num(zmp - reference), ERROR_SMOOTH_S)
        target = target - preview.track(error, dt, com_height, start=np.zeros(2)).position
        solution = whole_body.solve(upper, soles, target, torso_z, start=solution,
                                    iterations=UPDATE_ITERATIONS, in_air=in_air,
                                    torso_roll=roll, model=model)  # fmt: skip
        com, zmp = executed_zmp(times, solution, model)
    assert solution.swing_tilt is not None  # whole_body.solve always measures it
    # the engines' world: the torso starts at the origin
    shift = np.append(solution.base_position[0, :2], 0.0)
    tracks = {f: track - np.append(shift, 0.0) for f, track in tracks.items()}
    return SteppingDance(times, solution.q, solution.base_position - shift, solution.base_yaw,
                         _shifted(plan, shift), tracks, reference - shift[:2],
                         zmp - shift[:2], com - shift, solution.residual,
                         solution.swing_tilt, time.perf_counter() - begin, robot)  # fmt: skip


def _shifted(plan: StepPlan, shift: np.ndarray) -> StepPlan:
    """``plan`` with its world poses moved by ``-shift`` (x, y)."""
    from dataclasses import replace

    def moved(pose):
        return None if pose is None else (pose[0] - shift[0], pose[1] - shift[1], pose[2])

    return replace(plan, start={f: moved(p) for f, p in plan.start.items()},
                   steps=tuple(replace(s, start=moved(s.start), end=moved(s.end),
                                       support=moved(s.support), wanted=moved(s.wanted))
                               for s in plan.steps))  # fmt: skip


__all__ = ["FILTER_ROUNDS", "LEAN_REACH_MARGIN", "LEAN_SMOOTH_S", "TORSO_HEIGHT", "TORSO_LEAN",
           "TORSO_RANGE",
           "SteppingDance", "stepping_dance", "torso_lean",
           "torso_heights", "whole_body_zmp"]  # fmt: skip
