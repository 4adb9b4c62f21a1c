"""Whole-body inverse kinematics of the stepping dance: the legs and the floating torso that put
both soles exactly where the plan wants them, the CoM where balance wants it, the torso at its
height, for given upper-body angles.

Per 100 Hz sample, 15 unknowns: the torso's world position (3) and yaw (1) - its pitch 0, its
roll as given (upright, or leaning over a stance foot: :mod:`dancebench.stepping.dance`) - and
NAO's 11 leg joints (LHipYawPitch once: the one motor that drives both
hip yaw-pitch joints, so the coupling holds by construction; HipRoll, HipPitch, KneePitch,
AnklePitch, AnkleRoll of each leg). 15 residuals: each sole's position (3) and orientation (3,
flat on the floor with the plan's yaw), the CoM's horizontal position (2) and the torso's
height (1). The torso's yaw is not asked for: with one yaw-pitch motor for two legs it is
what makes both feet's yaws reachable (about halfway between them), and the solve finds it.

Newton's method with a little Levenberg damping, all samples at once (batched 15 x 15
solves), from each ankle put under its hip by the planar two-link leg, each step kept within
the joint limits; a fixed number of iterations
(:data:`ITERATIONS`), not a tolerance test, so the result does not depend on where round-off
ends an iteration. Jacobians are analytic: a joint turns what is below it about its world
axis (``axis x (point - joint origin)``), the torso's translation moves everything, its yaw
turns everything about the vertical through the torso origin.

Another robot (``model``): its own leg joints, one unknown per motor (4 + 12 for OP3 and G1).
Without NAO's shared yaw-pitch motor each foot's yaw is its own hip's, and the torso's yaw
would be free: one more residual asks it to be the feet's mean yaw (16 x 16). Its first
guess is its neutral legs, and Newton runs :data:`OTHER_ITERATIONS` steps.

Arms, head and hands are given; their mass counts in the CoM. Positions in metres, world frame
z-up (the engines' world: the floor is z = 0), angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from dancebench.common.rotations import cross
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

#: NAO's leg unknowns, in column order after the torso's (x, y, z, yaw).
LEG_JOINTS = ("LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch",
              "LAnkleRoll", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch",
              "RAnkleRoll")  # fmt: skip
ITERATIONS = 8
OTHER_ITERATIONS = 12  #: Newton steps from another robot's neutral legs (a further start)
MAX_STEP = 0.25  # [rad or m] largest change of any unknown in one iteration
#: weight of a swing sole's orientation residual against 1 for every other (per m or rad)
SWING_ORIENTATION_WEIGHT = 0.1
DAMPING = 1e-8  # Levenberg term added to J^T J (units: m^2 or rad^2 per unknown^2)
#: [rad] the solve keeps the legs this far inside their joint limits: a servo commanded onto a
#: limit chatters against it (measured: a swing ankle at its roll limit set the stance foot
#: rocking edge to edge in every engine)
LIMIT_MARGIN = 0.05


class _Legs:
    """One robot's whole-body problem: its unknowns, chains and bounds."""

    def __init__(self, model: RobotModel):
        self.model = model
        self.names = model.joint_names
        unknowns: tuple[str, ...]
        if model.name == NAO.name:
            unknowns = LEG_JOINTS
        else:
            unknowns = tuple(n for n in self.names
                             if n in model.leg_joints and n not in model.mimic)  # fmt: skip
        self.unknowns = unknowns
        self.column = {name: k for k, name in enumerate(unknowns)}
        self.followers = []  # (index in names of a joint that copies, index of its leader)
        for follower, leader in model.mimic.items():
            if leader in self.column:
                self.column[follower] = self.column[leader]
                self.followers.append((self.names.index(follower), self.names.index(leader)))
        self.leg_index = [self.names.index(n) for n in unknowns]
        self.changed = frozenset(self.column)
        self.yaw_row = not self.followers  # legs without a shared yaw motor: the torso's yaw
        self.rows = 15 + int(self.yaw_row)
        self.size = 4 + len(unknowns)
        self.soles = {f.name: f for f in model.fixed_frames}
        self.inertials = model.inertials
        self.mass = sum(i.mass for i in model.inertials.values())
        limits = model.limits()
        self.lower = np.array([limits[n][0] for n in unknowns]) + LIMIT_MARGIN
        self.upper = np.array([limits[n][1] for n in unknowns]) - LIMIT_MARGIN
        self.sole_chain = {name: self._chain(frame.parent) for name, frame in self.soles.items()}
        #: (column, joint) -> the links its motion carries: the CoM's derivative by a joint is
        #: axis x (sum of their mass-weighted CoMs - their mass share x the joint's origin)
        self.carried: dict[tuple[int, str], list[str]] = {}
        for link in model.inertials:
            for key in self._chain(link):
                self.carried.setdefault(key, []).append(link)

    def _chain(self, link: str) -> list[tuple[int, str]]:
        """(column, joint) of every leg unknown that moves ``link``."""
        return [(self.column[j], j) for j in kinematics.joints_above(self.model, link)
                if j in self.column]  # fmt: skip

    def couple(self, q: np.ndarray) -> None:
        """Each joint that copies a leg motor set to it, in place."""
        for follower, leader in self.followers:
            q[:, follower] = q[:, leader]


@cache
def _legs(model: RobotModel) -> _Legs:
    return _Legs(model)


_NAO = _legs(NAO)


def yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """Rotations (T, 3, 3) about the vertical by ``yaw`` (T,) [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((len(yaw), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def base_rotations(yaw: np.ndarray, roll: np.ndarray | None = None) -> np.ndarray:
    """The torso's world rotations (T, 3, 3): ``roll`` (T,) [rad] about its x axis (0: upright),
    then ``yaw`` (T,) [rad] about the vertical."""
    rz = yaw_matrices(np.asarray(yaw, dtype=float))
    if roll is None:
        return rz
    c, s = np.cos(roll), np.sin(roll)
    rx = np.zeros((len(c), 3, 3))
    rx[:, 0, 0], rx[:, 1, 1], rx[:, 1, 2], rx[:, 2, 1], rx[:, 2, 2] = 1.0, c, -s, s, c
    return rz @ rx


def _vee_skew(m: np.ndarray) -> np.ndarray:
    """``vee((M - M^T) / 2)`` (T, 3): the rotation vector of a rotation near identity."""
    return 0.5 * np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0],
                           m[:, 1, 0] - m[:, 0, 1]], axis=1)  # fmt: skip


@dataclass(frozen=True)
class WholeBody:
    """A solved motion: joint angles (T, 26) [rad] in JOINT_NAMES order, the torso's world
    position (T, 3) [m] and yaw (T,) [rad]; the largest residual of each sample (T,) [m or
    rad] but a swing sole's orientation (0 where the targets were reachable), and the largest
    orientation error of a swing sole (T,) [rad]."""

    q: np.ndarray
    base_position: np.ndarray
    base_yaw: np.ndarray
    residual: np.ndarray
    swing_tilt: np.ndarray | None = None
    base_roll: np.ndarray | None = None  #: (T,) [rad] the torso's roll it was solved for


def world_state(q: np.ndarray, base_position: np.ndarray, base_yaw: np.ndarray,
                base_roll: np.ndarray | None = None, model: RobotModel = NAO) -> dict:  # fmt: skip
    """Sole positions and rotations, CoM, in the world, of joint angles (T, n) of ``model``
    with the torso at ``base_position`` (T, 3), turned by ``base_yaw`` (T,), rolled by
    ``base_roll`` (T,) (:func:`base_rotations`): ``{"LSole", "RSole": (T, 3), "LSole_R",
    "RSole_R": (T, 3, 3), "com": (T, 3)}``."""
    return _evaluate(_legs(model), q, base_position, base_yaw, base_roll, jacobian=False)[0]


def _evaluate(legs: _Legs, q, base_position, base_yaw, base_roll=None, *, jacobian: bool,
              reuse=None):  # fmt: skip
    """``(state, jacobian, link poses)`` of ``q``; ``reuse``: the link poses of an earlier
    ``q`` with the same upper body (only the legs are recomputed)."""
    model = legs.model
    angles = dict(zip(legs.names, q.T, strict=True))
    poses = kinematics.link_poses(model, angles, reuse=reuse,
                                  changed=legs.changed if reuse is not None else frozenset())
    rz = base_rotations(base_yaw, base_roll)
    out, jac = {}, {}
    axes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    size = legs.size

    def axis_of(name):
        if name not in axes:
            j = model.joint(name)
            r, origin = poses[j.child]
            local = np.asarray(j.axis) / np.linalg.norm(j.axis)
            axes[name] = (np.einsum("tij,tj->ti", rz, r @ local),
                          base_position + np.einsum("tij,tj->ti", rz, origin))  # fmt: skip
        return axes[name]

    for name, frame in legs.soles.items():
        r, p = poses[frame.parent]
        position = base_position + np.einsum("tij,tj->ti", rz, p + r @ np.asarray(frame.origin))
        out[name], out[f"{name}_R"] = position, rz @ r
        if jacobian:
            j_pos = np.zeros((len(q), 3, size))
            j_rot = np.zeros((len(q), 3, size))
            j_pos[:, :, :3] = np.eye(3)
            j_pos[:, :, 3] = cross(np.array([0.0, 0.0, 1.0]), position - base_position)
            j_rot[:, 2, 3] = 1.0
            for column, name_j in legs.sole_chain[name]:
                axis, origin = axis_of(name_j)
                j_pos[:, :, 4 + column] += cross(axis, position - origin)
                j_rot[:, :, 4 + column] += axis
            jac[name], jac[f"{name}_R"] = j_pos, j_rot
    inertials = legs.inertials
    points = {link: base_position + np.einsum("tij,tj->ti", rz, poses[link][1]
                                              + poses[link][0] @ np.asarray(part.com))
              for link, part in inertials.items()}  # fmt: skip
    com = sum(inertials[link].mass * p for link, p in points.items()) / legs.mass
    out["com"] = com
    if jacobian:
        j_com = np.zeros((len(q), 3, size))
        j_com[:, :, :3] = np.eye(3)
        j_com[:, :, 3] = cross(np.array([0.0, 0.0, 1.0]), com - base_position)
        for (column, name_j), links in legs.carried.items():
            axis, origin = axis_of(name_j)
            share = sum(inertials[link].mass for link in links) / legs.mass
            moment = sum(inertials[link].mass * points[link] for link in links) / legs.mass
            j_com[:, :, 4 + column] += cross(axis, moment - share * origin)
        jac["com"] = j_com
    return out, jac, poses


def _nao_leg_guess(soles: dict, base: np.ndarray, yaw: np.ndarray,
                   roll: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """NAO's leg angles (T, 11) that put each ankle under its hip for the torso at ``base``
    (T, 3), ``yaw`` (T,): a planar two-link leg (the knee from the hip-ankle distance by the
    law of cosines, the pitches from its direction) rolled into the hip-ankle plane, the foot
    kept flat, hip yaw-pitch 0 - close enough for Newton to finish on the right branch."""
    thigh = -NAO.joint("LKneePitch").origin[2]  # [m]
    tibia = -NAO.joint("LAnklePitch").origin[2]  # [m]
    foot_height = -_NAO.soles["LSole"].origin[2]  # [m] ankle over sole
    rz = base_rotations(yaw, roll)
    out = np.zeros((len(yaw), len(LEG_JOINTS)))
    for side, first in (("L", 1), ("R", 6)):
        hip = np.asarray(NAO.joint(f"{side}HipYawPitch").origin)
        ankle = np.asarray(soles[f"{side}Sole"], dtype=float) + [0.0, 0.0, foot_height]
        d = np.einsum("tji,tj->ti", rz, ankle - base) - hip  # torso frame
        roll = np.arctan2(d[:, 1], -d[:, 2])
        down = np.hypot(d[:, 1], d[:, 2])
        reach = np.clip(np.hypot(d[:, 0], down), abs(thigh - tibia) + 1e-6,
                        thigh + tibia - 1e-6)  # fmt: skip
        knee = np.arccos(np.clip((reach**2 - thigh**2 - tibia**2) / (2 * thigh * tibia),
                                 -1.0, 1.0))  # fmt: skip
        pitch = np.arctan2(d[:, 0], down) + np.arctan2(tibia * np.sin(knee),
                                                       thigh + tibia * np.cos(knee))
        out[:, first: first + 5] = np.stack([roll, -pitch, knee, pitch - knee, -roll], axis=1)
    return out


def solve(upper: np.ndarray, soles: dict, com_xy: np.ndarray, torso_z: np.ndarray,
          start: WholeBody | None = None, iterations: int | None = None,
          in_air: np.ndarray | None = None, torso_roll: np.ndarray | None = None,
          model: RobotModel = NAO) -> WholeBody:  # fmt: skip
    """The whole-body solve of the module docstring. A sole in the air (``in_air`` (T, 2),
    left and right) has its orientation weighted :data:`SWING_ORIENTATION_WEIGHT`: where not
    every target can be met (an ankle at its roll limit), the swing foot tilts a little
    rather than the CoM or a sole's position giving way. ``torso_roll`` (T,) [rad]: the torso
    rolled by that much about its own x axis (default upright).

    Args:
        upper: Joint angles (T, n) [rad] of ``model``; the leg joints are replaced, the rest
            kept.
        soles: ``{"LSole", "RSole": (T, 3) [m] sole-frame positions, "LSole_yaw",
            "RSole_yaw": (T,) [rad]}`` in the world, flat on (or parallel to) the floor.
        com_xy: (T, 2) [m] the CoM's horizontal position.
        torso_z: (T,) [m] the torso origin's height.
        start: A solution to start from (the previous round's); default the bent stance.
        iterations: Newton steps (fixed; default :data:`ITERATIONS`, another robot's from
            its neutral legs :data:`OTHER_ITERATIONS`).
        model: The robot (default NAO).
    """
    legs = _legs(model)
    n = len(upper)
    q = np.array(upper, dtype=float)
    index = legs.leg_index
    if iterations is None:
        iterations = ITERATIONS if start is not None or legs is _NAO else OTHER_ITERATIONS
    if start is None:
        base = np.zeros((n, 3))
        base[:, :2], base[:, 2] = com_xy, torso_z
        yaw = 0.5 * (soles["LSole_yaw"] + soles["RSole_yaw"])
        if legs is _NAO:
            guess = _nao_leg_guess(soles, base, yaw, torso_roll)
        else:
            guess = np.tile([model.neutral.get(j, 0.0) for j in legs.unknowns], (n, 1))
        q[:, index] = np.clip(guess, legs.lower, legs.upper)
    else:
        q[:, index] = start.q[:, index]
        base, yaw = start.base_position.copy(), start.base_yaw.copy()
    legs.couple(q)
    targets = {name: yaw_matrices(np.asarray(soles[f"{name}_yaw"], dtype=float))
               for name in legs.soles}  # fmt: skip
    feet_yaw = 0.5 * (np.asarray(soles["LSole_yaw"], dtype=float)
                      + np.asarray(soles["RSole_yaw"], dtype=float))  # fmt: skip
    air = np.zeros((n, 2), bool) if in_air is None else np.asarray(in_air, dtype=bool)
    # row weights: 1 for everything but a swing sole's orientation
    weight = np.ones((n, legs.rows))
    for j, first in enumerate((3, 9)):
        weight[air[:, j], first: first + 3] = SWING_ORIENTATION_WEIGHT
    residual, tilt = np.zeros(n), np.zeros(n)
    poses = None  # the upper body's link poses, computed once: only the legs move here
    for _ in range(iterations + 1):
        state, jac, poses = _evaluate(legs, q, base, yaw, torso_roll, jacobian=True,
                                      reuse=poses)  # fmt: skip
        rows, blocks = [], []
        for name in legs.soles:
            rows.append(state[name] - soles[name])
            blocks.append(jac[name])
            error = np.einsum("tij,tkj->tik", state[f"{name}_R"], targets[name])
            rows.append(_vee_skew(error))
            blocks.append(jac[f"{name}_R"])
        rows.append(state["com"][:, :2] - com_xy)
        blocks.append(jac["com"][:, :2])
        rows.append((base[:, 2] - torso_z)[:, None])
        z_row = np.zeros((n, 1, legs.size))
        z_row[:, 0, 2] = 1.0
        blocks.append(z_row)
        if legs.yaw_row:  # the torso's yaw the feet's mean (no shared motor ties it)
            rows.append((yaw - feet_yaw)[:, None])
            yaw_row = np.zeros((n, 1, legs.size))
            yaw_row[:, 0, 3] = 1.0
            blocks.append(yaw_row)
        r = np.concatenate(rows, axis=1)
        full = weight == 1.0
        residual = np.where(full, np.abs(r), 0.0).max(axis=1)
        tilt = np.where(full, 0.0, np.abs(r)).max(axis=1)
        if _ == iterations:
            break
        r = r * weight
        j = np.concatenate(blocks, axis=1) * weight[:, :, None]
        jt = np.swapaxes(j, 1, 2)
        step = np.linalg.solve(jt @ j + DAMPING * np.eye(legs.size),
                               -np.einsum("tij,tj->ti", jt, r)[..., None])[..., 0]
        # a trust region: far from the solution (the first steps from the stance) a full
        # Newton step can fold a knee backwards
        step *= np.minimum(1.0, MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-300))[:, None]
        base = base + step[:, :3]
        yaw = yaw + step[:, 3]
        # within the joint limits (a projected Newton step): the knee's lower limit keeps the
        # solve off the mirror branch with the knee bent backwards
        q[:, index] = np.clip(q[:, index] + step[:, 4:], legs.lower, legs.upper)
        legs.couple(q)
    return WholeBody(q, base, yaw, residual, tilt, torso_roll)


__all__ = ["ITERATIONS", "LEG_JOINTS", "OTHER_ITERATIONS", "SWING_ORIENTATION_WEIGHT",
           "WholeBody", "base_rotations", "solve", "world_state", "yaw_matrices"]
