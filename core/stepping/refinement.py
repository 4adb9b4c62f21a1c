"""The refined dance with feet, always ending with a dance that passes its own check.

:func:`refine_stepping` makes the arms (:mod:`.upper_body`) and the stepping dance
(:mod:`.dance`), then checks the commanded trajectory without trusting the plan
(:mod:`.check`). Where the check fails, the dance is made again with less asked of it, in
this order, until one passes:

0. *the dancer's height*: the first dance keeps its torso within the lean's reach
   (:data:`dancebench.stepping.dance.LEAN_REACH_MARGIN`); where it fails its check, the
   dance is made at the dancer's own height, and everything below follows from there.
   *Arms clear*: where the check finds an arm link too close to the body, the arms solved
   again aiming for :data:`WIDER_CLEARANCE` (the arm solve measures its clearance against the
   retargeting's legs, and its penalty may end a few millimetres short of its aim; the legs
   danced are the whole-body solve's, rolled with the torso's lean: measured on CMU 05_20 in
   another rig, a wrist 2.6 mm from its thigh at the 12 mm aim, 12 mm at 20 mm);
1. *narrower steps*: every step's turn halved and its sideways distance kept at least
   :data:`SAFE_WIDTH` (a swing foot turned in near the other reaches an ankle's roll limit);
2. *fewer steps*: up to :data:`FIRST_DROPS` of the plan's steps dropped one by one where the
   check finds the trouble (their single supports become double supports, counted as held):
   a trouble local to a step (a stance knee over its torque there) costs that step, not the
   arms of the whole dance;
3. *calmer arms*: the arms moved toward NAO's rest arms by the factors of :data:`CALMER`
   (less momentum for one sole to carry, more room to the body), then more steps dropped,
   :data:`MAX_DROPS` in all;
4. *taller stance*: where steps 1-3 held a step or found no dance, steps 1-3 again from the
   plan, the torso raised and its bounce scaled down by each of :data:`TALLER`, kept only
   if it holds fewer steps (straighter knees: a stance knee or hip pitch over its
   torque in single support was the check's most common failure on clips outside the bundle,
   and dropping steps does not cure one that every step has; measured on CMU 05_20 played at 0.8
   of its speed, in two rigs: standing before, 14 steps with it);
5. *standing*: the both-feet-planted refined dance (:func:`dancebench.refine.dance.refine_dance`),
   feasible by construction.

``fallbacks`` records what the dance danced gave up, in order (for a dance that stands:
everything tried, then ``standing``). Times in seconds, angles in radians.

Another robot (``robot``): its upper body is its solved key-poses'
(:mod:`dancebench.humanoid.solve`: limits, motor steps and clearance held there, against its
standing legs), so there is no arm solve and no *arms clear*; steps 1-4 as NAO's with its
numbers (:mod:`dancebench.stepping.robot`; the taller stances' raise scaled by leg length), the
calmer arms toward its neutral pose; 5. stands as its standing dance (``standing``, given by
the caller).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from functools import cache, partial
from typing import TYPE_CHECKING

import numpy as np

from dancebench.refine.optimise import keypose_spacing
from dancebench.stepping.check import SteppingCheck, check_stepping
from dancebench.stepping.dance import SteppingDance, stepping_dance
from dancebench.stepping.footsteps import clip_step, compose
from dancebench.stepping.plan import StepPlan, plan_steps, pose_tuple
from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot
from dancebench.stepping.upper_body import ARM_LINKS, dance_arms
from dancebench.stepping.upper_body import CLEARANCE as ARM_CLEARANCE

if TYPE_CHECKING:
    from dancebench.refine.dance import DanceRefinement

#: [m] NAO's narrowest foot-to-foot step of the narrower plan (0.1)
SAFE_WIDTH = NAO_STEPPING.safe_width
CALMER = (0.7, 0.4)  #: factors the arms keep of their motion from the rest arms
FIRST_DROPS = 3  #: steps dropped one by one before the arms are calmed
MAX_DROPS = 6  #: steps dropped in all before the dance stands
REACH = 1e-3  #: [m or rad] a whole-body residual beyond this is a target not reached
#: [m] the arm solve's clearance aims, in turn, when the check finds an arm too close
WIDER_CLEARANCE = (0.020, 0.030)
#: the taller stances tried, in turn, before standing: (the torso's mean raised [m], share of
#: the dancer's bounce kept) (:func:`dancebench.stepping.dance.torso_heights`)
TALLER = ((0.008, 0.5), (0.015, 0.3))


@dataclass(frozen=True)
class SteppingRefinement:
    """The refined dance with feet and what it took.

    Attributes:
        dance: The :class:`dancebench.stepping.dance.SteppingDance` danced (None when the
            dance fell back to standing).
        check: Its :class:`dancebench.stepping.check.SteppingCheck` (``ok``).
        first_check: The check of the first attempt.
        arms: Joint -> (n,) [rad], the key-poses whose arms the dance plays.
        fallbacks: What was given up, in order ("narrower steps", "calmer arms 0.7", ...).
        standing: The :class:`dancebench.refine.dance.DanceRefinement` when it stands (another
            robot: what its ``standing`` gave).
        seconds: Wall time [s].
        unreachable: Why no stepping dance was tried (None when one was): the ZMP margin
            asked is beyond what one of the robot's soles can hold
            (:func:`dancebench.stepping.check.single_support_reach`).
    """

    dance: SteppingDance | None
    check: SteppingCheck | None
    first_check: SteppingCheck | None
    arms: dict
    fallbacks: tuple[str, ...]
    standing: DanceRefinement | None
    seconds: float
    unreachable: str | None = None

    def first_failures(self) -> list[str]:
        """What the first check found (or why none was made), as short phrases."""
        if self.first_check is None:
            return [] if self.unreachable is None else [self.unreachable]
        return self.first_check.failures()


def _check(dance: SteppingDance) -> SteppingCheck:
    return check_stepping(dance.times, dance.q, dance.plan, dance.tracks, dance.zmp_reference,
                          dance.robot)  # fmt: skip


def narrower(plan: StepPlan, robot: SteppingRobot = NAO_STEPPING) -> StepPlan:
    """``plan`` with every turn halved and every step at least :data:`SAFE_WIDTH` wide
    (another robot: its stance's width), replayed from the start (each step from the other
    foot's new pose)."""
    safe = robot.safe_width
    feet = {f: np.asarray(p, dtype=float) for f, p in plan.start.items()}
    steps = []
    for s in plan.steps:
        other = "right" if s.foot == "left" else "left"
        side = 1.0 if s.foot == "left" else -1.0
        step = clip_step(np.array([s.dx_m, side * max(side * s.dy_m, safe),
                                   0.5 * s.dtheta_rad]), s.foot, robot)  # fmt: skip
        begin = feet[s.foot].copy()
        feet[s.foot] = compose(feet[other], step)
        steps.append(replace(s, dx_m=float(step[0]), dy_m=float(step[1]),
                             dtheta_rad=float(step[2]), start=pose_tuple(begin),
                             end=pose_tuple(feet[s.foot]),
                             support=pose_tuple(feet[other])))  # fmt: skip
    return replace(plan, steps=tuple(steps))


def without_step(plan: StepPlan, index: int) -> StepPlan:
    """``plan`` without its step ``index`` (held: two support changes), the later steps
    replayed from the feet's poses."""
    kept = [s for k, s in enumerate(plan.steps) if k != index]
    feet = {f: np.asarray(p, dtype=float) for f, p in plan.start.items()}
    steps = []
    for s in kept:
        other = "right" if s.foot == "left" else "left"
        begin = feet[s.foot].copy()
        feet[s.foot] = compose(feet[other], np.array([s.dx_m, s.dy_m, s.dtheta_rad]))
        steps.append(replace(s, start=pose_tuple(begin), end=pose_tuple(feet[s.foot]),
                             support=pose_tuple(feet[other])))  # fmt: skip
    return replace(plan, steps=tuple(steps), held=plan.held + 2)


def calmer(arms: dict, factor: float, robot: SteppingRobot = NAO_STEPPING) -> dict:
    """The arms of ``arms`` moved toward the robot's rest arms (NAO's hanging arms, another
    robot's neutral upper body), keeping ``factor`` of their motion."""
    out = {k: np.asarray(v, dtype=float).copy() for k, v in arms.items()}
    for name, rest in robot.rest_arms.items():
        if name in out:
            out[name] = rest + factor * (out[name] - rest)
    return out


def _trouble_step(plan: StepPlan, dance: SteppingDance, check: SteppingCheck) -> int | None:
    """The step whose swing, or the double support before it, holds the first sample the
    whole-body solve could not reach or the check fails at."""
    unreachable = np.flatnonzero(dance.ik_residual > REACH)
    times = [float(dance.times[unreachable[0]])] if len(unreachable) else []
    if check.first_failure_s is not None:
        times.append(check.first_failure_s)
    if not times or not plan.steps:
        return None
    ends = np.array([s.land_s for s in plan.steps])
    return min(int(np.searchsorted(ends, min(times))), len(plan.steps) - 1)


def arm_too_close(check: SteppingCheck) -> bool:
    """A pair the check finds under its clearance has an arm link."""
    return any(set(pair.split("|")) & ARM_LINKS for pair in check.pairs_left)


def passes(dance: SteppingDance, check: SteppingCheck) -> bool:
    """The check passes and every sample's whole-body targets were reached (within
    :data:`REACH`)."""
    return check.ok and float(dance.ik_residual.max()) <= REACH


@dataclass
class _Attempt:
    """A stepping dance, its check, the arms it plays and what it gave up."""

    dance: SteppingDance
    check: SteppingCheck
    arms: dict
    fallbacks: list[str]


def _less_asked(make, arms: dict, plan: StepPlan, dance: SteppingDance,
                check: SteppingCheck) -> _Attempt:  # fmt: skip
    """Steps 1-3 of the module docstring, from a ``dance`` of ``plan`` that fails its
    ``check``: narrower steps, steps held, calmer arms, more steps held, until one passes or
    none is left (``make(arms, plan)`` dances one)."""
    fallbacks = ["narrower steps"]
    trial_arms, drops = arms, 0
    robot = dance.robot

    def drop_steps(limit: int) -> None:
        nonlocal dance, check, drops
        while not passes(dance, check) and drops < limit:
            index = _trouble_step(dance.plan, dance, check)
            if index is None:
                return
            dance = make(trial_arms, without_step(dance.plan, index))
            check = _check(dance)
            drops += 1

    dance = make(arms, narrower(plan, robot))
    check = _check(dance)
    # a trouble local to a few steps (a stance knee or hip over its torque at one step) costs
    # those steps, not every key-pose's arms
    drop_steps(FIRST_DROPS)
    for factor in CALMER:
        if passes(dance, check):
            break
        fallbacks.append(f"calmer arms {factor:g}")
        trial_arms = calmer(arms, factor, robot)
        dance = make(trial_arms, dance.plan)
        check = _check(dance)
    drop_steps(MAX_DROPS)
    if drops:
        fallbacks.append(f"{drops} steps held")
    return _Attempt(dance, check, trial_arms, fallbacks)


def _passing_or_less_asked(make, arms: dict, plan: StepPlan, dance: SteppingDance,
                           check: SteppingCheck) -> _Attempt:  # fmt: skip
    """``dance`` itself where it passes its ``check``, else :func:`_less_asked` from it."""
    if passes(dance, check):
        return _Attempt(dance, check, arms, [])
    return _less_asked(make, arms, plan, dance, check)


def refine_stepping(retargeted: dict, keyposes, tga, meter, duration_s: float,
                    robot: SteppingRobot = NAO_STEPPING,
                    standing=None) -> SteppingRefinement:  # fmt: skip
    """The refined dance with feet (module docstring).

    Args:
        retargeted: Joint -> (n,) [rad], the eq. 16-optimal retargeting of the key-poses
            (another robot: its solved key-poses, whose upper body is danced as it is).
        keyposes: The adapted key-poses (their ``points``: eq. 16's reference).
        tga: The TGA representation with its ``support``.
        meter, duration_s: The beat grid and the dance's length [s].
        robot: Who dances (default NAO).
        standing: Another robot's standing dance, called without arguments where no
            stepping dance passes (NAO's is :func:`dancebench.refine.dance.refine_dance`).
    """
    begin = time.perf_counter()
    nao = robot is NAO_STEPPING
    from dancebench.stepping.check import single_support_reach, zmp_margin

    if zmp_margin(robot) > single_support_reach(robot):
        # no single support can pass the check: the robot stands, and says why
        why = (f"single support: the ZMP margin asked, {1e3 * zmp_margin(robot):.0f} mm, is "
               f"beyond the {1e3 * single_support_reach(robot):.0f} mm that one sole holds")
        return SteppingRefinement(None, None, None, retargeted, ("standing",),
                                  None if standing is None else standing(),
                                  time.perf_counter() - begin, why)  # fmt: skip
    spacing = keypose_spacing(meter, duration_s)
    plan = plan_steps(meter, duration_s, tga.support, robot)

    def make(arms_: dict, plan_: StepPlan, stance=(0.0, 1.0), reach=False) -> SteppingDance:
        return stepping_dance(arms_, keyposes.points, tga, meter, duration_s, plan=plan_,
                              stance=stance, within_reach=reach, robot=robot)  # fmt: skip

    # the arm solve depends on its clearance aim only: each aim is solved once
    arms_aiming = cache(lambda clearance: dance_arms(retargeted, keyposes.points, spacing,
                                                     clearance) if nao else retargeted)

    def cleared_dance(reach: bool):
        """The plan danced (0. in the module docstring), its arms cleared where needed."""
        arms = arms_aiming(ARM_CLEARANCE)
        dance = make(arms, plan, reach=reach)
        check = first = _check(dance)
        cleared: list[str] = []
        for clearance in WIDER_CLEARANCE if nao else ():
            if passes(dance, check) or not arm_too_close(check):
                break
            cleared.append(f"arms clear {1e3 * clearance:.0f} mm")
            arms = arms_aiming(clearance)
            dance = make(arms, plan, reach=reach)
            check = _check(dance)
        return dance, check, first, arms, cleared

    dance, check, first, arms, cleared = cleared_dance(reach=True)
    if not passes(dance, check):  # the dancer's own height, and all that follows from there
        dance, check, _, arms, cleared = cleared_dance(reach=False)
        cleared.insert(0, "the dancer's height")
    attempt = _passing_or_less_asked(make, arms, plan, dance, check)
    tried = list(attempt.fallbacks)
    best = attempt if passes(attempt.dance, attempt.check) else None
    for nao_lift, bounce in TALLER:
        if best is not None and len(best.dance.plan.steps) == len(plan.steps):
            break  # no step held: nothing for a taller stance to win back
        lift = nao_lift * robot.scale  # NAO's, scaled by leg length
        name = f"taller stance +{1e3 * lift:.0f} mm, bounce {bounce:g}"
        tried.append(name)
        tall = partial(make, stance=(lift, bounce))
        dance = tall(arms, plan)
        attempt = _passing_or_less_asked(tall, arms, plan, dance, _check(dance))
        attempt = replace(attempt, fallbacks=[name, *attempt.fallbacks])
        if passes(attempt.dance, attempt.check) and (
                best is None or len(attempt.dance.plan.steps) > len(best.dance.plan.steps)):
            best = attempt
    if best is None:
        from dancebench.refine.dance import refine_dance

        stood = (refine_dance(retargeted, keyposes.points, meter, duration_s) if nao
                 else None if standing is None else standing())  # fmt: skip
        return SteppingRefinement(None, None, first, arms, (*cleared, *tried, "standing"),
                                  stood, time.perf_counter() - begin)  # fmt: skip
    return SteppingRefinement(best.dance, best.check, first, best.arms,
                              (*cleared, *best.fallbacks), None,
                              time.perf_counter() - begin)  # fmt: skip


def danced_keyposes(dance: SteppingDance, target: dict, meter, duration_s: float):
    """What the stepping dance dances at its key-poses: eq. 16 [mm] of the trajectory at every
    played key-pose instant against its class's adapted key-pose, averaged per class
    (``{"arms", "legs", "total"}: (n_classes,)``), and per class the pose (joint ->
    (n_classes,) [rad]) of the instant closest to that mean (for stick figures)."""
    from dancebench.retarget.similarity import GROUPS, similarity
    from dancebench.retarget.trajectory import keypose_schedule
    from dancebench.robots.labels import robot_points as model_points
    from dancebench.robots.nao.labels import robot_points

    names = dance.robot.model.joint_names

    times, classes, n = keypose_schedule(meter, duration_s)
    inside = (times >= 0.0) & (times <= dance.times[-1] + 1e-9)
    times, classes = times[inside], classes[inside]
    k = np.clip(np.round(times * (len(dance.times) - 1) / dance.times[-1]).astype(int), 0,
                len(dance.times) - 1)  # fmt: skip
    q = dance.q[k]
    reference = {label: np.asarray(points)[classes] for label, points in target.items()}
    played = dict(zip(names, q.T, strict=True))
    scores = similarity(reference, robot_points(played) if dance.robot is NAO_STEPPING
                        else model_points(dance.robot.model, played))  # fmt: skip
    mean = {g: np.array([scores[g][classes == c].mean() if (classes == c).any() else np.nan
                         for c in range(n)]) for g in GROUPS}  # fmt: skip
    pick = [int(np.flatnonzero(classes == c)[np.argmin(np.abs(
        scores["total"][classes == c] - mean["total"][c]))]) if (classes == c).any() else 0
            for c in range(n)]  # fmt: skip
    angles = {name: q[pick, j].copy() for j, name in enumerate(names)}
    return mean, angles


def stepping_trajectory(dance: SteppingDance, keypose_angles: dict):
    """The stepping dance as a :class:`dancebench.retarget.trajectory.DanceTrajectory` (its
    ``keypose_angles``: one played pose per class, :func:`danced_keyposes`)."""
    from dancebench.retarget.limits import velocity_violations
    from dancebench.retarget.trajectory import DEFAULT_RATE_HZ, DanceTrajectory

    angles = {name: v.copy() for name, v in dance.angles.items()}
    model = dance.robot.model
    return DanceTrajectory(times=dance.times, angles=angles, keypose_angles=keypose_angles,
                           limit_violations=(),
                           velocity_violations=tuple(velocity_violations(dance.times, angles,
                                                                         robot=model)),
                           rate_hz=DEFAULT_RATE_HZ)  # fmt: skip


__all__ = ["CALMER", "SAFE_WIDTH", "TALLER", "WIDER_CLEARANCE", "SteppingRefinement",
           "arm_too_close", "calmer", "danced_keyposes", "narrower", "passes",
           "refine_stepping", "stepping_trajectory", "without_step"]  # fmt: skip
