"""The peer to beat: the same key-poses solved with mink, an established IK library.

mink (differential inverse kinematics on MuJoCo, the IK that GMR's motion retargeting uses)
solves, per pose, position targets for NAO's limb labels with the joint limits as QP
inequalities and the shared hip motor as a QP equality. It is an optional dependency:
``pip install 'dancebench[ik]'``. This module (the comparison) is the only core module that
imports ``mink`` and ``mujoco``; the MuJoCo model is the benchmark's own
(:func:`dancebench.backends.mujoco_.build_spec`), with the floating base removed (the torso is the
reference frame) and a site at each ball-of-foot point
(:data:`dancebench.robots.nao.labels.FOOT_POINT`).

Targets. IK needs positions in the robot's frame, so each key-pose is first expressed in NAO's
torso frame by the best rigid fit (Kabsch, least squares) of its seven trunk labels (HEAD, CSH,
LSH, RSH, CHIP, LHIP, RHIP) onto NAO's: the alignment most favourable to the peer, since
NAO's trunk is rigid. Then one position task per limb label (elbows, hands, knees, ankles,
balls of the feet; equal costs, no orientation) pulls the matching site there.

Solve. From the same warm start as :mod:`dancebench.refine.optimise` (the clamped analytic angles),
``mink.solve_ik`` (QP solver daqp, Levenberg-Marquardt damping :data:`DAMPING`) is iterated
and integrated until the step is below :data:`STEP_TOL` rad or :data:`MAX_ITERATIONS` are
used. Each pose is solved on its own: no velocity limits between poses, which only makes the
peer's problem easier than the optimiser's.

:func:`compare` runs both methods on the same key-poses in one process and reports eq. 16
(arms, legs, total, mm) and the wall time per pose of each.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import DanceBenchError
from dancebench.retarget.analytic import nao_angles
from dancebench.retarget.limits import clamp_to_limits
from dancebench.retarget.similarity import GROUPS, similarity
from dancebench.robots.nao import JOINT_NAMES, MIMIC
from dancebench.robots.nao.labels import FOOT_POINT, robot_points

DAMPING = 1e-3  # LM damping: keeps the QP well posed at singular arms (straight elbow)
STEP_TOL = 1e-6  # [rad] converged when the largest joint step is below this
MAX_ITERATIONS = 200
SOLVER = "daqp"  # the QP solver mink's examples use; installed with mink
TRUNK_LABELS = ("HEAD", "CSH", "LSH", "RSH", "CHIP", "LHIP", "RHIP")
#: Limb label -> MuJoCo site it drives (sites are named after NAOqi joints).
LIMB_SITES = {
    "LELB": "LElbowYaw", "LHND": "LWristYaw", "RELB": "RElbowYaw", "RHND": "RWristYaw",
    "LKNEE": "LKneePitch", "LANK": "LAnklePitch", "LFOOT": "LFootBall",
    "RKNEE": "RKneePitch", "RANK": "RAnklePitch", "RFOOT": "RFootBall",
}  # fmt: skip


class IKPeerUnavailable(DanceBenchError):
    """mink (or mujoco) is not installed."""


def _import_mink():
    try:
        import mink
        import mujoco
    except ImportError as error:
        raise IKPeerUnavailable(
            f"the IK comparison needs mink and mujoco ({error}); fix: pip install 'dancebench[ik]'"
        ) from error
    return mink, mujoco


def rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R (3, 3) and translation t (3,) minimising ``sum |R s_k + t - t_k|^2``
    (Kabsch, proper rotation). ``source``, ``target``: (points, 3) [m]."""
    mean_s, mean_t = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - mean_s).T @ (target - mean_t))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, mean_t - rotation @ mean_s


def in_torso_frame(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The poses ``points`` (label -> (poses, 3) [m], any frame) moved rigidly, pose by pose,
    so that their trunk labels fit NAO's trunk best (:func:`rigid_fit`): NAO's torso frame."""
    nao = {k: v[0] for k, v in robot_points({}).items()}
    trunk_nao = np.stack([nao[k] for k in TRUNK_LABELS])
    n = np.atleast_2d(points["CHIP"]).shape[0]
    out = {k: np.zeros((n, 3)) for k in points}
    for i in range(n):
        trunk = np.stack([np.atleast_2d(points[k])[i] for k in TRUNK_LABELS])
        rotation, shift = rigid_fit(trunk, trunk_nao)
        for k, v in points.items():
            out[k][i] = rotation @ np.atleast_2d(v)[i] + shift
    return out


def ik_model():
    """NAO as an ``MjModel`` for IK: the benchmark's model, torso fixed at the origin, plus
    ball-of-foot sites."""
    _, mujoco = _import_mink()
    from dancebench.backends.mujoco_ import build_spec

    spec = build_spec()
    spec.delete(spec.joint("root"))
    spec.body("torso").pos = [0.0, 0.0, 0.0]
    for side, body in (("L", "l_ankle"), ("R", "r_ankle")):
        spec.body(body).add_site(name=f"{side}FootBall", pos=list(FOOT_POINT))
    return spec.compile()


@dataclass(frozen=True)
class PeerResult:
    """mink's angles for a set of poses.

    Attributes:
        angles: All 26 NAOqi joints -> (poses,) [rad].
        eq16_mm: ``{"arms", "legs", "total"} -> (poses,)`` [mm].
        seconds: Wall time of the solves (model building excluded) [s].
        iterations: mink iterations per pose, shape (poses,).
    """

    angles: dict[str, np.ndarray]
    eq16_mm: dict[str, np.ndarray]
    seconds: float
    iterations: np.ndarray

    @property
    def seconds_per_pose(self) -> float:
        return self.seconds / len(self.iterations)


class MinkRetargeter:
    """mink IK of NAO's limb labels; build once, solve many poses."""

    def __init__(self) -> None:
        mink, mujoco = _import_mink()
        self._mink = mink
        self.model = ik_model()
        m = self.model
        self._qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self.configuration = mink.Configuration(m)
        self.tasks = {
            label: mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.0)
            for label, site in LIMB_SITES.items()
        }
        self.limits = [mink.ConfigurationLimit(m)]
        # The joints that move no label (head, wrists, hands) are frozen, as the optimiser
        # leaves them: otherwise they drift in the tasks' null space and slow convergence.
        from dancebench.refine.variables import VARIABLES

        frozen = [m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES
                  if n not in VARIABLES and n not in MIMIC]  # fmt: skip
        self.constraints = [
            mink.EqualityConstraintTask(m, cost=1.0),
            mink.DofFreezingTask(m, dof_indices=frozen),
        ]

    def solve(self, target: Mapping[str, np.ndarray], start: np.ndarray) -> tuple[np.ndarray, int]:
        """Joint angles (26,) [rad] reaching ``target`` (label -> (3,) [m], torso frame) from
        ``start`` (26,) [rad], and the iterations used."""
        mink = self._mink
        q = np.zeros(self.model.nq)
        q[self._qpos] = start
        self.configuration.update(q)
        for label, task in self.tasks.items():
            task.set_target(mink.SE3.from_translation(np.asarray(target[label], dtype=float)))
        dt = 1.0  # differential IK: the step is v dt, so the time step only scales v
        iterations = 0
        while iterations < MAX_ITERATIONS:
            iterations += 1
            v = mink.solve_ik(
                self.configuration, list(self.tasks.values()), dt, SOLVER, damping=DAMPING,
                limits=self.limits, constraints=self.constraints,
            )  # fmt: skip
            self.configuration.integrate_inplace(v, dt)
            if np.abs(v).max() * dt < STEP_TOL:
                break
        return self.configuration.q[self._qpos].copy(), iterations

    def retarget(self, points: Mapping[str, np.ndarray]) -> PeerResult:
        """mink's angles for the poses ``points`` (label -> (poses, 3) [m], any frame)."""
        pose = {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in points.items()}
        aligned = in_torso_frame(pose)
        warm = clamp_to_limits(nao_angles(pose))
        start = np.stack([warm[name] for name in JOINT_NAMES], axis=1)
        n = len(start)
        solved, iterations = np.zeros_like(start), np.zeros(n, dtype=int)
        begin = time.perf_counter()
        for i in range(n):
            solved[i], iterations[i] = self.solve({k: v[i] for k, v in aligned.items()}, start[i])
        seconds = time.perf_counter() - begin
        # integration may overshoot a bound by rounding; the equality is soft-to-1e-9
        angles = clamp_to_limits(dict(zip(JOINT_NAMES, solved.T, strict=True)))
        angles["RHipYawPitch"] = angles["LHipYawPitch"].copy()
        return PeerResult(angles, similarity(pose, robot_points(angles)), seconds, iterations)


def compare(points: Mapping[str, np.ndarray], spacing_s=None, cyclic: bool = True) -> dict:
    """Analytic, optimised (:func:`dancebench.refine.optimise.optimise_points`) and mink on the
    same poses, in one run: mean eq. 16 per group [mm] and wall time per pose [s] of each.

    Returns:
        ``{"analytic"|"optimised"|"mink": {"arms", "legs", "total": mm,
        "seconds_per_pose": s}}`` (analytic's time is that of :func:`nao_angles` + clamping).
    """
    from dancebench.refine.optimise import optimise_points

    pose = {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in points.items()}
    n = pose["CHIP"].shape[0]
    begin = time.perf_counter()
    analytic = clamp_to_limits(nao_angles(pose))
    analytic_s = time.perf_counter() - begin
    optimised = optimise_points(pose, spacing_s=spacing_s, cyclic=cyclic)
    peer = MinkRetargeter().retarget(pose)

    def row(scores, seconds):
        return {g: float(np.mean(scores[g])) for g in GROUPS} | {"seconds_per_pose": seconds}

    return {
        "analytic": row(similarity(pose, robot_points(analytic)), analytic_s / n),
        "optimised": row(optimised.eq16_mm, optimised.seconds_per_pose),
        "mink": row(peer.eq16_mm, peer.seconds_per_pose),
    }


__all__ = [
    "IKPeerUnavailable", "LIMB_SITES", "MinkRetargeter", "PeerResult", "compare", "ik_model",
    "in_torso_frame", "rigid_fit",
]  # fmt: skip
