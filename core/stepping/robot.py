"""What the stepping dance needs to know of a robot: its footstep range, its stance, the
torso's heights, the swing's limits and the ZMP points of its soles.

NAO's numbers are measured or NAOqi's (:data:`NAO_STEPPING`, each from the module that
explains it). Another robot's (:func:`stepping_robot`) are NAO's scaled by leg length: a
robot geometrically like NAO but ``k`` times its size steps ``k`` times as far, lifts its
foot ``k`` times as high and moves it ``k`` times as fast in the same beat, which keeps every
joint's angle and speed as NAO's are (the beat is the music's, not the robot's). Taken from
the robot's own description, not scaled: its stance (the neutral pose's feet), its soles,
its legs' joints and hips. Where its legs are not NAO's (no shared hip yaw-pitch motor),
the whole-body solve asks the torso's yaw to follow the feet
(:mod:`dancebench.stepping.whole_body`).

Metres, radians, seconds; the robot's root frame and the floor plane, z-up.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from dancebench.robots.kinematics import link_poses
from dancebench.robots.model import RobotModel


@dataclass(frozen=True)
class SteppingRobot:
    """The per-robot numbers of the stepping dance (module docstring).

    Attributes:
        model: The robot.
        leg_m: Hip to ankle, the leg straight [m].
        step_x, step_y, step_theta: The footstep range (:mod:`.footsteps`): forward [m],
            foot-to-foot sideways [m], largest turn [rad].
        stance_width: The feet's sideways distance at the start [m].
        swing_height: The swing height's range [m] (:mod:`.plan`).
        swing_speed, swing_lift_speed: Fastest a swing foot moves over the floor, and rises
            or comes down [m/s].
        zmp_forward, zmp_inward: A support foot's ZMP point from its sole frame [m]
            (:mod:`.swing`).
        torso_height, torso_range: The root origin's height over the floor in the stance, and
            the range it stays in [m] (:mod:`.dance`).
        torso_lean: The torso's roll toward a lone support foot [rad].
        hip_below_torso, hip_half_spacing: The hip joints under the root origin, and half
            their sideways distance [m].
        ankle_over_sole: The ankle over its sole [m].
        safe_width: The narrowest step of the narrower plan (:mod:`.refinement`) [m].
        rest_arms: Joint -> angle [rad] the calmer arms move toward.
        outlines: ``{"left", "right": (4, 2)}`` each sole's outline around its sole frame
            [m], counter-clockwise.
    """

    model: RobotModel
    leg_m: float
    step_x: tuple[float, float]
    step_y: tuple[float, float]
    step_theta: float
    stance_width: float
    swing_height: tuple[float, float]
    swing_speed: float
    swing_lift_speed: float
    zmp_forward: float
    zmp_inward: float
    torso_height: float
    torso_range: tuple[float, float]
    torso_lean: float
    hip_below_torso: float
    hip_half_spacing: float
    ankle_over_sole: float
    safe_width: float
    rest_arms: dict
    outlines: dict

    def __hash__(self) -> int:  # one per robot
        return hash(self.model.name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SteppingRobot) and other.model.name == self.model.name

    @property
    def scale(self) -> float:
        """Leg length over NAO's."""
        return self.leg_m / NAO_STEPPING.leg_m


def counter_clockwise(corners) -> np.ndarray:
    """Four sole corners (heel/toe x inner/outer, (4, 2 or 3)) as a counter-clockwise outline
    (4, 2)."""
    ring = np.array(corners)[[0, 2, 3, 1], :2]
    area = np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) * ring[:, 1])
    return ring if area > 0 else ring[::-1].copy()


def _outlines(model: RobotModel) -> dict:
    """Each sole's outline (4, 2) [m] around its sole frame (the sole frames' rotation is
    their foot link's), counter-clockwise from the corner NAO's description lists first."""
    out = {}
    for side, frame in zip(("left", "right"), model.fixed_frames, strict=True):
        corners = (np.asarray(model.sole_corners[frame.parent]) - np.asarray(frame.origin))[:, :2]
        if model.name == "nao":
            out[side] = counter_clockwise(corners)
            continue
        middle = corners.mean(axis=0)  # another robot's corners may come in any order
        angle = np.arctan2(corners[:, 1] - middle[1], corners[:, 0] - middle[0])
        out[side] = corners[np.argsort(angle)]
    return out


def _leg_geometry(model: RobotModel) -> tuple[float, float, float, float, float]:
    """(hip to ankle, the hip under the root origin, half the hips' spacing, ankle over sole,
    the root over the soles with the legs straight) [m]: the body model's hip and ankle
    labels (:func:`dancebench.robots.labels.robot_points`, where the adapted key-poses have
    them) of the left leg, and its sole frame, at all joints 0."""
    from dancebench.robots.labels import robot_points

    zero = {j.name: np.zeros(1) for j in model.joints}
    points = robot_points(model, zero)
    hip, ankle = points["LHIP"][0], points["LANK"][0]
    frame = model.fixed_frames[0]
    sole = link_poses(model, zero)[frame.name][1][0]
    return (float(np.linalg.norm(hip - ankle)), float(-hip[2]), float(abs(hip[1])),
            float(ankle[2] - sole[2]), float(-sole[2]))  # fmt: skip


def _nao() -> SteppingRobot:
    from dancebench.robots.nao.description import MODEL

    # from NAO's joints as the modules always had them (the same floats to the last bit):
    # thigh plus tibia, the hip yaw-pitch joint under the torso, the sole frame under the ankle
    leg = -MODEL.joint("LKneePitch").origin[2] - MODEL.joint("LAnklePitch").origin[2]
    below = -MODEL.joint("LHipYawPitch").origin[2]
    half = float(MODEL.joint("LHipYawPitch").origin[1])
    ankle = -MODEL.fixed_frames[0].origin[2]
    return SteppingRobot(
        model=MODEL, leg_m=leg,
        # NAOqi ALMotion's footstep limits (minStepX, maxStepX, minStepY, maxStepY, maxStepTheta)
        step_x=(-0.04, 0.08), step_y=(0.088, 0.16), step_theta=0.5,
        stance_width=0.100, swing_height=(0.015, 0.040), swing_speed=0.6,
        swing_lift_speed=0.2, zmp_forward=0.02, zmp_inward=0.007,
        torso_height=0.305, torso_range=(0.28, 0.318), torso_lean=0.2,
        hip_below_torso=below, hip_half_spacing=half, ankle_over_sole=ankle, safe_width=0.10,
        rest_arms={"LShoulderPitch": 1.45, "LShoulderRoll": 0.25, "LElbowYaw": -1.2,
                   "LElbowRoll": -0.45, "RShoulderPitch": 1.45, "RShoulderRoll": -0.25,
                   "RElbowYaw": 1.2, "RElbowRoll": 0.45},
        outlines=_outlines(MODEL),
    )  # fmt: skip


NAO_STEPPING = _nao()  #: NAO's numbers (each explained where it is used)


@cache
def stepping_robot(model: RobotModel) -> SteppingRobot:
    """The stepping numbers of ``model``: NAO's own, or NAO's scaled by leg length (module
    docstring)."""
    if model.name == NAO_STEPPING.model.name:
        return NAO_STEPPING
    nao = NAO_STEPPING
    leg, below, half, ankle, straight = _leg_geometry(model)
    k = leg / nao.leg_m
    neutral = {j.name: np.full(1, model.neutral.get(j.name, 0.0)) for j in model.joints}
    poses = link_poses(model, neutral)
    left, right = (poses[f.name][1][0] for f in model.fixed_frames)
    stance = float(left[1] - right[1])
    # NAO's torso heights under its straight legs (0.333 m): the stance 28 mm, the range
    # 53-15 mm, scaled (a robot's neutral pose may stand near straight: G1's 15 mm under)
    nao_straight = nao.hip_below_torso + nao.leg_m + nao.ankle_over_sole  # 0.333 m
    height, low, high = (straight - (nao_straight - h) * k
                         for h in (nao.torso_height, *nao.torso_range))  # fmt: skip
    outlines = _outlines(model)
    # the ZMP point: as far behind the sole's middle as NAO's (11.5 mm of its 157 mm, scaled
    # by the sole's length), and sideways on the ankle's line - no sole is loaded outboard
    # of its ankle (NAO's point is 7 mm inboard of it, 13 mm of the middle of its sole, which
    # runs 50 mm out and 38 in) - or at the sole's middle where that is further in (the most
    # margin to both edges: G1's 60 mm sole has its ankle in the middle)
    middle = outlines["left"].mean(axis=0)
    length = float(np.ptp(outlines["left"][:, 0]))
    legs = model.leg_joints
    rest = {j.name: model.neutral.get(j.name, 0.0) for j in model.joints
            if j.name not in legs}  # fmt: skip
    return SteppingRobot(
        model=model, leg_m=leg,
        step_x=(nao.step_x[0] * k, nao.step_x[1] * k),
        step_y=(stance - (nao.stance_width - nao.step_y[0]) * k,
                stance + (nao.step_y[1] - nao.stance_width) * k),
        step_theta=nao.step_theta, stance_width=stance,
        swing_height=(nao.swing_height[0] * k, nao.swing_height[1] * k),
        swing_speed=nao.swing_speed * k, swing_lift_speed=nao.swing_lift_speed * k,
        zmp_forward=float(middle[0]) - 0.0115 / 0.157 * length,
        zmp_inward=max(0.0, -float(middle[1])),
        torso_height=height, torso_range=(low, high),
        # NAO leans for its weak hip roll motor (3.35 N m); the stance legs' torque is
        # checked on every robot (:mod:`.leg_effort`)
        torso_lean=0.0,
        hip_below_torso=below, hip_half_spacing=half, ankle_over_sole=ankle,
        safe_width=stance, rest_arms=rest, outlines=outlines,
    )  # fmt: skip


__all__ = ["NAO_STEPPING", "SteppingRobot", "counter_clockwise", "stepping_robot"]
