"""The refined dance: the key-poses closest to the human (eq. 16) that NAO can dance standing,
free of self-collision, within its joint, velocity and arm-effort limits, legs still dancing.

One problem over all key-poses at once (they repeat every bar: the transitions are cyclic).

Variables per key-pose (:data:`ARM_VARIABLES` + pelvis): the eight arm joints, and the torso's
position from the left sole (3, [m]) with both soles flat on the floor at
:data:`dancebench.refine.balance.STANCE` and the torso upright. The legs follow in closed form
(:func:`dancebench.refine.balance.leg_angles`): moving the torso sideways is the pelvis sway,
down the squat (knees, hips and ankles bend together), forward/back the lean of the shanks.
This is the task-space view of Nakaoka et al.'s leg task models (the waist trajectory is what
is modified), with the legs' joints the dance's only free leg motion once both feet are down.

Objective: eq. 16 "total" of each key-pose against the adapted human key-pose, in the rounded
(pseudo-Huber) form of :mod:`dancebench.refine.optimise` - hips, knees, ankles and feet count as
in eq. 16, so the squat and sway follow the dance's hips and knees.

Constraints (squared hinges with a continuation of weights, :data:`WEIGHTS`; solved to a
margin beyond the target so the check below passes at the target):

- joint limits: arms as bounds, legs as hinges; leg reach (the straight knee);
- velocity: every joint's step between key-poses within the sine transition's limit
  (:func:`dancebench.refine.variables.step_limits`, shortest spacing of each transition), the
  legs within :data:`LEG_SPEED` of it;
- arm effort: the torque the arm motors need at both ends of every transition (where the
  sine blend's acceleration peaks), ``M(q) q'' - G(q)``
  (:mod:`dancebench.robots.nao.arm_effort`), within its planned budget;
- the CoM's vertical acceleration within :data:`VERTICAL_ACCELERATION` (a squat unloads the
  soles);
- the CoM and the whole-body ZMP at every point of every transition
  (:mod:`dancebench.refine.path_balance`, the shortest and longest spacing) at least
  :data:`MARGIN` inside the support rectangle of both soles, the ZMP sideways also between
  the ankles' lines (no sole loaded outboard of its ankle, :data:`SOLE_LOAD`,
  :func:`zmp_margin`; a solve target, beyond the check): the cart-table ZMP with its
  analytic derivative, plus the angular momentum's and vertical acceleration's share
  (:func:`dancebench.refine.path_balance.segment_zmp_offset`) held fixed within each stage of
  the continuation and recomputed before the next (a fixed-point iteration; the check below
  has the last word);
- self-collision: every pair of the shared list watched at the key-poses and along each
  transition's segment, clearance :data:`CLEARANCE`
  (:func:`dancebench.refine.collision_repair.pair_distances_and_jacobian`).

The arms start from their nearest collision-free poses
(:func:`dancebench.refine.collision_repair.repair_collisions`: inside a pair the box distance
is only a depth estimate, a poor gradient), the torso 15 mm below straight legs. While the
check below fails, up to :data:`POLISH` stiffer stages aim further; a pair still short at a
few key-poses is then polished with only those key-poses' arms (and the next's) free.

It always ends feasible: the result is checked on the whole 100 Hz trajectory
(:func:`check_dance`); if a constraint is missed, the key-poses are shrunk toward
:func:`safe_stance` (a constant, collision-free stance with the CoM mid-support, feasible by
construction and checked by the tests) by the largest factor in :data:`SHRINK` that passes
(a clearance left short at a few key-poses: first only their arms, back toward the
collision-free arms the solve started from).

Single support: the dance is played with both feet planted. A quarter-beat (0.14-0.18 s on the
bundled clips) is too short to carry the CoM the 50 mm onto one sole and back within the sole
(:mod:`dancebench.refine.balance`), so no lift is kept (``single_support_kept`` reports it).

Angles in radians, positions in metres (torso frame, z-up), eq. 16 in millimetres.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from dancebench.common.balance import GRAVITY
from dancebench.refine.balance import (
    _SUPPORT_HIGH,
    _SUPPORT_LOW,
    LEG_VARIABLES,
    STANCE,
    leg_angles,
    reach_excess,
)
from dancebench.refine.collision_repair import pair_distances_and_jacobian, path_clearance
from dancebench.refine.dance_check import (
    CHECK_SAMPLES,
    CLEARANCE,
    MARGIN,
    DanceCheck,
    check_dance,
)
from dancebench.refine.optimise import F_SCALE, _rounded, distance_residuals
from dancebench.refine.path_balance import (
    segment_com,
    segment_vertical_acceleration,
    segment_zmp,
    segment_zmp_derivative,
    segment_zmp_offset,
)
from dancebench.refine.variables import (
    LOWER,
    UPPER,
    VARIABLES,
    angles_of,
    before_after_similarity,
    keep_other_joints,
    step_limits,
    variables_of,
)
from dancebench.retarget.similarity import TOTAL_LABELS, pairwise_distances
from dancebench.robots.nao.arm_effort import ARM_JOINTS, arm_torque_model, effort_budget
from dancebench.robots.nao.collision_pairs import collision_pairs

#: [m/s^2] largest vertical CoM acceleration: a squat accelerating down at a fraction of g
#: unloads the soles by that fraction (friction with them), and the cart-table ZMP neglects
#: it. Measured on the bundled salsa: without it the feet slid 56-140 mm and MuJoCo fell.
VERTICAL_ACCELERATION = 0.15 * GRAVITY
#: Fraction of the vendor's speed the legs may use (the arms: all of it, as the optimiser).
LEG_SPEED = 0.5
# The solve aims beyond the check: the ZMP's angular-momentum share is held fixed within a
# stage (it moves when the stage moves the poses), and the check samples other points.
SOLVE_MARGIN = MARGIN + 0.015
#: Least share of the weight each sole keeps in the solve, in the split of the ZMP between
#: the ankles' lines (the soles' origins, STANCE apart): at 0 the whole-body ZMP stays
#: sideways between them, so neither sole carries the weight outboard of its ankle, on its
#: outer edge, where a compliant contact lets the robot pivot. Measured on the refined dances
#: (4 clips x seeds 0-4): with the ZMP allowed 15 mm outboard (the plain solve margin),
#: MuJoCo's NAO rocked from foot to foot at ~3 Hz on three (torso roll RMS up to 0.75 deg,
#: one sole unloaded 10-14 % of the time, the CoP at its outer edge) where the rigid engines'
#: stood flat; between the lines all 20 stood flat in every engine (CoP >= 6 mm inside),
#: the legs' motion and eq. 16 as before; at 0.10 likewise (>= 5 mm), the legs' motion
#: ratio 0.12 -> 0.10.
SOLE_LOAD = 0.0
SOLVE_CLEARANCE = CLEARANCE + 0.006
WATCH = 0.040  # [m] pairs closer than this at the start or after a round are watched
PATH_SAMPLES = 11  # points inside each transition checked for clearance during the solve
#: Constraint weights of the continuation [1/m or 1/rad, against metres of rounded eq. 16]
WEIGHTS = (10.0, 100.0, 1000.0)
MAX_NFEV = 30  # per stage
ROUNDS = 2  # solve, watch newly close pairs, solve again
POLISH = 2  # stiffer stages while the check fails
#: Factors tried, largest first, when the solved dance fails its check (0: the stance).
SHRINK = (0.9, 0.75, 0.6, 0.45, 0.3, 0.15, 0.0)
ARM_VARIABLES = tuple(v for v in VARIABLES if "Shoulder" in v or "Elbow" in v)
_ARM = np.array([VARIABLES.index(v) for v in ARM_VARIABLES])
_LEG = np.array([VARIABLES.index(v) for v in LEG_VARIABLES])
_U = len(ARM_VARIABLES) + 3  # variables per key-pose
# columns of the arm torque model (dancebench.robots.nao.arm_effort) for each arm variable
_TORQUE = np.array([ARM_JOINTS.index(v) for v in ARM_VARIABLES])
_FD = 1e-6  # [m] finite-difference step of the pelvis
_FD_ANGLE = 1e-6  # [rad] finite-difference step of the arm torque model
#: Straight-leg torso height from the left sole is 0.333 m; the squat starts 15 mm below it.
_PELVIS_START = np.array([0.005, -0.050, 0.318])
#: Arms of the stance: hanging by the sides, elbows slightly bent (NAOqi's rest-like pose).
_STANCE_ARMS = {"LShoulderPitch": 1.45, "LShoulderRoll": 0.25, "LElbowYaw": -1.2,
                "LElbowRoll": -0.45, "RShoulderPitch": 1.45, "RShoulderRoll": -0.25,
                "RElbowYaw": 1.2, "RElbowRoll": 0.45}  # fmt: skip


def pose_variables(u: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Variables (n, 19) [rad] from task variables ``u`` (n, 11): arms, then the torso
    position from the left sole [m] (legs by closed form)."""
    u = np.atleast_2d(u)
    x = np.zeros((len(u), len(VARIABLES))) if base is None else base.copy()
    x[:, _ARM] = u[:, : len(_ARM)]
    legs = leg_angles(u[:, len(_ARM):])
    x[:, _LEG] = np.stack([legs[v] for v in LEG_VARIABLES], axis=1)
    return x


def arm_torque_terms(x: np.ndarray):
    """The arm torque model (:func:`dancebench.robots.nao.arm_effort.arm_torque_model`) at
    variables ``x`` (n, 19), ordered as ARM_VARIABLES: mass matrix (n, 8, 8), gravity (n, 8)
    and their derivatives (n, 8, 8, 8) / (n, 8, 8) with respect to the arm variables (last
    axis; central differences: the two arms do not touch each other's terms, so a left and a
    right column share a step, and all steps go through the model at once)."""
    n, m = len(x), len(_ARM)
    half = m // 2
    steps = [x]
    for c in range(half):
        for sign in (1.0, -1.0):
            v = x.copy()
            v[:, [_ARM[c], _ARM[c + half]]] += sign * _FD_ANGLE
            steps.append(v)
    mass, gravity = arm_torque_model(angles_of(np.concatenate(steps)))
    mass = mass[:, _TORQUE][:, :, _TORQUE].reshape(len(steps), n, m, m)
    gravity = gravity[:, _TORQUE].reshape(len(steps), n, m)
    d_mass, d_gravity = np.zeros((n, m, m, m)), np.zeros((n, m, m))
    left = np.arange(m) < half
    for c in range(half):
        dm = (mass[1 + 2 * c] - mass[2 + 2 * c]) / (2 * _FD_ANGLE)
        dg = (gravity[1 + 2 * c] - gravity[2 + 2 * c]) / (2 * _FD_ANGLE)
        d_mass[:, :, :, c] = dm * (left[:, None] & left[None, :])
        d_mass[:, :, :, c + half] = dm * (~left[:, None] & ~left[None, :])
        d_gravity[:, left, c] = dg[:, left]
        d_gravity[:, ~left, c + half] = dg[:, ~left]
    return mass[0], gravity[0], d_mass, d_gravity


def _leg_jacobian(pelvis: np.ndarray) -> np.ndarray:
    """d(leg variables)/d(torso position) (n, 10, 3) [rad/m] (central differences of the
    closed form)."""
    out = np.zeros((len(pelvis), len(_LEG), 3))
    for c in range(3):
        step = np.zeros(3)
        step[c] = _FD
        hi, lo = leg_angles(pelvis + step), leg_angles(pelvis - step)
        out[:, :, c] = np.stack([(hi[v] - lo[v]) / (2 * _FD) for v in LEG_VARIABLES], axis=1)
    return out


def _x_jacobian(pelvis: np.ndarray) -> np.ndarray:
    """d x / d u (n, 19, 11)."""
    out = np.zeros((len(pelvis), len(VARIABLES), _U))
    out[:, _ARM, np.arange(len(_ARM))] = 1.0
    out[:, _LEG[:, None], len(_ARM) + np.arange(3)] = _leg_jacobian(pelvis)
    return out


def _outside(points: np.ndarray, d_points: np.ndarray, margin):
    """How far (..., 4) points (..., 2) are closer than ``margin`` [m] (a number, or (2,):
    forward and sideways) to each rectangle side, and its derivative (..., 4, m) from the
    points' (..., 2, m)."""
    low = (_SUPPORT_LOW + margin) - points
    high = points - (_SUPPORT_HIGH - margin)
    over = np.concatenate([low, high], axis=-1)
    active = (over > 0)[..., None]
    d = np.concatenate([-d_points, d_points], axis=-2) * active
    return np.maximum(over, 0.0), d


def zmp_margin(margin: float, sole_load: float = SOLE_LOAD) -> np.ndarray:
    """Margins (2,) [m] (forward, sideways) of the ZMP from the support rectangle's sides
    that keep it ``margin`` inside and, sideways, between the ankles' lines with each sole
    carrying at least ``sole_load`` of the weight (:data:`SOLE_LOAD`)."""
    left, right = 0.0, float(STANCE[1])  # the soles' origins, from the left one [m]
    band = (right + sole_load * (left - right), left - sole_load * (left - right))
    sideways = max(band[0] - _SUPPORT_LOW[1], _SUPPORT_HIGH[1] - band[1])
    return np.array([margin, max(margin, sideways)])


def support_residuals(com, d_com, spacing, margin, zmp_offset=0.0, zmp_margins=None):
    """Support shortfalls per transition (n, r) [m] of the CoM and the ZMPs along each
    segment ``C(w)`` (n, k, 3) played in ``spacing`` (n, spacings) [s], and their
    derivatives (n, r, 19) with respect to the segment's first and last key-pose, given
    ``d_com`` (n, k, 3, 19) = dC/dx at each point (:func:`segment_com`). ``zmp_offset``
    (n, spacings, k, 2) [m] is added to the cart-table ZMP (held fixed: the whole body's
    ZMP is the cart-table one plus :func:`dancebench.refine.path_balance.segment_zmp_offset`
    of the iterate the stage starts from). The CoM is kept ``margin`` [m] inside, the ZMP
    ``zmp_margins`` (2,) [m] (forward, sideways; default ``margin`` both)."""
    n, k = com.shape[:2]
    w = np.linspace(0.0, 1.0, k)
    zmp = segment_zmp(com, spacing) + zmp_offset
    zmp_margins = margin if zmp_margins is None else np.asarray(zmp_margins, dtype=float)
    out = []
    for weight in (1.0 - w, w):
        d = d_com * weight[None, :, None, None]
        c_r, c_d = _outside(com[..., :2], d[:, :, :2], margin)
        z_r, z_d = _outside(zmp, segment_zmp_derivative(com, d, spacing), zmp_margins)
        a, a_d = segment_vertical_acceleration(com, d, spacing)
        a_r = np.maximum(np.abs(a) - VERTICAL_ACCELERATION, 0.0) / GRAVITY
        a_d = a_d * (np.sign(a) * (a_r > 0))[..., None] / GRAVITY
        out.append(np.concatenate([c_d.reshape(n, -1, d.shape[-1]),
                                   z_d.reshape(n, -1, d.shape[-1]),
                                   a_d.reshape(n, -1, d.shape[-1])], axis=1))  # fmt: skip
    values = np.concatenate([c_r.reshape(n, -1), z_r.reshape(n, -1), a_r.reshape(n, -1)],
                            axis=1)  # fmt: skip
    return values, out[0], out[1]


_ZMP_MARGINS = zmp_margin(SOLVE_MARGIN)


class _Problem:
    def __init__(self, base, target, spacing_min, spacing_range, pairs, weight, clearance,
                 zmp_offset=0.0):
        self.base, self.target, self.pairs, self.weight = base, target, pairs, weight
        self.zmp_offset = zmp_offset
        self.clearance = clearance
        self.n = len(base)
        self.next = (np.arange(self.n) + 1) % self.n
        self.limit = step_limits(spacing_min)
        self.limit[:, _LEG] *= LEG_SPEED
        # the sine blend's peak acceleration is (pi^2 / 2) step / T^2, at both ends
        self.peak = 0.5 * np.pi**2 / np.asarray(spacing_min, dtype=float) ** 2
        self.budget = effort_budget()[_TORQUE]
        self.spacing = spacing_range
        self.s = (np.arange(PATH_SAMPLES) + 1.0) / (PATH_SAMPLES + 1.0)
        self._key = None

    def _evaluate(self, flat):
        if self._key is not None and np.array_equal(flat, self._key):
            return self._value
        n, w = self.n, self.weight
        u = flat.reshape(n, _U)
        x = pose_variables(u, self.base)
        dx = _x_jacobian(u[:, len(_ARM):])  # (n, 19, 11)
        blocks, jacs = [], []  # residual blocks (n, r) and their jacobians on own/next pose

        # eq. 16, rounded
        e, d_jac = distance_residuals(x, self.target)
        t, slope = _rounded(e, F_SCALE)
        blocks.append(t)
        jacs.append((np.einsum("npv,nvu->npu", d_jac * slope[..., None], dx), None))

        # velocity
        step = x[self.next] - x
        over = np.abs(step) - self.limit
        on = over > 0
        blocks.append(w * np.maximum(over, 0.0))
        g = w * np.sign(step) * on
        jacs.append((-g[:, :, None] * dx, g[:, :, None] * dx[self.next]))

        # arm effort at both ends of every transition (the blend's acceleration peaks there,
        # +-(pi^2 / 2) step / T^2 for every joint at once), as a fraction of the budget
        mass, gravity, d_mass, d_gravity = arm_torque_terms(x)
        arm_step = step[:, _ARM]
        for sign, at, on_own in ((1.0, np.arange(n), True), (-1.0, self.next, False)):
            peak = sign * self.peak[:, None, None]
            torque = np.einsum("nij,nj->ni", peak * mass[at], arm_step) - gravity[at]
            over = np.abs(torque) / self.budget - 1.0
            blocks.append(w * np.maximum(over, 0.0))
            g = (w * np.sign(torque) * (over > 0) / self.budget)[:, :, None]
            # d torque / d (arms of the pose the model is evaluated at), (n, 8, 8)
            d_at = np.einsum("nijc,nj->nic", peak[..., None] * d_mass[at], arm_step) \
                - d_gravity[at]
            d_step = peak * mass[at]
            d_own = np.zeros((n, len(_ARM), _U))
            d_next = np.zeros((n, len(_ARM), _U))
            d_own[:, :, : len(_ARM)] = g * (-d_step + (d_at if on_own else 0.0))
            d_next[:, :, : len(_ARM)] = g * (d_step + (0.0 if on_own else d_at))
            jacs.append((d_own, d_next))

        # leg joint limits and reach
        legs = x[:, _LEG]
        low, high = LOWER[_LEG] - legs, legs - UPPER[_LEG]
        blocks.append(w * np.maximum(np.concatenate([low, high], axis=1), 0.0))
        sign = np.concatenate([-(low > 0.0).astype(float), (high > 0.0).astype(float)], axis=1)
        dleg = np.concatenate([dx[:, _LEG], dx[:, _LEG]], axis=1)
        jacs.append((w * sign[:, :, None] * dleg, None))
        pelvis = u[:, len(_ARM):]
        reach = reach_excess(pelvis)
        blocks.append(w * reach)
        dr = np.zeros((n, 2, _U))
        for c in range(3):
            step_c = np.zeros(3)
            step_c[c] = _FD
            dr[:, :, len(_ARM) + c] = w * (reach_excess(pelvis + step_c)
                                           - reach_excess(pelvis - step_c)) / (2 * _FD)
        jacs.append((dr, None))

        # support along every transition (analytic derivative of the CoM path)
        com, d_com = segment_com(x, x[self.next], jacobian=True)
        r, d_own, d_next = support_residuals(com, d_com, self.spacing, SOLVE_MARGIN,
                                             self.zmp_offset, _ZMP_MARGINS)
        blocks.append(w * r)
        jacs.append((w * np.einsum("nrv,nvu->nru", d_own, dx),
                     w * np.einsum("nrv,nvu->nru", d_next, dx[self.next])))

        # self-collision at the key-poses and along the segments
        if self.pairs:
            configs = np.concatenate([x[:, None], x[:, None] + step[:, None]
                                      * self.s[None, :, None]], axis=1)  # (n, 1 + S, 19)
            d, dj = pair_distances_and_jacobian(configs.reshape(-1, len(VARIABLES)),
                                                self.pairs, VARIABLES)  # fmt: skip
            k, p = configs.shape[1], len(self.pairs)
            d, dj = d.reshape(n, k, p), dj.reshape(n, k, p, len(VARIABLES))
            short = self.clearance - d
            blocks.append(w * np.maximum(short, 0.0).reshape(n, -1))
            active = -w * dj * (short > 0)[..., None]
            frac = np.concatenate([[0.0], self.s])[None, :, None, None]
            jo = np.einsum("nkpv,nvu->nkpu", active * (1 - frac), dx).reshape(n, k * p, _U)
            jn = np.einsum("nkpv,nvu->nkpu", active * frac, dx[self.next]).reshape(n, k * p, _U)
            jacs.append((jo, jn))

        values = np.concatenate([b.ravel() for b in blocks])
        rows, cols, vals = [], [], []
        row = 0
        for block, (j_own, j_next) in zip(blocks, jacs, strict=True):
            r = block.shape[1]
            rr = row + np.arange(n * r).reshape(n, r)
            for poses, part in ((np.arange(n), j_own), (self.next, j_next)):
                if part is None:
                    continue
                keep = part != 0.0
                cc = np.broadcast_to((poses[:, None] * _U + np.arange(_U))[:, None, :], part.shape)
                rows.append(np.broadcast_to(rr[:, :, None], part.shape)[keep])
                cols.append(cc[keep])
                vals.append(part[keep])
            row += n * r
        jac = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                np.concatenate(cols))), shape=(len(values), n * _U))  # fmt: skip
        self._key, self._value = flat.copy(), (values, jac)
        return self._value

    def fun(self, flat):
        return self._evaluate(flat)[0]

    def jac(self, flat):
        return self._evaluate(flat)[1]


def spacing_range(meter, duration_s: float, resolution: str = "quarter") -> np.ndarray:
    """Shortest and longest time [s] (n_classes, 2) from key-pose ``c`` to ``c + 1`` in the
    trajectory built on ``meter`` over ``duration_s``."""
    from dancebench.common.errors import RetargetError
    from dancebench.retarget.trajectory import keypose_schedule

    times, classes, n = keypose_schedule(meter, duration_s, resolution)
    low, high = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(low, classes[:-1], np.diff(times))
    np.maximum.at(high, classes[:-1], np.diff(times))
    if not np.isfinite(low).all():
        raise RetargetError("the trajectory is too short to contain every key-pose transition")
    return np.stack([low, high], axis=1)


def safe_stance() -> np.ndarray:
    """Task variables (11,) of the fallback stance: arms by the sides, knees bent, the torso
    placed so that the CoM is mid-support (a few fixed-point steps of the CoM offset)."""
    arms = np.array([_STANCE_ARMS[v] for v in ARM_VARIABLES])
    pelvis = _PELVIS_START.copy()
    centre = 0.5 * (_SUPPORT_LOW + _SUPPORT_HIGH)
    for _ in range(5):
        from dancebench.refine.path_balance import com_from_left_sole

        com = com_from_left_sole(pose_variables(np.concatenate([arms, pelvis])[None]))[0]
        pelvis[:2] += centre - com[:2]
    return np.concatenate([arms, pelvis])


@dataclass(frozen=True)
class DanceRefinement:
    """The refined key-poses and what the refinement did.

    Attributes:
        angles: All 26 joints -> (n,) [rad], the key-poses the trajectory plays.
        start: The key-poses it started from (the retargeted ones), same form.
        eq16_mm / start_eq16_mm: eq. 16 per group (n,) [mm] against the adapted key-poses.
        check: :class:`DanceCheck` of the result (always ``ok``).
        solved_check: The check of the solve's result before any shrinking.
        shrink: Factor toward :func:`safe_stance` the result kept (1: the solve's key-poses).
        evaluations: Residual evaluations of the solve.
        seconds: Wall time [s].
    """

    angles: dict[str, np.ndarray]
    start: dict[str, np.ndarray]
    eq16_mm: dict[str, np.ndarray]
    start_eq16_mm: dict[str, np.ndarray]
    check: DanceCheck
    solved_check: DanceCheck
    shrink: float
    evaluations: int
    seconds: float


def _restricted(problem: _Problem, full: np.ndarray, cols: np.ndarray):
    """``problem``'s residuals and Jacobian as functions of the variables ``cols`` alone, the
    others held at ``full``'s values, and the map back to all variables."""

    def put(z):
        out = full.copy()
        out[cols] = z
        return out

    return (lambda z: problem.fun(put(z))), (lambda z: problem.jac(put(z))[:, cols]), put


def _start(x0: np.ndarray) -> np.ndarray:
    """Task variables (n, 11) at the start: the retargeted arms, the torso at the start."""
    u = np.zeros((len(x0), _U))
    u[:, : len(_ARM)] = x0[:, _ARM]
    u[:, len(_ARM):] = _PELVIS_START
    return u


def _watched(x: np.ndarray, pairs) -> list:
    at, along = path_clearance(x, CHECK_SAMPLES, pairs)
    nearest = np.minimum(at.min(axis=0), along.min(axis=(0, 1)))
    return [pair for pair, d in zip(pairs, nearest, strict=True) if d < WATCH]


_ARM_LINKS = {"L": ("LBicep", "LForeArm", "l_wrist"), "R": ("RBicep", "RForeArm", "r_wrist")}


def _only_clearance_short(check: DanceCheck) -> bool:
    """Whether a failed check misses only self-collision clearance (at some key-poses)."""
    return bool(check.colliding_keyposes) and check.zmp_margin_m >= MARGIN - 1e-4 \
        and check.com_margin_m >= MARGIN - 1e-4 and check.speed_excess <= 0 \
        and check.limit_excess_rad <= 1e-9 and check.effort_excess <= 0


def _short_keyposes(check: DanceCheck, n: int) -> np.ndarray:
    """The key-poses (n,) bool a clearance is short at, and the next of each (which ends the
    transition it is short along)."""
    short = np.zeros(n, bool)
    short[list(check.colliding_keyposes)] = True
    return short | np.roll(short, 1)


def _short_arms(pairs_left) -> np.ndarray:
    """Which of :data:`ARM_VARIABLES` (8,) belong to an arm in the pairs left short
    (``"link|link"``); all of them if none of those pairs has an arm link."""
    links = {link for pair in pairs_left for link in pair.split("|")}
    sides = [side for side, names in _ARM_LINKS.items() if links & set(names)]
    if not sides:
        return np.ones(len(ARM_VARIABLES), bool)
    return np.array([v[0] in sides for v in ARM_VARIABLES])


def _fall_back(u, check, base, meter, duration_s, start):
    """The solve's task variables if they pass :func:`check_dance`; else shrunk: when only
    a self-collision is left, first the arm(s) in the pairs left short (:func:`_short_arms`)
    at the key-poses it is at (and at the next, which ends its transition) toward their
    collision-free start (``start`` (n, 11): the repaired arms the solve began from), then
    those key-poses toward :func:`safe_stance`;
    if that is not enough, all key-poses toward the stance. Factor 0 is the stance itself,
    which passes (checked by the tests), so this always ends feasible.

    Returns: (u, its check, the smallest factor applied)."""
    if check.ok:
        return u, check, 1.0
    stance = safe_stance()
    n = len(u)
    if _only_clearance_short(check):
        some = _short_keyposes(check, n)
        arms = np.zeros(_U, bool)
        arms[: len(_ARM)] = _short_arms(check.pairs_left)
        for toward, moved in ((start, some[:, None] & arms), (stance, some[:, None])):
            for factor in SHRINK:
                trial = np.where(moved, toward + factor * (u - toward), u)
                trial_check = check_dance(pose_variables(trial, base), meter, duration_s)
                if trial_check.ok:
                    return trial, trial_check, factor
    for factor in SHRINK:
        trial = stance + factor * (u - stance)
        trial_check = check_dance(pose_variables(trial, base), meter, duration_s)
        if trial_check.ok:
            break
    return trial, trial_check, factor


def refine_dance(
    keypose_angles: Mapping[str, np.ndarray],
    target: Mapping[str, np.ndarray],
    meter,
    duration_s: float,
) -> DanceRefinement:
    """The refined dance (module docstring) of cyclic key-poses.

    Args:
        keypose_angles: NAOqi joint -> (n,) [rad], the retargeted key-poses (warm start for
            the arms; joints outside VARIABLES are kept).
        target: The adapted key-poses, label -> (n, 3) [m] (eq. 16's reference).
        meter, duration_s: The beat grid and the dance's length [s] (the trajectory's spacing).
    """
    from dancebench.refine.optimise import keypose_spacing

    begin = time.perf_counter()
    x0 = np.clip(variables_of(keypose_angles), LOWER, UPPER)
    n = len(x0)
    spacing = spacing_range(meter, duration_s)
    spacing_min = keypose_spacing(meter, duration_s)
    # Overlapping boxes have a poor distance gradient (a depth estimate): start the arms
    # from the nearest collision-free ones (in the start's own stance) so the solve begins
    # outside every pair
    from dancebench.refine.collision_repair import repair_collisions

    start_arms = variables_of(repair_collisions(angles_of(x0), spacing_min,
                                                joints=ARM_VARIABLES).angles)[:, _ARM]
    distances = pairwise_distances({k: np.asarray(target[k]) for k in TOTAL_LABELS}, TOTAL_LABELS)
    all_pairs = collision_pairs()
    u = _start(x0)
    u[:, : len(_ARM)] = start_arms
    start_u = u.copy()
    base = np.zeros_like(x0)
    lower = np.tile(np.concatenate([LOWER[_ARM], [-np.inf] * 3]), n)
    upper = np.tile(np.concatenate([UPPER[_ARM], [np.inf] * 3]), n)
    watched: list = []
    evaluations = 0

    def solve(u, weights, clearance, free=None):
        """The continuation over ``weights``; ``free`` (n, _U) bool: the variables it may
        move (default all; the others stay as in ``u``)."""
        nonlocal evaluations
        free = np.ones((n, _U), bool) if free is None else free
        cols = np.flatnonzero(free.ravel())
        for weight in weights:
            x = pose_variables(u, base)
            offset = segment_zmp_offset(x, x[np.roll(np.arange(n), -1)], spacing)
            problem = _Problem(base, distances, spacing_min, spacing, watched, weight, clearance,
                               offset)
            full = np.clip(u.ravel(), lower, upper)
            fun, jac, put = _restricted(problem, full, cols)
            result = least_squares(fun, full[cols], jac=jac,
                                   bounds=(lower[cols], upper[cols]), method="trf",
                                   tr_solver="lsmr", max_nfev=MAX_NFEV, ftol=1e-5,
                                   xtol=1e-8)  # fmt: skip
            u, evaluations = put(result.x).reshape(n, _U), evaluations + int(result.nfev)
        return u

    def watch_close(u) -> bool:
        """Watch the pairs now closer than WATCH; whether there were new ones."""
        new = [p for p in _watched(pose_variables(u, base), all_pairs) if p not in watched]
        watched.extend(new)
        return bool(new)

    for _ in range(ROUNDS):
        if not watch_close(u) and watched:
            break
        u = solve(u, WEIGHTS, SOLVE_CLEARANCE)
    solved_check = check_dance(pose_variables(u, base), meter, duration_s)
    # the box distances are not smooth: a pair can stay a little short after the
    # continuation; a stiffer stage aiming further usually clears it
    for extra in range(POLISH):
        if solved_check.ok:
            break
        watch_close(u)
        u = solve(u, (10.0 * WEIGHTS[-1],), SOLVE_CLEARANCE + 0.004 * (extra + 1))
        solved_check = check_dance(pose_variables(u, base), meter, duration_s)
    if not solved_check.ok and _only_clearance_short(solved_check):
        # A pair left short at a few key-poses: the whole problem's stiff stages trade it
        # against every other residual of the dance; with only the arms of those key-poses
        # (and of the next, which ends their transitions) free, the clearance hinge meets
        # just the eq. 16 of those poses and their transitions' limits.
        watch_close(u)
        free = _short_keyposes(solved_check, n)[:, None] & (np.arange(_U) < len(_ARM))[None, :]
        trial = solve(u, (10.0 * WEIGHTS[-1],), SOLVE_CLEARANCE + 0.004 * (POLISH + 1), free)
        trial_check = check_dance(pose_variables(trial, base), meter, duration_s)
        if trial_check.ok:
            u, solved_check = trial, trial_check
    u, check, kept = _fall_back(u, solved_check, base, meter, duration_s, start_u)
    x = pose_variables(u, base)
    angles, start_angles = angles_of(x), angles_of(x0)
    keep_other_joints(angles, start_angles, keypose_angles)
    eq16_mm, start_eq16_mm = before_after_similarity(target, angles, start_angles)
    return DanceRefinement(
        angles=angles,
        start=start_angles,
        eq16_mm=eq16_mm,
        start_eq16_mm=start_eq16_mm,
        check=check,
        solved_check=solved_check,
        shrink=kept,
        evaluations=evaluations,
        seconds=time.perf_counter() - begin,
    )


__all__ = [
    "ARM_VARIABLES", "CLEARANCE", "MARGIN", "DanceCheck", "DanceRefinement", "check_dance",
    "SOLE_LOAD", "arm_torque_terms", "pose_variables", "refine_dance", "safe_stance",
    "spacing_range", "support_residuals", "zmp_margin",
]  # fmt: skip
