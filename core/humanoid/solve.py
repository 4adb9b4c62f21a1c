"""Key-poses of any robot from eq. 16, danced standing on both feet.

For every metrical class the robot's joint angles ``q`` minimise eq. 16 against the adapted
key-pose, in the smoothed form NAO's optimised retargeting minimises
(:func:`dancebench.refine.optimise.smoothed_eq16`, ``F`` = 1 mm): per label pair the residual
``rho(e) = sign(e) sqrt(2) F sqrt(sqrt(1 + (e / F)^2) - 1)``, ``sum rho^2 / 2`` being that
objective, ``rho(e) ~ e`` for small ``e``. Every pair of the "total" counts, as in eq. 16.

The dance is danced on both feet, where they stand in the neutral pose, so every key-pose
also holds (penalties, then the feet exactly by :func:`dancebench.humanoid.feet.plant_feet`):

- both soles flat and parallel to the root (the torso upright over level feet), their
  relative placement the neutral pose's (both on the floor, neither slides);
- the centre of mass drawn (weakly, :data:`W_COM`) over the middle of the feet, and the
  whole-body ZMP of every transition (:mod:`dancebench.humanoid.zmp`) at least
  :func:`zmp_margin_target` inside the soles and where each foot carries at least
  :data:`FOOT_SHARE` of the weight: the dance is balanced as it moves, not only at its
  key-poses. A lateral weight shift towards the dancer's support foot at the beat was
  tried (35 % of half the feet's separation): PyBullet (sequential impulse) then rocked OP3
  and G1 onto one sole's edge (CoP margin 0 mm, OP3 turning 25 deg over the salsa) where
  MuJoCo and DART kept 17-26 mm, so the standing dance keeps the weight in the middle;
- every self-collision pair at least :data:`CLEARANCE` apart (or, for a pair nearer than
  that in the neutral pose, no nearer than there, less 1 mm);
- joint limits :data:`LIMIT_INSET` inside the vendor's (the solver's bounds), and between
  consecutive key-poses at most ``2 dt v_max / pi`` x :data:`VELOCITY_MARGIN` of change: the
  peak speed of the sine transition (sec. 3.3) within the velocity limit, on the shortest
  spacing of that transition in the dance; and no more than the joint's effort can
  accelerate (:mod:`dancebench.humanoid.effort`).

Solver: :func:`scipy.optimize.least_squares` (trust-region reflective, bounded) on all
key-poses at once (the speed limits couple them), warm-started at the neutral pose, the
step penalty's weight raised over :data:`STEP_WEIGHTS`; Jacobians by forward differences
of the vectorised kinematics (one batched evaluation per key-pose). A small pull to the
neutral pose (:data:`W_NEUTRAL`) settles the joints no label depends on. Root frame, z-up;
metres, radians, seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import cast

import numpy as np
from scipy.optimize import least_squares

from dancebench.humanoid.clearance import pair_distances
from dancebench.humanoid.effort import max_steps
from dancebench.humanoid.feet import plant_feet, skew, sole_error
from dancebench.humanoid.zmp import (
    SAMPLES,
    half_planes,
    support_in_left_sole,
    transition_zmp,
    turning_capacity,
)
from dancebench.retarget.similarity import TOTAL_LABELS, pairwise_distances, similarity
from dancebench.robots.kinematics import com_position, link_poses, sole_corners
from dancebench.robots.labels import robot_points
from dancebench.robots.model import RobotModel
from dancebench.robots.pairs import collision_pairs

F_SCALE = 1e-3  #: [m] eq. 16's rounding width, as NAO's optimiser
LIMIT_INSET = 0.02  #: [rad] the key-poses keep this far inside each joint range
CLEARANCE = 0.015  #: [m] every self-collision pair keeps this gap (NAO's repair: 15 mm)
WATCH = 0.05  #: [m] pairs nearer than this in some key-pose are in the solve
VELOCITY_MARGIN = 0.8  #: the transitions' peak speed stays under this share of the limit
W_FEET = 1000.0  #: per m (or rad) of a foot off its place: 1 um costs like 0.5 mm of eq. 16
W_COM = 1.0  #: per m of the CoM off its place
W_CLEAR = 10.0  #: per m of clearance missing
W_NEUTRAL = 1e-3  #: per rad from the neutral pose
W_ZMP = 30.0  #: per m of the transitions' ZMP short of its margin inside the feet
#: [m per m of the CoM's height] how far inside the support polygon of both soles the ZMP
#: keeps (:func:`zmp_margin_target`): an engine's servos track the dance with some error in
#: the CoM's acceleration, which moves the floor's centre of pressure by that error times
#: the CoM's height over g, so a taller robot needs more margin for the same tracking.
#: OP3 (CoM 0.26 m): 16 mm. G1 (0.68 m) at 15 mm: MuJoCo's CoP came within 5 mm of the
#: soles' edge (CMU 05_03) where the commanded ZMP kept 15 mm
ZMP_MARGIN_PER_HEIGHT = 0.06
NEAR_ZMP = 0.005  #: [m] a transition this close to the margin gets its ZMP derivatives
#: of the feet's friction capacity about the vertical (:func:`turning_capacity`), what the
#: transitions' vertical moment may ask: G1 asked up to 31 N m of its ~49 on CMU 05_03 and
#: turned 4-6 deg in MuJoCo and PyBullet
TURNING_SHARE = 0.3
#: what each foot carries at least, by the lever rule along the line between the soles'
#: middles, at every sample of every transition: a foot the dance leaves nearly unloaded
#: lifts on compliant servos (G1 in MuJoCo on CMU 05_02: the left foot at 0 N for 0.3 s,
#: the CoP at the right sole's outer edge)
FOOT_SHARE = 0.25
STEP_WEIGHTS = (0.3, 10.0)  #: per rad of change beyond the speed limit (continuation)
MAX_NFEV = 40  #: residual evaluations per stage
MAX_ROUNDS = 3  #: solve, look for newly near pairs, solve again
_H = 1e-6  #: [rad] finite-difference step


@dataclass(frozen=True)
class RobotKeyposes:
    """The solved key-poses of one robot.

    Attributes:
        angles: Joint -> (n_classes,) [rad].
        eq16_mm: Eq. 16 [mm] per group (:data:`dancebench.retarget.similarity.GROUPS`),
            (n_classes,), against the adapted key-poses.
        neutral_eq16_mm: The same for the robot standing in its neutral pose.
        com_offset_m: (n_classes, 2) [m] the CoM from over the feet's middle.
        feet_error_m: Largest distance [m] of a sole corner from its place (after planting).
        clearance_min_m: Smallest self-collision distance [m] over the key-poses.
        zmp_margin_m: Smallest whole-body ZMP margin [m] inside both soles over the
            transitions' samples (:mod:`dancebench.humanoid.zmp`; positive inside).
        zmp_margin_target_m: What the solve asks of it (:func:`zmp_margin_target`).
        foot_share: Smallest share of the weight either foot carries over the transitions'
            samples, by the lever rule (:data:`FOOT_SHARE` the solve asks).
        turning_Nm: Largest vertical moment [N m] the transitions ask of the feet, and
        turning_limit_Nm: what the solve allows (:data:`TURNING_SHARE` of their friction).
        step_excess_rad: Largest change beyond the speed limit between key-poses [rad].
        seconds: Wall time of the solve [s].
    """

    angles: dict[str, np.ndarray]
    eq16_mm: dict[str, np.ndarray]
    neutral_eq16_mm: dict[str, np.ndarray]
    com_offset_m: np.ndarray
    feet_error_m: float
    clearance_min_m: float
    zmp_margin_m: float
    zmp_margin_target_m: float
    foot_share: float
    turning_Nm: float
    turning_limit_Nm: float
    step_excess_rad: float
    seconds: float


def zmp_margin_target(model: RobotModel) -> float:
    """[m] how far inside both soles the solve keeps every transition's ZMP:
    :data:`ZMP_MARGIN_PER_HEIGHT` times the height of the neutral pose's CoM above the soles."""
    corners = sole_corners(model, model.neutral)
    floor = min(float(c[0, :, 2].min()) for c in corners.values())
    return ZMP_MARGIN_PER_HEIGHT * (float(com_position(model, model.neutral)[0, 2]) - floor)


def _rho(e: np.ndarray) -> np.ndarray:
    """The smoothed eq. 16 residual of a distance error ``e`` [m] (module docstring)."""
    return np.sign(e) * np.sqrt(2.0) * F_SCALE * np.sqrt(
        np.maximum(np.sqrt(1.0 + (e / F_SCALE) ** 2) - 1.0, 0.0))  # fmt: skip


def com_of(model: RobotModel, poses) -> np.ndarray:
    """Whole-body CoM (n, 3) [m] in the root frame from link poses."""
    total = sum(i.mass * (poses[link][1] + poses[link][0] @ np.asarray(i.com))
                for link, i in model.inertials.items())  # fmt: skip
    return cast(np.ndarray, total / model.total_mass)  # a sum of arrays


class _Problem:
    """The residuals of the key-pose solve (module docstring), per pose and coupled."""

    def __init__(self, model, target, spacing, pairs, thresholds, step_weight):
        self.spacing = np.asarray(spacing, dtype=float)
        self.model = model
        self.names = [j.name for j in model.joints if j.name not in model.mimic]
        self.m = len(self.names)
        self.n = len(self.spacing)
        self.target = pairwise_distances(target, TOTAL_LABELS)  # (n, pairs)
        self.pairs, self.thresholds = pairs, thresholds
        self.step_weight = step_weight
        neutral = {**dict.fromkeys(self.names, 0.0), **model.neutral}
        self.neutral = np.array([neutral[k] for k in self.names])
        limits = model.limits()
        lower = np.array([limits[k][0] for k in self.names]) + LIMIT_INSET
        upper = np.array([limits[k][1] for k in self.names]) - LIMIT_INSET
        self.lower = np.minimum(lower, self.neutral)
        self.upper = np.maximum(upper, self.neutral)
        speed = np.array([limits[k][2] for k in self.names])
        # class k -> k + 1 (the last to the first: the bar repeats): within the speed limit
        # and what the joint's effort can accelerate
        self.max_step = np.minimum(
            2.0 * spacing[:, None] * speed[None, :] * VELOCITY_MARGIN / np.pi,
            max_steps(model, self.names, spacing))
        poses0 = link_poses(model, self.angles(self.neutral[None]))
        left, right = model.fixed_frames
        self.sole0 = (poses0[left.name][0][0], poses0[right.name][0][0])
        self.separation0 = poses0[left.name][1][0] - poses0[right.name][1][0]
        corners = support_in_left_sole(model, poses0)
        self.normals, self.offsets = half_planes(corners)
        self.pivot = corners.mean(axis=0)
        # the line between the soles' middles (left sole frame): the lever rule's axis
        half = len(corners) // 2
        between = corners[:half].mean(axis=0) - corners[half:].mean(axis=0)
        self.separation = float(np.linalg.norm(between))
        self.across = between / self.separation
        self.share_reach = (0.5 - FOOT_SHARE) * self.separation  # the ZMP's farthest across
        self.margin = zmp_margin_target(model)
        self.turning_limit = TURNING_SHARE * turning_capacity(model, corners)
        self.weight = model.total_mass * 9.81

    def angles(self, x: np.ndarray) -> dict[str, np.ndarray]:
        q = {name: x[:, k] for k, name in enumerate(self.names)}
        for follower, leader in self.model.mimic.items():
            q[follower] = q[leader]
        return q

    def pose_residuals(self, x: np.ndarray) -> np.ndarray:
        """Residuals (n, F, R) of every pose k at the configurations ``x[k]`` (n, F, m), in
        one batched evaluation."""
        model = self.model
        n, f, m = x.shape
        flat = x.reshape(-1, m)
        angles = self.angles(flat)
        poses = link_poses(model, angles)
        points = robot_points(model, angles, poses=poses)
        e = pairwise_distances(points, TOTAL_LABELS).reshape(n, f, -1) - self.target[:, None]
        left, right = model.fixed_frames
        r_left, p_left = poses[left.name]
        r_right, p_right = poses[right.name]
        feet = W_FEET * np.concatenate([
            skew(np.swapaxes(self.sole0[0], -1, -2) @ r_left),
            skew(np.swapaxes(self.sole0[1], -1, -2) @ r_right),
            p_left - p_right - self.separation0], axis=1).reshape(n, f, -1)  # fmt: skip
        middle = 0.5 * (p_left + p_right)
        com = (com_of(model, poses)[:, :2] - middle[:, :2]).reshape(n, f, 2)
        parts = [_rho(e), feet, W_COM * com,
                 W_NEUTRAL * (x - self.neutral)]  # fmt: skip
        if self.pairs:
            d = pair_distances(model, poses=poses, pairs=self.pairs).reshape(n, f, -1)
            parts.append(W_CLEAR * np.maximum(self.thresholds - d, 0.0))
        return np.concatenate(parts, axis=2)

    def turning(self, x: np.ndarray) -> float:
        """[N m] the largest vertical moment the transitions ask of the feet."""
        return float(np.abs(self._zmp_terms(x, np.roll(x, -1, axis=0), self.spacing)[2]).max())

    def _zmp_terms(self, xa: np.ndarray, xb: np.ndarray, duration: np.ndarray,
                   samples: np.ndarray = SAMPLES):  # fmt: skip
        """Per sample (of ``samples``) of the transitions ``xa`` -> ``xb`` (B, m): the ZMP's
        distance inside each edge of the feet's polygon (B, S, E) [m] (-0.1 where the floor
        would not push), its distance from the soles' middle along the line between them
        (B, S) [m] and the vertical moment (B, S) [N m]."""
        zmp, moment = transition_zmp(self.model, self.angles, xa, xb, duration, samples,
                                     pivot=self.pivot)  # fmt: skip
        inside = self.offsets - np.einsum("ei,bsi->bse", self.normals, zmp)
        inside = np.where(np.isfinite(inside), inside, -0.1)  # the floor would not push
        across = np.abs(np.nan_to_num((zmp - self.pivot) @ self.across, nan=self.separation))
        return inside, across, moment

    def zmp_residuals(self, xa: np.ndarray, xb: np.ndarray, duration: np.ndarray,
                      samples: np.ndarray = SAMPLES) -> np.ndarray:  # fmt: skip
        """(B, S x (E + 2)) residuals of the transitions ``xa`` -> ``xb`` (B, m) at
        ``samples`` (S,): each sample's ZMP short of :func:`zmp_margin_target` inside each
        edge of the feet's polygon, beyond where a foot carries :data:`FOOT_SHARE`, and its
        vertical moment beyond :data:`TURNING_SHARE` of the feet's friction (over the weight:
        metres, as the ZMP's)."""
        inside, across, moment = self._zmp_terms(xa, xb, duration, samples)
        unloaded = np.maximum(across - self.share_reach, 0.0)
        turning = np.maximum(np.abs(moment) - self.turning_limit, 0.0) / self.weight
        return W_ZMP * np.concatenate([np.maximum(self.margin - inside, 0.0).reshape(len(xa), -1),
                                       unloaded, turning], axis=1)  # fmt: skip

    def foot_share(self, x: np.ndarray) -> float:
        """The smallest share of the weight either foot carries by the lever rule over every
        transition's samples (0.5: the ZMP midway between the soles)."""
        _, across, _ = self._zmp_terms(x, np.roll(x, -1, axis=0), self.spacing)
        return float(0.5 - across.max() / self.separation)

    def zmp_margin(self, x: np.ndarray) -> float:
        """[m] the smallest ZMP margin over every transition's samples (negative: outside)."""
        return float(self._zmp_terms(x, np.roll(x, -1, axis=0), self.spacing)[0].min())

    def _steps(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        change = np.roll(x, -1, axis=0) - x  # (n, m): k -> k + 1
        return np.abs(change) - self.max_step, np.sign(change)

    def residuals(self, flat: np.ndarray) -> np.ndarray:
        x = flat.reshape(self.n, self.m)
        rows = [self.pose_residuals(x[:, None]).ravel()]
        excess, _ = self._steps(x)
        rows.append(self.step_weight * np.maximum(excess, 0.0).ravel())
        rows.append(self.zmp_residuals(x, np.roll(x, -1, axis=0), self.spacing).ravel())
        return np.concatenate(rows)

    def jacobian(self, flat: np.ndarray) -> np.ndarray:
        x = flat.reshape(self.n, self.m)
        probe = np.repeat(x[:, None], self.m + 1, axis=1)  # (n, m + 1, m)
        probe[:, 1:] += _H * np.eye(self.m)
        r = self.pose_residuals(probe)
        blocks = np.swapaxes((r[:, 1:] - r[:, :1]) / _H, 1, 2)  # (n, R, m)
        rows = blocks.shape[0] * blocks.shape[1]
        zmp = self._zmp_jacobian(x)  # (n, R_z, 2m): d/d(x_k, x_k+1)
        jac = np.zeros((rows + self.n * self.m + zmp.shape[0] * zmp.shape[1], self.n * self.m))
        row = 0
        for k, block in enumerate(blocks):
            jac[row:row + block.shape[0], k * self.m:(k + 1) * self.m] = block
            row += block.shape[0]
        excess, sign = self._steps(x)
        active = (excess > 0) * sign * self.step_weight  # d|x_{k+1} - x_k| / dx
        for k in range(self.n):
            nxt = (k + 1) % self.n
            for j in range(self.m):
                if active[k, j]:
                    jac[row + k * self.m + j, nxt * self.m + j] += active[k, j]
                    jac[row + k * self.m + j, k * self.m + j] -= active[k, j]
        row += self.n * self.m
        for k in range(self.n):
            nxt = (k + 1) % self.n
            block = zmp[k]
            rows_k = slice(row + k * block.shape[0], row + (k + 1) * block.shape[0])
            jac[rows_k, k * self.m:(k + 1) * self.m] += block[:, :self.m]
            jac[rows_k, nxt * self.m:(nxt + 1) * self.m] += block[:, self.m:]
        return jac

    def _zmp_jacobian(self, x: np.ndarray) -> np.ndarray:
        """(n, R_z, 2m): each transition's ZMP residuals by forward differences in its start
        and end key-poses (one batched evaluation of every transition's probes)."""
        m, n, count = self.m, self.n, len(SAMPLES)
        xb = np.roll(x, -1, axis=0)
        inside, across, moment = self._zmp_terms(x, xb, self.spacing)
        edges = inside.shape[2]
        out = np.zeros((n, count * (edges + 2), 2 * m))
        # only samples near a hinge's corner have a derivative: the hinges are flat elsewhere
        # (a probe moves the ZMP by micrometres), so the probes are evaluated at those alone
        near = ((inside.min(axis=2) < self.margin + NEAR_ZMP)
                | (across > self.share_reach - NEAR_ZMP)
                | (np.abs(moment) > self.turning_limit))  # fmt: skip
        if not near.any():
            return out
        k = np.flatnonzero(near.any(axis=1))
        at = np.flatnonzero(near[k].any(axis=0))  # the samples any of them needs
        probe_a = np.repeat(x[k, None], 2 * m + 1, axis=1)  # (K, 2m+1, m)
        probe_b = np.repeat(xb[k, None], 2 * m + 1, axis=1)
        probe_a[:, 1:m + 1] += _H * np.eye(m)
        probe_b[:, m + 1:] += _H * np.eye(m)
        r = self.zmp_residuals(probe_a.reshape(-1, m), probe_b.reshape(-1, m),
                               np.repeat(self.spacing[k], 2 * m + 1),
                               SAMPLES[at]).reshape(len(k), 2 * m + 1, -1)  # fmt: skip
        # the rows of those samples in the full layout: margins (sample-major), shares, turning
        rows = np.concatenate([(at[:, None] * edges + np.arange(edges)).ravel(),
                               count * edges + at, count * (edges + 1) + at])  # fmt: skip
        out[k[:, None], rows[None, :]] = np.swapaxes((r[:, 1:] - r[:, :1]) / _H, 1, 2)
        return out


def solve_keyposes(model: RobotModel, target: dict[str, np.ndarray],
                   spacing: np.ndarray) -> RobotKeyposes:  # fmt: skip
    """The key-poses of ``model`` for the adapted human key-poses ``target`` (label ->
    (n, 3) [m], body frame), ``spacing`` (n,) [s] the shortest time from class k to k + 1.
    See the module docstring."""
    start = time.perf_counter()
    n = len(spacing)
    all_pairs = collision_pairs(model)
    neutral_d = pair_distances(model, model.neutral)[0] if all_pairs else np.zeros(0)
    floor = {p: min(CLEARANCE, d - 0.001) for p, d in zip(all_pairs, neutral_d, strict=True)}
    problem = _Problem(model, target, np.asarray(spacing, dtype=float), (), np.zeros(0),
                       STEP_WEIGHTS[0])  # fmt: skip
    x = np.repeat(problem.neutral[None], n, axis=0)
    watched: set[tuple[str, str]] = {p for p, d in zip(all_pairs, neutral_d, strict=True)
                                     if d < WATCH}  # fmt: skip
    for round_ in range(MAX_ROUNDS):
        problem.pairs = tuple(p for p in all_pairs if p in watched)
        problem.thresholds = np.array([floor[p] for p in problem.pairs])
        for weight in STEP_WEIGHTS if round_ == 0 else STEP_WEIGHTS[-1:]:
            problem.step_weight = weight
            result = least_squares(problem.residuals, x.ravel(), jac=problem.jacobian,
                                   bounds=(np.tile(problem.lower, n), np.tile(problem.upper, n)),
                                   method="trf", max_nfev=MAX_NFEV, x_scale="jac",
                                   ftol=1e-6, xtol=1e-9)  # fmt: skip
            x = result.x.reshape(n, problem.m)
        distances = pair_distances(model, problem.angles(x)) if all_pairs else np.zeros((n, 0))
        near = {p for p, d in zip(all_pairs, distances.min(axis=0), strict=True) if d < WATCH}
        if near <= watched:
            break
        watched |= near
    x = plant_feet(problem, x)
    angles = problem.angles(x)
    poses = link_poses(model, angles)
    points = robot_points(model, angles, poses=poses)
    neutral_points = robot_points(model, {k: np.repeat(v, n) for k, v in model.neutral.items()})
    left, right = model.fixed_frames
    middle = 0.5 * (poses[left.name][1] + poses[right.name][1])
    corners = sole_error(problem, poses)
    excess, _ = problem._steps(x)
    distances = pair_distances(model, poses=poses) if all_pairs else np.full((n, 1), np.inf)
    return RobotKeyposes(
        angles={name: np.array(v, dtype=float) for name, v in angles.items()},
        eq16_mm=similarity(target, points),
        neutral_eq16_mm=similarity(target, neutral_points),
        com_offset_m=com_of(model, poses)[:, :2] - middle[:, :2],
        feet_error_m=corners,
        clearance_min_m=float(distances.min()),
        zmp_margin_m=problem.zmp_margin(x),
        zmp_margin_target_m=problem.margin,
        foot_share=problem.foot_share(x),
        turning_Nm=problem.turning(x),
        turning_limit_Nm=float(problem.turning_limit),
        step_excess_rad=float(max(excess.max(), 0.0)),
        seconds=time.perf_counter() - start,
    )
