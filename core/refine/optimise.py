"""Similarity-optimal retargeting: NAO joint angles that minimise eq. 16 (beyond the paper).

The analytic extraction (:mod:`dancebench.retarget.analytic`, eqs. 6-15) matches one segment
direction at a time and, as the paper's conclusion says, only approximates the legs. Here the
angles are chosen to reproduce the key-pose's *internal distances*, which is what eq. 16 scores,
starting from the analytic angles (clamped), within NAO's joint limits, with the one HipYawPitch
motor and within the joint velocity limits between consecutive key-poses.

Objective, per pose, over the 136 label pairs of eq. 16's "total"
(:data:`dancebench.retarget.similarity.TOTAL_LABELS`), ``e_ij = |r_i - r_j| - |p_i - p_j|`` [m]
with ``p`` the key-pose and ``r = robot_points(q)``::

    C(q) = sum_ij  F^2 (sqrt(1 + (e_ij / F)^2) - 1)          F = F_SCALE = 1 mm

the pseudo-Huber form of ``F |e_ij|``: ``F (|e| - F) <= F^2 (sqrt(1 + (e/F)^2) - 1) <= F |e|``,
so ``eq16 - 136 F <= C / F <= eq16`` (in the same units): it *is* eq. 16, with the kink of each
absolute value rounded off over one millimetre so that a least-squares solver can take it
(:func:`smoothed_eq16`). Distances are frame-free, so no frame alignment is needed, and no
weights are invented: every pair counts as in eq. 16. The arm and leg scores are sub-sums of
the total, so they are reported but not minimised on their own; they may move either way.

Variables (:data:`VARIABLES`, 19 per pose): the four joints of each arm, HipYawPitch once for
both legs, and HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll of each leg. No other joint
moves a label (head, wrists and hands stay at 0, as in the analytic extraction).

Constraints:

- joint limits are the solver's bounds (``dancebench.robots.nao.limits()``);
- velocity: between key-poses ``dt`` apart the sine transition of
:mod:`dancebench.retarget.trajectory` peaks
  at ``pi |dq| / (2 dt)``, so ``|dq| <= 2 dt v_max / pi`` (times :data:`VELOCITY_MARGIN`). It
  couples the poses, so all poses are solved at once with a squared-hinge penalty whose weight
  grows over :data:`PENALTY_WEIGHTS` (a continuation: a weak penalty first lets the poses find
  a compatible branch, the strong one then enforces it); whatever excess the penalty leaves
  (micro-radians) is removed by :func:`enforce_step_limits`, so the limits hold exactly.

Solver: :func:`scipy.optimize.least_squares` (trust-region reflective, bounded), warm-started
at the clamped analytic angles, with an analytic Jacobian (a label's derivative is
``axis x (label - joint origin)`` for each joint above it), sparse over poses (``lsmr``).
Angles are radians, positions metres in NAO's torso frame (z-up), eq. 16 in millimetres.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from dancebench.common.errors import RetargetError
from dancebench.common.rotations import cross
from dancebench.refine.variables import (
    LOWER,
    UPPER,
    VARIABLES,
    angles_of,
    before_after_similarity,
    step_limits,
    variables_of,
)
from dancebench.retarget.analytic import nao_angles
from dancebench.retarget.limits import clamp_to_limits
from dancebench.retarget.similarity import TOTAL_LABELS, pairwise_distances
from dancebench.robots.nao import MIMIC, joint, joints_above
from dancebench.robots.nao.description import JOINTS
from dancebench.robots.nao.kinematics import link_poses
from dancebench.robots.nao.labels import FOOT_POINT

F_SCALE = 1e-3  # [m] the width over which each |e| of eq. 16 is rounded off
#: Penalty weights [m/rad] of the continuation: a radian of excess costs as much as this many
#: metres of distance error.
PENALTY_WEIGHTS = (0.1, 1.0, 10.0)
MAX_NFEV = 100  # residual evaluations per stage of the continuation
# Relative cost change that ends a stage: tighter tolerances (1e-6, 1e-8) were measured to
# change no clip's mean eq. 16 by 0.1 % and take 1.6-2x the evaluations.
FTOL = 1e-5
# Inner (lsmr) tolerances: a trust-region step needs no more; halves the time, same optimum.
_LSMR = {"atol": 1e-4, "btol": 1e-4}

# --- kinematics of the labels -----------------------------------------------------------------
# Each label rides on a link at an offset (robot_points' definitions); CSH and CHIP are
# midpoints of two others.
_ON_LINK = {
    "HEAD": ("HeadPitch", None),
    **{f"{s}SH": (f"{s}ShoulderPitch", None) for s in "LR"},
    **{f"{s}ELB": (f"{s}ElbowYaw", None) for s in "LR"},
    **{f"{s}HND": (f"{s}WristYaw", None) for s in "LR"},
    **{f"{s}HIP": (f"{s}HipYawPitch", None) for s in "LR"},
    **{f"{s}KNEE": (f"{s}KneePitch", None) for s in "LR"},
    **{f"{s}ANK": (f"{s}AnklePitch", None) for s in "LR"},
    **{f"{s}FOOT": (f"{s}AnkleRoll", FOOT_POINT) for s in "LR"},
}
_MIDPOINTS = {"CSH": ("LSH", "RSH"), "CHIP": ("LHIP", "RHIP")}
_LINKED = tuple(_ON_LINK)  # the labels computed directly, in this order


_MOVING = tuple(j.name for j in JOINTS if MIMIC.get(j.name, j.name) in VARIABLES)
# _JOINT_OF[label, variable]: index into _MOVING of the joint through which the variable moves
# the label (the hip variable moves left labels through LHipYawPitch, right ones through
# RHipYawPitch), or -1 where it does not move it.
_JOINT_OF = np.full((len(_LINKED), len(VARIABLES)), -1)
for _l, _label in enumerate(_LINKED):
    for _name in joints_above(joint(_ON_LINK[_label][0]).child):
        if MIMIC.get(_name, _name) in VARIABLES:
            _JOINT_OF[_l, VARIABLES.index(MIMIC.get(_name, _name))] = _MOVING.index(_name)
_MOVES = _JOINT_OF >= 0
_AXES = np.array([np.asarray(joint(j).axis) / np.linalg.norm(joint(j).axis) for j in _MOVING])
_ORDER = [(_LINKED + tuple(_MIDPOINTS)).index(k) for k in TOTAL_LABELS]
_PAIR_I, _PAIR_J = np.triu_indices(len(TOTAL_LABELS), k=1)


def label_points_and_jacobian(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NAO's labels in pose ``x`` and their derivatives with respect to the variables.

    Args:
        x: Variables [rad], shape (poses, 19) in :data:`VARIABLES` order.

    Returns:
        points: (poses, 17, 3) [m], :data:`dancebench.retarget.similarity.TOTAL_LABELS` in NAO's
        torso frame
            (equal to :func:`dancebench.robots.nao.labels.robot_points`).
        jacobian: (poses, 17, 19, 3) [m/rad].
    """
    x = np.atleast_2d(x)
    poses = link_poses(angles_of(x))
    on_links = []
    for name, offset in _ON_LINK.values():
        rotation, position = poses[joint(name).child]
        on_links.append(position if offset is None else position + rotation @ offset)
    points = np.stack(on_links, axis=1)  # (n, linked, 3)
    axes = np.stack(
        [poses[joint(j).child][0] @ _AXES[k] for k, j in enumerate(_MOVING)], axis=1
    )  # world axes (n, joints, 3): a joint's rotation leaves its own axis unchanged
    origins = np.stack([poses[joint(j).child][1] for j in _MOVING], axis=1)
    index = np.where(_MOVES, _JOINT_OF, 0)
    jac = cross(axes[:, index], points[:, :, None, :] - origins[:, index])
    jac *= _MOVES[None, :, :, None]
    mids = [(_LINKED.index(a), _LINKED.index(b)) for a, b in _MIDPOINTS.values()]
    points = np.concatenate([points] + [0.5 * (points[:, [a]] + points[:, [b]]) for a, b in mids],
                            axis=1)  # fmt: skip
    jac = np.concatenate([jac] + [0.5 * (jac[:, [a]] + jac[:, [b]]) for a, b in mids], axis=1)
    return points[:, _ORDER], jac[:, _ORDER]


def distance_residuals(x: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``e_ij = |r_i - r_j| - d_ij`` per pose and pair [m], and its Jacobian.

    Args:
        x: Variables (poses, 19) [rad].
        target: The key-pose's pair distances (poses, 136) [m]
            (:func:`dancebench.retarget.similarity.pairwise_distances` over TOTAL_LABELS).

    Returns:
        residuals (poses, 136) [m] and their Jacobian (poses, 136, 19) [m/rad].
    """
    points, jac = label_points_and_jacobian(x)
    delta = points[:, _PAIR_I] - points[:, _PAIR_J]
    distance = np.sqrt(np.einsum("npc,npc->np", delta, delta))
    unit = delta / np.maximum(distance, 1e-12)[..., None]
    d_jac = np.einsum("npvc,npc->npv", jac[:, _PAIR_I] - jac[:, _PAIR_J], unit)
    return distance - target, d_jac


def smoothed_eq16(e: np.ndarray, f: float = F_SCALE) -> np.ndarray:
    """The objective's per-pose value divided by ``f`` [mm]: ``sum f (sqrt(1+(e/f)^2) - 1)``
    over the last axis of ``e`` [m]. Between eq. 16 minus ``pairs x f`` and eq. 16."""
    return 1e3 * (f * (np.sqrt(1.0 + (np.asarray(e) / f) ** 2) - 1.0)).sum(axis=-1)


def _rounded(e: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``t`` with ``t^2 = 2 f^2 (sqrt(1 + (e/f)^2) - 1)``, sign of ``e``, and dt/de."""
    root = np.sqrt(1.0 + (e / f) ** 2)
    t = np.sign(e) * f * np.sqrt(2.0 * (root - 1.0))
    small = np.abs(e) < 1e-6 * f  # t = e (1 - e^2 / 8 f^2 ...) there: slope 1
    slope = np.where(small, 1.0, e / (root * np.where(small, 1.0, t)))
    return np.where(small, e, t), slope


def enforce_step_limits(
    x: np.ndarray, a: np.ndarray, b: np.ndarray, limit: np.ndarray, sweeps: int = 200
) -> np.ndarray:
    """Variables (poses, 19) with every step ``x[b] - x[a]`` within ``limit`` (transitions, 19).

    Each step still beyond its limit is shortened, both ends moving halfway, within the joint
    bounds; repeated until none is left (the penalty leaves micro-radians, a cold start may
    need many sweeps).
    """
    x = np.array(x, dtype=float)
    for _ in range(sweeps):
        step = x[b] - x[a]
        over = np.abs(step) - limit
        if not (over > 0).any():
            break
        fix = 0.5 * np.sign(step) * np.maximum(over + 1e-12, 0.0)
        np.add.at(x, a, fix)
        np.add.at(x, b, -fix)
        np.clip(x, LOWER, UPPER, out=x)
    return x


class _Problem:
    """Residuals and sparse Jacobian of the whole solve, evaluated once per point."""

    def __init__(self, target, a, b, limit, weight):
        self.target, self.a, self.b, self.limit, self.weight = target, a, b, limit, weight
        n, v = target.shape[0], len(VARIABLES)
        pairs, t = target.shape[1], len(a)
        self.shape = (n, v)
        rows_d = np.arange(n * pairs).repeat(v)
        cols_d = np.broadcast_to(np.arange(n)[:, None, None] * v + np.arange(v), (n, pairs, v))
        rows_v = n * pairs + np.arange(t * v).repeat(2)
        cols_v = np.stack([a[:, None] * v + np.arange(v), b[:, None] * v + np.arange(v)], axis=2)
        self.rows = np.concatenate([rows_d, rows_v])
        self.cols = np.concatenate([cols_d.ravel(), cols_v.ravel()])
        self.size = (n * pairs + t * v, n * v)
        self._key, self._value = None, None

    def _evaluate(self, flat):
        if self._key is None or not np.array_equal(flat, self._key):
            x = flat.reshape(self.shape)
            e, d_jac = distance_residuals(x, self.target)
            t, slope = _rounded(e, F_SCALE)
            step = x[self.b] - x[self.a]
            over = np.maximum(np.abs(step) - self.limit, 0.0)
            g = self.weight * np.sign(step) * (over > 0)
            values = np.concatenate([(d_jac * slope[..., None]).ravel(),
                                     np.stack([-g, g], axis=2).ravel()])  # fmt: skip
            jac = sparse.csr_matrix((values, (self.rows, self.cols)), shape=self.size)
            self._key, self._value = (
                flat.copy(),
                (np.concatenate([t.ravel(), self.weight * over.ravel()]), jac),
            )
        return self._value

    def fun(self, flat):
        return self._evaluate(flat)[0]

    def jac(self, flat):
        return self._evaluate(flat)[1]


@dataclass(frozen=True)
class Retargeting:
    """Optimised angles of a set of poses and what the solve took.

    Attributes:
        angles: All 26 NAOqi joints -> (poses,) [rad], within the joint limits (and the
            velocity limits between consecutive poses, where a spacing was given).
        start: The warm start (the clamped analytic angles unless given), same form.
        eq16_mm: ``{"arms", "legs", "total"} -> (poses,)`` eq. 16 of the result [mm].
        start_eq16_mm: The same for the warm start.
        seconds: Wall time of the solve [s].
        evaluations: Residual evaluations over all stages.
        status: The last stage's :func:`scipy.optimize.least_squares` message.
    """

    angles: dict[str, np.ndarray]
    start: dict[str, np.ndarray]
    eq16_mm: dict[str, np.ndarray]
    start_eq16_mm: dict[str, np.ndarray]
    seconds: float
    evaluations: int
    status: str

    @property
    def n_poses(self) -> int:
        return len(next(iter(self.angles.values())))

    @property
    def seconds_per_pose(self) -> float:
        return self.seconds / self.n_poses


def _transitions(n: int, spacing_s, cyclic: bool):
    """Index pairs (a, b) of poses that follow each other, and their spacing [s]."""
    if spacing_s is None or n < 2:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    a = np.arange(n if cyclic else n - 1)
    try:
        spacing = np.broadcast_to(np.asarray(spacing_s, dtype=float), a.shape).copy()
    except ValueError:
        raise RetargetError(
            f"{np.size(spacing_s)} spacings for {len(a)} transitions between {n} poses"
        ) from None
    if not (np.isfinite(spacing).all() and (spacing > 0).all()):
        raise RetargetError(f"key-pose spacing must be positive seconds, got {spacing_s!r}")
    return a, (a + 1) % n, spacing


def optimise_points(
    points: Mapping[str, np.ndarray],
    *,
    spacing_s: float | np.ndarray | None = None,
    cyclic: bool = False,
    start: Mapping[str, object] | None = None,
    max_nfev: int = MAX_NFEV,
) -> Retargeting:
    """NAO joint angles that reproduce ``points`` best in the eq. 16 sense (module docstring).

    Args:
        points: Label -> (poses, 3) [m]; each pose in any frame (only distances are used).
            Needs :data:`dancebench.retarget.similarity.TOTAL_LABELS`.
        spacing_s: Time from each pose to the next [s], a scalar or one per transition;
            None: no velocity limits between poses (each pose solved on its own merits).
        cyclic: The last pose is followed by the first (the key-poses of a bar repeat).
        start: Warm start, joint -> (poses,) [rad]; default the analytic angles. Clamped.
        max_nfev: Residual evaluations per stage.

    Raises:
        RetargetError: a missing label, bad shapes or spacings.
    """
    missing = [k for k in TOTAL_LABELS if k not in points]
    if missing:
        raise RetargetError(f"optimised retargeting needs the label(s) {', '.join(missing)}")
    pose = {k: np.atleast_2d(np.asarray(points[k], dtype=float)) for k in TOTAL_LABELS}
    n = pose["CHIP"].shape[0]
    if any(p.shape != (n, 3) for p in pose.values()):
        raise RetargetError("every label must be an array of shape (poses, 3)")
    begin = time.perf_counter()
    x0 = np.clip(variables_of(clamp_to_limits(nao_angles(pose) if start is None else start)),
                 LOWER, UPPER)  # fmt: skip
    a, b, spacing = _transitions(n, spacing_s, cyclic)
    limit = step_limits(spacing) if len(a) else np.zeros((0, len(VARIABLES)))
    target = pairwise_distances(pose, TOTAL_LABELS)
    bounds = (np.tile(LOWER, n), np.tile(UPPER, n))
    x, evaluations, status = x0.ravel(), 0, ""
    for weight in PENALTY_WEIGHTS if len(a) else (0.0,):
        problem = _Problem(target, a, b, limit, weight)
        result = least_squares(
            problem.fun, x, jac=problem.jac, bounds=bounds, method="trf", tr_solver="lsmr",
            tr_options=_LSMR, ftol=FTOL, max_nfev=max_nfev,
        )  # fmt: skip
        x, evaluations, status = result.x, evaluations + int(result.nfev), str(result.message)
    x = np.clip(x.reshape(n, -1), LOWER, UPPER)
    if len(a):
        x = enforce_step_limits(x, a, b, limit)
    seconds = time.perf_counter() - begin
    angles, start_angles = angles_of(x), angles_of(x0)
    eq16_mm, start_eq16_mm = before_after_similarity(pose, angles, start_angles)
    return Retargeting(
        angles=angles,
        start=start_angles,
        eq16_mm=eq16_mm,
        start_eq16_mm=start_eq16_mm,
        seconds=seconds,
        evaluations=evaluations,
        status=status,
    )


def keypose_spacing(meter, duration_s: float, resolution: str = "quarter") -> np.ndarray:
    """Shortest time [s] from key-pose ``c`` to key-pose ``c + 1`` (cyclic) anywhere in the
    trajectory :mod:`dancebench.retarget.trajectory` builds on ``meter`` over ``duration_s``: shape
    (n_classes,). A quarter-beat at the meter's tempo for a regular grid."""
    from dancebench.retarget.trajectory import keypose_schedule

    times, classes, n_classes = keypose_schedule(meter, duration_s, resolution)
    spacing = np.full(n_classes, np.inf)
    np.minimum.at(spacing, classes[:-1], np.diff(times))
    if not np.isfinite(spacing).all():
        raise RetargetError("the trajectory is too short to contain every key-pose transition")
    return spacing


def optimise_keyposes(keyposes, meter, duration_s: float) -> Retargeting:
    """:func:`optimise_points` on adapted key-poses as the trajectory will play them: cyclic,
    with the velocity limits of the shortest spacing of each transition."""
    return optimise_points(
        keyposes.points, spacing_s=keypose_spacing(meter, duration_s), cyclic=True
    )


__all__ = [
    "F_SCALE", "PENALTY_WEIGHTS", "Retargeting", "distance_residuals", "enforce_step_limits",
    "keypose_spacing", "label_points_and_jacobian", "optimise_keyposes", "optimise_points",
    "smoothed_eq16",
]  # fmt: skip
