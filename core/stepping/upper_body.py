"""The stepping dance's upper body: the arms of the eq. 16-optimal retargeting, within what NAO's
arm motors can do and clear of the body.

One least-squares solve over the arms of every key-pose at once (cyclic, as the trajectory
plays them), the legs held at the retargeting's: the rounded eq. 16 of
:mod:`dancebench.refine.optimise` against the adapted key-poses, plus squared hinges (weights
continued over :data:`WEIGHTS`) on

- each arm joint's step between key-poses within the sine transition's velocity limit
  (:func:`dancebench.refine.variables.step_limits`, the shortest spacing of each transition);
- the arm motors' torque at both ends of every transition, where the sine blend's
  acceleration peaks (``M(q) q'' - G(q)``, :func:`dancebench.refine.dance.arm_torque_terms`),
  within :data:`EFFORT_SHARE` of the planned budget
  (:func:`dancebench.robots.nao.arm_effort.effort_budget`);
- the joint limits, :data:`LIMIT_MARGIN` inside them (the solver's bounds);
- self-collision: the pairs with an arm link closer than :data:`WATCH` kept
  :data:`CLEARANCE` apart at the key-poses and along each transition's segment
  (:func:`dancebench.refine.collision_repair.pair_distances_and_jacobian`).

The legs the dance really plays are the whole-body solve's, so the stepping dance's check has
the last word on clearance and effort (:mod:`dancebench.stepping.check`).

Angles in radians, times in seconds, distances in metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from dancebench.refine.collision_repair import pair_distances_and_jacobian, path_clearance
from dancebench.refine.dance import ARM_VARIABLES, arm_torque_terms
from dancebench.refine.optimise import F_SCALE, _rounded, distance_residuals
from dancebench.refine.variables import (
    LOWER,
    UPPER,
    VARIABLES,
    angles_of,
    step_limits,
    variables_of,  # fmt: skip
)
from dancebench.retarget.similarity import TOTAL_LABELS, pairwise_distances
from dancebench.robots.nao.arm_effort import ARM_JOINTS, effort_budget
from dancebench.robots.nao.collision_pairs import collision_pairs
from dancebench.stepping.whole_body import LIMIT_MARGIN

WEIGHTS = (30.0, 1000.0)  #: constraint weights of the continuation
MAX_NFEV = 15  #: residual evaluations per stage
EFFORT_SHARE = 0.9  #: of the planned torque budget the solve aims within
CLEARANCE = 0.012  #: [m] arm clearance the solve aims for (the check asks for 5 mm)
WATCH = 0.040  #: [m] pairs closer than this are watched
PATH_SAMPLES = 9  #: points inside each transition watched for clearance
#: [rad] the arms stay this far inside their joint limits (the legs too,
#: :data:`dancebench.stepping.whole_body.LIMIT_MARGIN`): an arm played onto its limit knocks
#: on it in the engines, and the knock shows in the centre of pressure (measured: an elbow at
#: its yaw limit put the CoP on a single sole's edge for 20 ms in every engine)
_ARM = np.array([VARIABLES.index(v) for v in ARM_VARIABLES])
_TORQUE = np.array([ARM_JOINTS.index(v) for v in ARM_VARIABLES])
#: the arms' links in the shared self-collision pairs
ARM_LINKS = frozenset({"LBicep", "LForeArm", "l_wrist", "RBicep", "RForeArm", "r_wrist"})


class _Problem:
    """Residuals and sparse Jacobian of the arm solve at one weight."""

    def __init__(self, base, target, spacing, pairs, weight, clearance):
        self.base, self.target, self.pairs, self.weight = base, target, pairs, weight
        self.clearance = clearance
        self.n = len(base)
        self.next = (np.arange(self.n) + 1) % self.n
        self.limit = step_limits(spacing)[:, _ARM]
        self.peak = 0.5 * np.pi**2 / np.asarray(spacing, dtype=float) ** 2
        self.budget = EFFORT_SHARE * effort_budget()[_TORQUE]
        self.s = (np.arange(PATH_SAMPLES) + 1.0) / (PATH_SAMPLES + 1.0)
        self._key = None

    def _evaluate(self, flat):
        if self._key is not None and np.array_equal(flat, self._key):
            return self._value
        n, w, m = self.n, self.weight, len(_ARM)
        x = self.base.copy()
        x[:, _ARM] = flat.reshape(n, m)
        blocks, jacs = [], []  # (n, r) blocks; their jacobians (n, r, m) on own / next pose
        e, d_jac = distance_residuals(x, self.target)
        t, slope = _rounded(e, F_SCALE)
        blocks.append(t)
        jacs.append(((d_jac * slope[..., None])[:, :, _ARM], None))
        step = x[self.next, :][:, _ARM] - x[:, _ARM]
        over = np.abs(step) - self.limit
        blocks.append(w * np.maximum(over, 0.0))
        g = w * np.sign(step) * (over > 0)
        eye = np.eye(m)[None]
        jacs.append((-g[:, :, None] * eye, g[:, :, None] * eye))
        mass, gravity, d_mass, d_gravity = arm_torque_terms(x)
        for sign, at, on_own in ((1.0, np.arange(n), True), (-1.0, self.next, False)):
            peak = sign * self.peak[:, None, None]
            torque = np.einsum("nij,nj->ni", peak * mass[at], step) - gravity[at]
            excess = np.abs(torque) / self.budget - 1.0
            blocks.append(w * np.maximum(excess, 0.0))
            gain = (w * np.sign(torque) * (excess > 0) / self.budget)[:, :, None]
            d_at = np.einsum("nijc,nj->nic", peak[..., None] * d_mass[at], step) - d_gravity[at]
            d_step = peak * mass[at]
            jacs.append((gain * (-d_step + (d_at if on_own else 0.0)),
                         gain * (d_step + (0.0 if on_own else d_at))))  # fmt: skip
        if self.pairs:
            full = np.concatenate([x[:, None], x[:, None] + (x[self.next] - x)[:, None]
                                   * self.s[None, :, None]], axis=1)  # (n, 1 + S, 19)
            d, dj = pair_distances_and_jacobian(full.reshape(-1, len(VARIABLES)), self.pairs,
                                                VARIABLES)  # fmt: skip
            k, p = full.shape[1], len(self.pairs)
            d, dj = d.reshape(n, k, p), dj.reshape(n, k, p, len(VARIABLES))[..., _ARM]
            short = self.clearance - d
            blocks.append(w * np.maximum(short, 0.0).reshape(n, -1))
            active = -w * dj * (short > 0)[..., None]
            frac = np.concatenate([[0.0], self.s])[None, :, None, None]
            jacs.append(((active * (1 - frac)).reshape(n, k * p, m),
                         (active * frac).reshape(n, k * p, m)))  # fmt: skip
        values = np.concatenate([b.ravel() for b in blocks])
        rows, cols, vals, row = [], [], [], 0
        for block, (j_own, j_next) in zip(blocks, jacs, strict=True):
            r = block.shape[1]
            rr = row + np.arange(n * r).reshape(n, r)
            for poses, part in ((np.arange(n), j_own), (self.next, j_next)):
                if part is None:
                    continue
                keep = part != 0.0
                cc = np.broadcast_to((poses[:, None] * m + np.arange(m))[:, None, :], part.shape)
                rows.append(np.broadcast_to(rr[:, :, None], part.shape)[keep])
                cols.append(cc[keep])
                vals.append(part[keep])
            row += n * r
        jac = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                np.concatenate(cols))), shape=(len(values), n * m))  # fmt: skip
        self._key, self._value = flat.copy(), (values, jac)
        return self._value

    def fun(self, flat):
        return self._evaluate(flat)[0]

    def jac(self, flat):
        return self._evaluate(flat)[1]


def dance_arms(keypose_angles: Mapping[str, np.ndarray], target: Mapping[str, np.ndarray],
               spacing_s: np.ndarray, clearance: float = CLEARANCE) -> dict[str, np.ndarray]:
    """The key-poses with their arms solved (module docstring); every other joint kept.

    Args:
        keypose_angles: NAOqi joint -> (n,) [rad], the eq. 16-optimal retargeting.
        target: The adapted key-poses, label -> (n, 3) [m].
        spacing_s: Shortest time [s] from key-pose k to k+1 (n,).
        clearance: [m] the arm clearance the solve aims for (a penalty, so it may end a few
            millimetres short; pairs are watched from ``max(WATCH, clearance + 0.02)``).
    """
    base = np.clip(variables_of(keypose_angles), LOWER, UPPER)
    n = len(base)
    distances = pairwise_distances({k: np.asarray(target[k]) for k in TOTAL_LABELS},
                                   TOTAL_LABELS)  # fmt: skip
    arm_pairs = [p for p in collision_pairs() if set(p) & ARM_LINKS]
    at, along = path_clearance(base, PATH_SAMPLES, arm_pairs)
    nearest = np.minimum(at.min(axis=0), along.min(axis=(0, 1)))
    watch = max(WATCH, clearance + 0.02)
    pairs = [p for p, d in zip(arm_pairs, nearest, strict=True) if d < watch]
    lower = np.tile(LOWER[_ARM] + LIMIT_MARGIN, n)
    upper = np.tile(UPPER[_ARM] - LIMIT_MARGIN, n)
    z = np.clip(base[:, _ARM].ravel(), lower, upper)
    for weight in WEIGHTS:
        problem = _Problem(base, distances, spacing_s, pairs, weight, clearance)
        z = least_squares(problem.fun, z, jac=problem.jac, bounds=(lower, upper), method="trf",
                          tr_solver="lsmr", max_nfev=MAX_NFEV, ftol=1e-5, xtol=1e-8).x
    x = base.copy()
    x[:, _ARM] = z.reshape(n, -1)
    out = {k: np.asarray(v, dtype=float).copy() for k, v in keypose_angles.items()}
    out.update({k: v for k, v in angles_of(x).items() if k in ARM_VARIABLES})
    return out


__all__ = ["ARM_LINKS", "CLEARANCE", "EFFORT_SHARE", "WEIGHTS", "dance_arms"]
