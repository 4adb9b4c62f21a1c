"""Play a joint trajectory through a backend and record what the engine did.

Engine-independent: only the :class:`~dancebench.backends.base.Backend` interface is used. The
recording is plain arrays; :mod:`dancebench.measures.recording` turns it into the reported measures.

Kinematic mode teleports the joints to each commanded pose and reads the engine's own frames
and self-collisions. Dynamic mode stands the robot in the first pose, lets it settle, then
tracks the trajectory with the servos under gravity and contact, sampling the state at every
trajectory sample, and stops ``AFTER_FALL_S`` (1 s) after the robot has fallen (same definition as
:func:`dancebench.common.balance.fall_index`): the rest of the dance would only describe a robot
on the floor, and simulating it is wasted time. Self-collision is not simulated (fairness
protocol), so in dynamic mode it is checked afterwards on the reached joint angles with the same
engine's collision detector; that time is reported apart from the stepping.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from dancebench.common import balance
from dancebench.common.errors import BackendError
from dancebench.common.rotations import quaternion_to_matrix
from dancebench.robots.kinematics import com_position, frame_positions, link_poses, sole_corners
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

from .base import Backend, validated_targets

SETTLE_S = 0.5  # [s] dynamic mode: hold the first pose this long before the dance starts
AFTER_FALL_S = 1.0  # [s] dynamic mode: simulated after a fall (shows it), then the replay stops


@dataclass(frozen=True)
class Recording:
    """What one backend did with one trajectory in one mode. Arrays have T = ticks recorded
    (fewer than commanded if the engine failed; ``error`` then says why)."""

    backend: str
    mode: str  #: "kinematic" or "dynamic"
    times: np.ndarray  #: (T,) [s] trajectory time of each tick
    q_commanded: np.ndarray  #: (T, n) [rad], the robot's joint_names order
    q: np.ndarray  #: (T, n) [rad] reached
    dq: np.ndarray  #: (T, n) [rad/s] reached (zeros in kinematic mode)
    frames: np.ndarray  #: (T, F, 3) [m] the robot's frame_names in the root (torso) frame
    #: (engine's own in kinematic mode; the model's kinematics of the reached angles in
    #: dynamic mode)
    base_position: np.ndarray  #: (T, 3) [m] torso origin, world
    base_rotation: np.ndarray  #: (T, 3, 3) torso orientation, world
    com: np.ndarray  #: (T, 3) [m] centre of mass, world (the model's inertials at the reached pose)
    foot_force: np.ndarray  #: (T, 2) [N] normal floor force on the left and right foot
    other_force: np.ndarray  #: (T,) [N] normal floor force on any other link
    cop: np.ndarray  #: (T, 3) [m] centre of pressure of all floor contacts (NaN if none)
    self_collisions: tuple  #: per tick, a tuple of (link_a, link_b, depth [m])
    step_seconds: float  #: wall time inside the engine's step calls
    other_seconds: float  #: wall time of everything else but the self-collision checks
    collision_seconds: float  #: wall time of the self-collision checks
    n_steps: int  #: engine steps taken (0 in kinematic mode)
    loop_seconds: float  #: wall time of the tick loop (dynamic: after reset and settling)
    settings: dict = field(default_factory=dict)  #: the fairness protocol as realised
    error: str | None = None  #: why the run stopped early, if it did
    #: ticks of the commanded trajectory (> T when the replay stopped early)
    commanded_ticks: int | None = None
    #: [s] trajectory time at which a dynamic replay stopped after a fall (None: it did not)
    stopped_after_fall_s: float | None = None
    robot: str = "nao"  #: the robot played (dancebench.robots.registry name)


def play(
    backend: Backend,
    times: np.ndarray,
    q: np.ndarray,
    mode: str,
    *,
    settle_s: float = SETTLE_S,
    after_fall_s: float | None = AFTER_FALL_S,
    progress: Callable[[int, int], None] | None = None,
) -> Recording:
    """Play trajectory ``q`` sampled at ``times`` (T,) [s] in ``mode``.

    ``q``: the angles [rad] as a (T, n) array in the backend robot's joint_names order, or as
    the pipeline gives them (``DanceTrajectory.angles``): joint name -> (T,), every joint of
    the robot (a shared motor's follower, NAO's RHipYawPitch, may be left out). Engine
    failures and divergence end the run early and are recorded in ``error``; they are never
    raised. ``progress(done, total)`` is called now and then. ``after_fall_s`` [s]: dynamic
    mode stops this long after a fall (None: plays the whole trajectory).

    Raises:
        TrajectoryError: a trajectory of the wrong shape or joints, or an unknown ``mode``.
    """
    from dancebench.common.errors import TrajectoryError

    times = np.asarray(times, dtype=float)
    names = backend.robot.joint_names
    if isinstance(q, Mapping):
        angles: dict[str, object] = dict(q)
        for follower, leader in backend.robot.mimic.items():
            angles.setdefault(follower, angles.get(leader))
        missing = [name for name in names if angles.get(name) is None]
        if missing:
            raise TrajectoryError(f"trajectory: no angles for {', '.join(missing)}")
        q = np.stack([np.asarray(angles[name], dtype=float) for name in names], axis=1)
    q = np.asarray(q, dtype=float)
    if q.shape != (len(times), len(names)):
        raise TrajectoryError(f"trajectory must be ({len(times)}, {len(names)}) angles "
                              f"for {len(times)} times, got {q.shape}")  # fmt: skip
    if mode == "kinematic":
        return _play_kinematic(backend, times, q, progress)
    if mode == "dynamic":
        return _play_dynamic(backend, times, q, settle_s, after_fall_s, progress)
    raise TrajectoryError(f"mode must be 'kinematic' or 'dynamic', got {mode!r}")


class _Log:
    """Preallocated per-tick arrays, filled from :class:`~dancebench.backends.base.Sample` readouts;
    contact summaries are computed once the loop is over."""

    def __init__(self, n: int, robot: RobotModel) -> None:
        self.robot = robot
        self.q = np.zeros((n, len(robot.joint_names)))
        self.dq = np.zeros((n, len(robot.joint_names)))
        self.frames = np.zeros((n, len(robot.frame_names), 3))
        self.base_position = np.zeros((n, 3))
        self.base_quaternion = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.contacts: list[tuple] = []
        self.collisions: list[tuple] = []

    def record(self, k: int, sample) -> None:
        self.q[k], self.dq[k] = sample.q, sample.dq
        self.base_position[k], self.base_quaternion[k] = (
            sample.base_position,
            sample.base_quaternion,
        )
        self.contacts.append((sample.contact_points, sample.contact_forces, sample.contact_parts))

    def recording(self, backend, mode, times, q_cmd, n, **extra) -> Recording:
        rotation = quaternion_to_matrix(self.base_quaternion[:n]).reshape(n, 3, 3)
        robot = self.robot
        q = dict(zip(robot.joint_names, self.q[:n].T, strict=True))
        poses = link_poses(robot, q) if n else {}
        # The centre of mass from the reached angles and base pose with the model's inertials
        # (the same numbers every engine loaded; tests compare it with each engine's own).
        com = self.base_position[:n] + np.einsum(
            "tij,tj->ti", rotation,
            com_position(robot, q).reshape(n, 3) if n else np.zeros((0, 3)),
        )  # fmt: skip
        foot_force, other_force, cop = _contact_summary(
            self.contacts[:n], rotation, self.base_position[:n], poses, robot
        )
        return Recording(
            backend=backend.name,
            mode=mode,
            times=times[:n].copy(),
            q_commanded=q_cmd[:n].copy(),
            q=self.q[:n],
            dq=self.dq[:n],
            frames=self.frames[:n],
            base_position=self.base_position[:n],
            base_rotation=rotation,
            com=com,
            foot_force=foot_force,
            other_force=other_force,
            cop=cop,
            self_collisions=tuple(self.collisions[:n]),
            settings=backend.settings(),
            commanded_ticks=len(times),
            robot=robot.name,
            **extra,
        )


_FOOT_MARGIN = 0.002  # [m] contact points lie on the foot box, give or take the solver


def _contact_summary(contacts, rotation, base_position, poses, robot: RobotModel = NAO):
    """Per tick: normal force on each foot (T, 2) [N], on other links (T,) [N], and the centre
    of pressure of all floor contacts (T, 3) [m] (NaN without contact).

    Contacts whose part the engine did not report are assigned to a foot when they lie inside
    that foot's box (in the ankle frame of the reached pose), else to "other".
    """
    boxes = [robot.geometry[link][0] for link in robot.feet]  # left, right
    n = len(contacts)
    foot_force, other_force, cop = np.zeros((n, 2)), np.zeros(n), np.full((n, 3), np.nan)
    low = [np.asarray(b.center) - np.asarray(b.size) / 2 - _FOOT_MARGIN for b in boxes]
    high = [np.asarray(b.center) + np.asarray(b.size) / 2 + _FOOT_MARGIN for b in boxes]
    for k, (points, forces, parts) in enumerate(contacts):
        total = float(forces.sum())
        if total <= 0.0:
            continue
        if parts is None:
            parts = np.full(len(points), 2)
            for foot, link in enumerate(robot.feet):
                ankle_r = rotation[k] @ poses[link][0][k]
                ankle_p = base_position[k] + rotation[k] @ poses[link][1][k]
                local = (points - ankle_p) @ ankle_r
                inside = np.all((local >= low[foot]) & (local <= high[foot]), axis=1) & (parts == 2)
                parts[inside] = foot
        by_part = np.bincount(parts, weights=forces, minlength=3)
        foot_force[k], other_force[k] = by_part[:2], by_part[2]
        cop[k] = forces @ points / total
    return foot_force, other_force, cop


def _every(total: int) -> int:
    return max(1, total // 20)


def _play_kinematic(backend, times, q, progress) -> Recording:
    robot = backend.robot
    log, n, error = _Log(len(times), robot), 0, None
    start = time.perf_counter()
    collision_seconds = 0.0
    backend.reset(dict(zip(robot.joint_names, q[0], strict=True)))
    poses = validated_targets(q, robot)  # once, so the loop below can take the fast path
    try:
        for k, pose in enumerate(poses):
            backend.set_pose(pose)
            frames = backend.frame_positions()
            log.frames[k] = [frames[name] for name in robot.frame_names]
            sample = backend.sample()  # no physics in this mode: no velocities, no contacts
            log.record(
                k,
                sample._replace(
                    dq=np.zeros_like(sample.dq),
                    contact_points=np.zeros((0, 3)),
                    contact_forces=np.zeros(0),
                    contact_parts=None,
                ),
            )
            t0 = time.perf_counter()
            log.collisions.append(tuple(backend.self_collisions()))
            collision_seconds += time.perf_counter() - t0
            n = k + 1
            if progress and (n % _every(len(q)) == 0 or n == len(q)):
                progress(n, len(q))
    except BackendError as failure:
        error = str(failure)
    total = time.perf_counter() - start
    return log.recording(
        backend,
        "kinematic",
        times,
        q,
        n,
        step_seconds=0.0,
        other_seconds=total - collision_seconds,
        collision_seconds=collision_seconds,
        n_steps=0,
        loop_seconds=total,
        error=error,
    )


def standing_height(q0: np.ndarray, robot: RobotModel = NAO) -> float:
    """Root (torso) origin height [m] over the floor when pose ``q0`` (n,) [rad] stands
    upright on its lowest sole corner (what :meth:`Backend.reset` does)."""
    corners = sole_corners(robot, dict(zip(robot.joint_names, np.asarray(q0)[None].T,
                                           strict=True)))  # fmt: skip
    return -min(float(c[..., 2].min()) for c in corners.values())


def _fallen(sample, standing: float) -> bool:
    """Fallen at this tick: :func:`dancebench.common.balance.fall_index` on one sample."""
    # Python floats: numpy's scalars cost microseconds a tick, a share of MuJoCo's steps
    w, x, y, z = sample.base_quaternion.tolist()
    norm = w * w + x * x + y * y + z * z
    cos_tilt = 1.0 - 2.0 * (x * x + y * y) / norm if norm > 0 else 1.0  # R[2, 2]
    tilt = math.acos(min(max(cos_tilt, -1.0), 1.0))
    return bool(tilt > balance.FALL_TILT or
                float(sample.base_position[2]) < balance.FALL_HEIGHT_RATIO * standing)  # fmt: skip


def _play_dynamic(backend, times, q, settle_s, after_fall_s, progress) -> Recording:
    robot = backend.robot
    log, n, error = _Log(len(times), robot), 0, None
    stop_at, stopped = None, None
    standing = standing_height(q[0], robot)
    dt = backend.timestep
    substeps = np.diff(np.round(times / dt).astype(int), prepend=int(round(times[0] / dt)))
    step_seconds = 0.0
    n_steps = 0
    start = time.perf_counter()
    loop_start = None
    try:
        backend.reset(dict(zip(robot.joint_names, q[0], strict=True)))
        settle = int(round(settle_s / dt))
        t0 = time.perf_counter()
        backend.step(settle)
        step_seconds += time.perf_counter() - t0
        n_steps += settle
        every = _every(len(q))
        targets = validated_targets(q, robot)  # once, so the loop below can take the fast path
        loop_start = time.perf_counter()
        counts = substeps.tolist()
        # from the last sample's targets to this one's, step by step (fairness: TARGETS)
        ticks = backend.ticks(targets, counts, every if progress else None)
        for k, (sample, seconds) in enumerate(ticks):
            count = counts[k]
            step_seconds += seconds
            n_steps += count
            log.record(k, sample)
            n = k + 1
            if progress and (n % every == 0 or n == len(q)):
                progress(n, len(q))
            if after_fall_s is not None:
                if stop_at is None and _fallen(sample, standing):
                    stop_at = times[k] + after_fall_s
                if stop_at is not None and times[k] >= stop_at - 1e-9 and n < len(q):
                    stopped = round(float(times[k]), 6)
                    if progress:
                        progress(len(q), len(q))
                    break
    except BackendError as failure:
        error = str(failure)
    end = time.perf_counter()
    loop_seconds = end - loop_start if loop_start is not None else 0.0
    harness_seconds = end - start - step_seconds
    # Reached poses from the model's kinematics (the engines' own FK equals it to 1e-5 mm,
    # tested).
    reached = frame_positions(robot, dict(zip(robot.joint_names, log.q[:n].T, strict=True)))
    if n:
        log.frames[:n] = np.stack([reached[name] for name in robot.frame_names], axis=1)
    t0 = time.perf_counter()
    log.collisions = _collisions_at(backend, log.q[:n]) if error is None or n else []
    collision_seconds = time.perf_counter() - t0
    return log.recording(
        backend,
        "dynamic",
        times,
        q,
        n,
        step_seconds=step_seconds,
        other_seconds=harness_seconds,
        collision_seconds=collision_seconds,
        n_steps=n_steps,
        loop_seconds=loop_seconds,
        error=error,
        stopped_after_fall_s=stopped,
    )


def _collisions_at(backend: Backend, q: np.ndarray) -> list[tuple]:
    """Self-collisions of the reached poses, with the engine's own detector (kinematic)."""
    out = []
    try:
        for pose in q:
            backend.set_pose(pose)
            out.append(tuple(backend.self_collisions()))
    except BackendError:
        out.extend(() for _ in range(len(q) - len(out)))
    return out
