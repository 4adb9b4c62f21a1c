"""The step plan: when NAO lifts and lands which foot, and where, from the human's support on
the meter.

Each key-pose carries the support state of its metrical class (the TGA's ``support``,
:func:`dancebench.mocap.support.class_support`). Over the dance (the key-pose schedule of
:mod:`dancebench.retarget.trajectory`) that gives the human's flights of each foot: a foot is
in the air from midway between the last key-pose it stands in and the first it does not, to
midway between the last it does not and the next it stands in. NAO starts on both feet.

Timing, a greedy pass over the human's flights in the order they lift:

- every touchdown falls on the beat grid: a beat or a half-beat (the grid of the meter,
  continued over the dance), the one nearest the human's landing;
- every single support lasts at least :data:`SINGLE_SUPPORT_MIN_S` (0.25 s, the step period
  of NAO's proven walking engines), every double support between two steps at least
  :data:`DOUBLE_SUPPORT_MIN_S` (the weight's transfer), the first lift comes no earlier than
  :data:`FIRST_LIFT_S` (the dance starts at rest: the CoM's first shift is prepared over the
  preview horizon) and the last touchdown no later than :data:`LAST_LAND_S` before the end;
- a flight still up when the dance ends lands on the last grid point before
  :data:`LAST_LAND_S` (that touchdown is NAO's own, not the human's);
- a flight that follows one of the same foot too closely for a double support between them is
  **merged** with it (the foot stays up); one that cannot fit at all, or whose touchdown
  would be more than :data:`TOUCHDOWN_SLACK_BEATS` of a beat from the human's, is **held**
  (NAO stays on both feet). The plan counts the support changes (a foot lifting or landing)
  of both kinds.

Placement: where the human's foot lands at the touchdown's metrical class relative to the
pelvis (:class:`dancebench.keyposes.support.MetricalSupport`, the mean of its landings there,
its heading relative to the dancer's toe-out), scaled to NAO by leg length in NAO's home
frame, turned out as the dancer's feet are (:func:`nao_target`, :func:`toe_out`; the
synthesised key-poses' own feet are random draws inside their spheres, a few centimetres
across, and would make a random walk), as a step from the other foot clipped to NAO's
footstep range (:func:`dancebench.stepping.footsteps.clip_step`) and shortened where the
swing could not travel it within :data:`SWING_SPEED` (:func:`reachable_step`).
Swing height: the human's, scaled by leg length, within :data:`SWING_HEIGHT` (5-40 mm; the
lower bound raised to 15 mm: a servo-tracked sole sags about a millimetre, and a swing foot
that scuffs the floor twists the stance foot), and no higher than the swing's rise can reach
within :data:`SWING_LIFT_SPEED` (:func:`swing_height`).

Times in seconds, positions in metres (the floor plane of the world, z-up), angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from dancebench.mocap.support import BOTH, LEFT, NAMES, RIGHT
from dancebench.retarget.trajectory import keypose_schedule
from dancebench.stepping.footsteps import clip_step, compose, relative
from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot

SINGLE_SUPPORT_MIN_S = 0.25  #: [s] shortest single support
DOUBLE_SUPPORT_MIN_S = 0.10  #: [s] shortest double support between two steps
FIRST_LIFT_S = 1.0  #: [s] no foot leaves the floor before this
LAST_LAND_S = 0.3  #: [s] the last touchdown is at least this long before the dance ends
TOUCHDOWN_SLACK_BEATS = 0.5  #: a touchdown at most this part of a beat from the human's
#: [m] NAO's swing height range the plan uses (within 5-40 mm)
SWING_HEIGHT = NAO_STEPPING.swing_height
#: [m] NAO's feet at the start: side by side, ankles this far apart (0.1)
STANCE_WIDTH = NAO_STEPPING.stance_width
#: [rad] NAO's toe-out of each foot at most. 0: parallel feet. Tried at 0.25 (the dancer's,
#: clipped): the turned-out heels come within millimetres of each other and three of the four
#: bundled clips fell back to standing; eq. 16 gained 4 % on the one that stepped.
TOE_OUT_MAX = 0.0
#: [m/s] fastest a swing foot moves over the floor (NAO's legs at about half their joint
#: speed: measured, a 0.12 m swing in 0.18 s drove an ankle 36 % over its velocity limit)
SWING_SPEED = NAO_STEPPING.swing_speed  # 0.6 m/s
SWING_TURN_RATE = 3.0  #: [rad/s] fastest a swing foot turns
#: [m/s] fastest a swing foot rises or comes down (measured: a 23 mm lift in 0.125 s drove a
#: bent knee 6 % over its velocity limit)
SWING_LIFT_SPEED = NAO_STEPPING.swing_lift_speed  # 0.2 m/s
NAO_LEG_M = NAO_STEPPING.leg_m  #: [m] hip-ankle
_BIT = {"left": LEFT, "right": RIGHT}


@dataclass(frozen=True)
class PlannedStep:
    """One step of the plan: ``foot`` leaves the floor at ``lift_s`` and lands at ``land_s``
    [s] at ``(dx_m, dy_m, dtheta_rad)`` from the other foot (its frame), having lifted by
    ``height_m`` [m]; ``start`` and ``end`` are the foot's world poses (x, y, yaw) before and
    after, ``support`` the other foot's."""

    foot: str
    lift_s: float
    land_s: float
    dx_m: float
    dy_m: float
    dtheta_rad: float
    height_m: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    support: tuple[float, float, float]
    #: the human lands this flight too (False: still up when the dance ends, NAO lands)
    human_lands: bool = True
    #: where the human's landing asks NAO's foot to be (x, y, yaw) in the world, before the
    #: footstep range clipped it
    wanted: tuple[float, float, float] | None = None

    def record(self) -> dict:
        """As metrics.json's ``trajectory.steps.list`` has it."""
        return {"foot": self.foot, "lift_s": round(self.lift_s, 6),
                "land_s": round(self.land_s, 6), "dx_m": round(self.dx_m, 6),
                "dy_m": round(self.dy_m, 6), "dtheta_rad": round(self.dtheta_rad, 6)}  # fmt: skip


@dataclass(frozen=True)
class StepPlan:
    """The plan (module docstring).

    Attributes:
        steps: The planned steps, in time order.
        start: World poses (x, y, yaw) of the left and right foot at the start.
        human_changes: Support changes (a foot lifting or landing) the human's metrical
            representation makes over the dance.
        merged: Of those, the ones the plan merged away (a foot kept up between two flights).
        held: Of those, the ones it held (NAO stayed on both feet).
        keypose_times, keypose_support: The played key-poses' times [s] and the human
            support code of each (:mod:`dancebench.mocap.support`).
    """

    steps: tuple[PlannedStep, ...]
    start: dict
    human_changes: int
    merged: int
    held: int
    keypose_times: np.ndarray
    keypose_support: np.ndarray

    @property
    def planned_changes(self) -> int:
        """Support changes of the plan that the human makes too: a lift and a touchdown per
        step (the lift alone where the human is still up when the dance ends)."""
        return sum(2 if s.human_lands else 1 for s in self.steps)

    @property
    def kept_ratio(self) -> float | None:
        """Planned over human support changes (None when the human makes none)."""
        return None if self.human_changes == 0 else self.planned_changes / self.human_changes

    def support_at(self, times: np.ndarray) -> np.ndarray:
        """NAO's planned support code (T,) at ``times`` [s]: a foot is up from its lift to
        its touchdown."""
        times = np.asarray(times, dtype=float)
        out = np.full(times.shape, BOTH, dtype=int)
        for step in self.steps:
            up = (times > step.lift_s) & (times < step.land_s)
            out[up] &= BOTH - _BIT[step.foot]
        return out

    def record(self) -> dict:
        """metrics.json ``trajectory.steps``."""
        ratio = self.kept_ratio
        return {"human": int(self.human_changes), "planned": int(self.planned_changes),
                "kept_ratio": None if ratio is None else round(float(ratio), 6),
                "merged": int(self.merged), "held": int(self.held),
                "list": [s.record() for s in self.steps]}  # fmt: skip


def pose_tuple(pose) -> tuple[float, float, float]:
    """A foot's pose (x [m], y [m], theta [rad]) as the three floats a :class:`PlannedStep`
    holds."""
    return cast(tuple[float, float, float], tuple(float(v) for v in pose))


def human_flights(times: np.ndarray, support: np.ndarray) -> list[tuple[str, float, float,
                                                                          int, int]]:
    """The flights of each foot in a key-pose sequence (``support`` codes at ``times``):
    ``(foot, lift_s, land_s, first, last)`` with the key-pose indices it is up at, in order of
    lift; a flight still up at the last key-pose lands at infinity."""
    out = []
    for foot, bit in _BIT.items():
        up = (np.asarray(support) & bit) == 0
        k = 0
        while k < len(up):
            if not up[k]:
                k += 1
                continue
            first = k
            while k < len(up) and up[k]:
                k += 1
            last = k - 1
            lift = 0.0 if first == 0 else 0.5 * (times[first - 1] + times[first])
            land = np.inf if k == len(up) else 0.5 * (times[last] + times[k])
            out.append((foot, float(lift), float(land), first, last))
    out.sort(key=lambda f: (f[1], f[0]))
    return out


def support_changes(support: np.ndarray) -> int:
    """Lifts and touchdowns in a support sequence that starts from both feet down."""
    codes = np.concatenate([[BOTH], np.asarray(support, dtype=int)])
    changed = codes[1:] ^ codes[:-1]
    return int(np.sum(changed & LEFT > 0) + np.sum(changed & RIGHT > 0))


def nao_target(metrical, foot: str, metrical_class: int,
               robot: SteppingRobot = NAO_STEPPING) -> tuple[np.ndarray, float]:  # fmt: skip
    """Where NAO's ``foot`` lands at ``metrical_class``: the human's mean landing pose of that
    foot there in the pelvis' frame (:class:`dancebench.keyposes.support.MetricalSupport`),
    scaled to NAO - forward by leg length, sideways the excess over half the hip width by leg
    length, the heading as it is - in NAO's home frame (the world at the start: its pelvis'
    place), and the human's swing height scaled by leg length; before any clipping:
    ``((x, y, yaw), height)`` [m, m, rad], [m]. A foot the human never lands: NAO's stance.

    Targets in one home frame, not steps from the other foot: a bar's steps repeat, and small
    errors of steps chained foot to foot would add up to a walk or a spin. Another
    ``robot``: the same, at its leg length and stance."""
    side = 1.0 if foot == "left" else -1.0
    found = metrical.step(foot, metrical_class)
    if found is None or metrical.leg_length_m <= 0:
        home = stance(metrical, robot)[foot]
        return np.append(home[:2], home[2]), robot.swing_height[0]
    scale = robot.leg_m / metrical.leg_length_m
    x, y, yaw = found.pelvis_pose
    lateral = side * (0.5 * robot.stance_width
                      + (side * y - 0.5 * metrical.hip_width_m) * scale)  # fmt: skip
    return np.array([x * scale, lateral, yaw + toe_out(metrical, foot)]), found.height_m * scale


def toe_out(metrical, foot: str) -> float:
    """NAO's toe-out of ``foot`` [rad]: the dancer's (their ankle-to-toe line against the
    pelvis' forward direction while the foot is planted), at most :data:`TOE_OUT_MAX` (the
    two feet then turn apart by at most NAO's largest step turn)."""
    human = getattr(metrical, "human", None)
    value = 0.0 if human is None or not human.toe_out else float(human.toe_out[foot])
    side = 1.0 if foot == "left" else -1.0
    return side * float(np.clip(side * value, 0.0, TOE_OUT_MAX))


def stance(metrical, robot: SteppingRobot = NAO_STEPPING) -> dict[str, np.ndarray]:
    """The robot's feet (x, y, yaw) at the start, in its home frame: side by side
    :data:`STANCE_WIDTH` apart (another robot: its neutral pose's), turned out as the
    dancer's (:func:`toe_out`)."""
    width = robot.stance_width
    return {foot: np.array([0.0, side * 0.5 * width, toe_out(metrical, foot)])
            for foot, side in (("left", 1.0), ("right", -1.0))}  # fmt: skip


def swing_height(wanted: float, lift_s: float, land_s: float,
                 robot: SteppingRobot = NAO_STEPPING) -> float:  # fmt: skip
    """[m] ``wanted`` within :data:`SWING_HEIGHT`, and low enough for the swing's rise and
    fall (:func:`dancebench.stepping.swing.swing_profile`: its speed peaks at 1.54 height /
    ramp) to stay within :data:`SWING_LIFT_SPEED`; never under the range's floor."""
    from dancebench.stepping.swing import SWING_RAMP_S

    ramp = min(SWING_RAMP_S, 0.5 * (land_s - lift_s))
    fastest = robot.swing_lift_speed * ramp / 1.54
    low, high = robot.swing_height
    return float(max(low, min(np.clip(wanted, low, high), fastest)))


def travel_time(lift_s: float, land_s: float) -> float:
    """[s] how long a swing foot travels over the floor (:func:`dancebench.stepping.swing.
    swing_profile`: it rises and comes down over the ends)."""
    from dancebench.stepping.swing import SWING_RAMP_S

    return (land_s - lift_s) - 0.8 * min(SWING_RAMP_S, 0.5 * (land_s - lift_s))


def reachable_step(wanted: np.ndarray, foot: str, begin: np.ndarray, other: np.ndarray,
                   travel_s: float, robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:  # fmt: skip
    """``wanted`` (dx, dy, dtheta) from the ``other`` foot's pose, clipped to NAO's footstep
    range, and shortened toward the foot's pose ``begin`` so that its minimum-jerk swing
    over ``travel_s`` [s] peaks (at 1.875 times the mean) at no more than
    :data:`SWING_SPEED` and :data:`SWING_TURN_RATE` (the legs' joints then stay well within
    their velocity limits)."""
    step = clip_step(wanted, foot, robot)
    for _ in range(4):
        end = compose(other, step)
        distance = float(np.linalg.norm(end[:2] - begin[:2]))
        turn = abs(float(np.angle(np.exp(1j * (end[2] - begin[2])))))
        peak = 1.875 / max(travel_s, 1e-9)
        shrink = min(1.0, robot.swing_speed / max(peak * distance, 1e-12),
                     SWING_TURN_RATE / max(peak * turn, 1e-12))  # fmt: skip
        if shrink >= 1.0 - 1e-9:
            break
        moved = begin + shrink * (end - begin)
        step = clip_step(relative(moved, other), foot, robot)
    return step


def plan_steps(meter, duration_s: float, metrical,
               robot: SteppingRobot = NAO_STEPPING) -> StepPlan:  # fmt: skip
    """The step plan of the module docstring.

    Args:
        meter: The beat grid (:class:`dancebench.meter.beats.Meter`).
        duration_s: The dance's length [s].
        metrical: The human's support per class
            (:class:`dancebench.keyposes.support.MetricalSupport`).
        robot: Whose footstep range, stance and swing (default NAO's).
    """
    times, classes, _ = keypose_schedule(meter, duration_s)
    inside = (times >= 0.0) & (times <= duration_s + 1e-9)
    times, classes = times[inside], classes[inside]
    support = np.asarray(metrical.support, dtype=int)[classes]
    grid, _, _ = keypose_schedule(meter, duration_s, "half")
    beat = 60.0 / meter.bpm
    feet = stance(metrical, robot)
    start = {foot: tuple(float(v) for v in pose) for foot, pose in feet.items()}
    flights = human_flights(times, support)
    steps: list[dict] = []
    merged = held = 0
    last_land = -np.inf
    for foot, lift, land, first, last in flights:
        if steps and steps[-1]["foot"] == foot and lift < steps[-1]["human_land"] \
                + DOUBLE_SUPPORT_MIN_S:  # fmt: skip
            # the same foot up again before a double support would fit: keep it up
            previous = steps.pop()
            last_land = previous["last_land_before"]
            lift, first = min(lift, previous["human_lift"]), previous["first"]
            merged += 2
        earliest = max(last_land + DOUBLE_SUPPORT_MIN_S, FIRST_LIFT_S, lift - beat)
        candidates = grid[(grid >= earliest + SINGLE_SUPPORT_MIN_S)
                          & (grid <= duration_s - LAST_LAND_S)]  # fmt: skip
        to_the_end = not np.isfinite(land)  # up until the dance ends: NAO lands at its end
        if not len(candidates):
            held += 1 if to_the_end else 2
            continue
        touchdown = float(candidates[-1] if to_the_end
                          else candidates[np.argmin(np.abs(candidates - land))])  # fmt: skip
        if not to_the_end and abs(touchdown - land) > TOUCHDOWN_SLACK_BEATS * beat:
            held += 2
            continue
        steps.append({"foot": foot, "human_lift": lift, "human_land": land, "first": first,
                      "human_lands": not to_the_end,
                      "last": last, "land_s": touchdown, "last_land_before": last_land,
                      "lift_s": float(min(max(lift, earliest), touchdown
                                          - SINGLE_SUPPORT_MIN_S))})  # fmt: skip
        last_land = touchdown
    planned = []
    for s in steps:
        foot, other = s["foot"], ("right" if s["foot"] == "left" else "left")
        at = classes[int(np.argmin(np.abs(times - s["land_s"])))]  # the touchdown's class
        target, height = nao_target(metrical, foot, int(at), robot)
        begin = feet[foot].copy()
        step = reachable_step(relative(target, feet[other]), foot, begin, feet[other],
                              travel_time(s["lift_s"], s["land_s"]), robot)  # fmt: skip
        feet[foot] = compose(feet[other], step)
        planned.append(PlannedStep(
            foot, s["lift_s"], s["land_s"], float(step[0]), float(step[1]), float(step[2]),
            swing_height(height, s["lift_s"], s["land_s"], robot), pose_tuple(begin),
            pose_tuple(feet[foot]), pose_tuple(feet[other]), s["human_lands"],
            pose_tuple(target),
        ))  # fmt: skip
    return StepPlan(tuple(planned), start, support_changes(support), merged, held,
                    times, support)  # fmt: skip


__all__ = ["DOUBLE_SUPPORT_MIN_S", "FIRST_LIFT_S", "LAST_LAND_S", "NAMES",
           "SINGLE_SUPPORT_MIN_S", "STANCE_WIDTH", "SWING_HEIGHT", "PlannedStep", "StepPlan",
           "human_flights", "nao_target", "plan_steps", "reachable_step", "support_changes",
           "swing_height", "travel_time"]  # fmt: skip
