"""The engine-independent interface every physics backend implements.

Conventions: world frame z-up with the floor at z = 0; metres, radians, seconds, newtons.
A backend loads one robot (``robot=``, a :class:`~dancebench.robots.model.RobotModel`; NAO
by default); joint names are the robot's and joint arrays follow its ``joint_names`` (for
NAO, the NAOqi names of :data:`dancebench.robots.nao.JOINT_NAMES`).
``frame_positions`` is in the torso frame (torso origin at 0, identity orientation), so it does
not depend on where the floating base is. Values returned to callers are copies.

Two modes share one instance:

- kinematic: :meth:`Backend.set_joint_positions` teleports the joints, the base stays put;
- dynamic: :meth:`Backend.reset` stands the robot on the floor, :meth:`Backend.set_targets`
  sets the servo targets and :meth:`Backend.step` advances the simulation under gravity and
  ground contact (the fairness protocol of :mod:`dancebench.backends.fairness`).
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from dancebench.common.errors import EngineError, RobotModelError, SimulationDiverged
from dancebench.common.rotations import matrix_to_quaternion
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao import FRAME_NAMES, JOINT_NAMES
from dancebench.robots.nao.description import MODEL as NAO

from .fairness import DEFAULT_TIMESTEP, DIVERGENCE_SPEED, PROTOCOL, expected_settings, mismatches


@dataclass(frozen=True)
class State:
    """What an engine reports at one instant (world frame unless said otherwise)."""

    time: float  #: [s] since the last reset
    q: np.ndarray  #: (n,) joint angles [rad], the robot's joint_names order
    dq: np.ndarray  #: (n,) joint velocities [rad/s]
    base_position: np.ndarray  #: (3,) torso origin [m]
    base_rotation: np.ndarray  #: (3, 3) torso orientation, columns = torso axes in world
    com: np.ndarray  #: (3,) whole-body centre of mass [m]
    contact_links: tuple[str, ...]  #: robot link of each floor contact point
    contact_points: np.ndarray  #: (K, 3) floor contact points [m]
    contact_forces: np.ndarray  #: (K,) normal force of each contact point [N], >= 0


class Sample(NamedTuple):
    """The lean per-tick readout of the replay loop (world frame)."""

    q: np.ndarray  #: (n,) joint angles [rad]
    dq: np.ndarray  #: (n,) joint velocities [rad/s]
    base_position: np.ndarray  #: (3,) torso origin [m]
    base_quaternion: np.ndarray  #: (4,) torso orientation (w, x, y, z)
    contact_points: np.ndarray  #: (K, 3) floor contact points [m]
    contact_forces: np.ndarray  #: (K,) their normal forces [N]
    #: (K,) 0 = left foot, 1 = right foot, 2 = another link; None when the engine cannot
    #: tell cheaply (the replay then assigns contacts to the feet from the reached pose)
    contact_parts: np.ndarray | None


FOOT_LINKS = NAO.feet  # NAO's links whose floor contacts are the feet's (a model's ``feet``)
#: [m] grid cell of :func:`mean_contacts` where the engine does not tell the parts: the
#: steps' contacts in one cell are one point (a sole corner, give or take the solver), kept
#: apart from other corners so that the replay can still assign each to a foot by the pose
CONTACT_MERGE = 0.005
_FRACTIONS: dict[int, np.ndarray] = {}  # n -> (n, 1) fractions i / n of a tick's steps


def mean_contacts(steps) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The mean floor contact over engine steps: ``steps`` is a list of (points (K, 3) [m],
    normal forces (K,) [N], parts (K,) or None) per step; returns the same form, each force
    divided by the number of steps and points merged into one (force-weighted mean position,
    summed force): per part where the parts are known, else those within the same
    :data:`CONTACT_MERGE` cell (one sole corner; the replay assigns them to the feet from the
    pose). The result carries each part's mean normal force and the centre of pressure of the
    mean floor wrench exactly: the impulse of the interval, not one step's solution of a rigid
    contact, which hops between a sole's corners from step to step (DART, PyBullet)."""
    # a step without contacts says nothing of the parts (MuJoCo then gives None)
    parts = [s[2] for s in steps if len(s[1])]
    known = all(p is not None for p in parts)
    return merged_contacts(
        np.concatenate([s[0] for s in steps]).reshape(-1, 3),
        np.concatenate([s[1] for s in steps]),
        (np.concatenate(parts) if parts else np.zeros(0, dtype=int)) if known else None,
        len(steps),
    )


def merged_contacts(points: np.ndarray, forces: np.ndarray, parts: np.ndarray | None,
                    n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`mean_contacts` of ``n`` steps whose contacts are given all together: points
    (K, 3) [m], normal forces (K,) [N], parts (K,) or None (not known)."""
    forces = forces / n
    known = parts is not None
    if len(points) == 0:
        return points, forces, (np.zeros(0, dtype=int) if known else None)
    key: np.ndarray
    if parts is not None:
        key = parts
    else:  # the cell (x, y) as one complex number: exact integers, sorted x first, then y
        cells = np.floor(points[:, :2] / CONTACT_MERGE)
        key = cells[:, 0] + 1j * cells[:, 1]
    # one sort and one reduceat of every per-group sum (this runs once a sample in the
    # replay: numpy calls, not arithmetic, are its cost): force-weighted points, weight,
    # points, count, force
    order = np.argsort(key, kind="stable")
    key = key[order]
    starts = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
    weight = np.maximum(forces, 0.0)
    columns = np.empty((len(points), 9))
    columns[:, :3] = weight[:, None] * points
    columns[:, 3] = weight
    columns[:, 4:7] = points
    columns[:, 7] = 1.0
    columns[:, 8] = forces
    sums = np.add.reduceat(columns[order], starts, axis=0)
    mass = sums[:, 3]
    loaded = mass > 0.0
    if loaded.all():
        merged = sums[:, :3] / mass[:, None]
    else:  # a point that carried nothing has no force-weighted place (0/0): its plain mean
        merged = np.where(loaded[:, None], sums[:, :3] / np.where(loaded, mass, 1.0)[:, None],
                          sums[:, 4:7] / sums[:, 7:8])  # fmt: skip
    return merged, sums[:, 8], (key[starts].astype(int) if known else None)


class Backend(ABC):
    """One robot (NAO unless ``robot`` says another) in one engine, on a floor, with a
    floating base."""

    name: ClassVar[str]
    #: the pip extra that installs this backend's engine
    extra: ClassVar[str]
    #: the engine's key in ``fairness.ENGINE_SETTINGS`` (inherited by test doubles that
    #: subclass a backend under another name)
    engine_key: ClassVar[str]
    #: engine options a caller may change from the protocol (``dancebench sensitivity``):
    #: name -> the type or the tuple of allowed values
    OPTIONS: ClassVar[dict[str, object]] = {}

    def __init__(self, *, timestep: float = DEFAULT_TIMESTEP, robot: RobotModel | None = None,
                 **options) -> None:
        if not (timestep > 0 and math.isfinite(timestep)):
            raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
        self.robot = NAO if robot is None else robot
        self.joint_names = self.robot.joint_names
        self._limits = self.robot.limits()
        self.timestep = float(timestep)
        self.options = _validated_options(self.name, self.OPTIONS, options)
        self._closed = False
        self._time = 0.0

    # -- identity ---------------------------------------------------------------------------
    @staticmethod
    @abstractmethod
    def engine_version() -> str:
        """Version string of the engine package."""

    def settings(self) -> dict:
        """The fairness protocol as this engine realises it (plain data, JSON-ready). Time
        step, gravity and solver settings are read back from the engine, not from what was
        asked for (:data:`dancebench.backends.fairness.ENGINE_SETTINGS`)."""
        return {
            "engine": self.name,
            "engine_version": self.engine_version(),
            **PROTOCOL,
            **self._engine_settings(),
            "options": dict(self.options),
        }

    @abstractmethod
    def _engine_settings(self) -> dict:
        """Read back from the engine: ``timestep_s``, ``gravity_m_s2`` (magnitude, along -z)
        and the keys of ``ENGINE_SETTINGS[name]``, plus descriptive entries."""

    def _check_settings(self) -> None:
        """Refuse to run with settings other than the protocol's (plus the options): a time
        step left at an engine default would silently favour one engine."""
        wrong = mismatches(self._engine_settings(),
                           expected_settings(self.engine_key, self.timestep,
                                             self.options))  # fmt: skip
        if wrong:
            detail = "; ".join(f"{k}: asked {a!r}, engine has {b!r}" for k, (a, b) in wrong.items())
            raise EngineError(f"{self.name}: engine settings differ from the protocol: {detail}")

    # -- kinematic mode ---------------------------------------------------------------------
    def set_joint_positions(self, q: Mapping[str, float], *, strict: bool = True) -> None:
        """Teleport the joints to ``q`` [rad] (NAOqi names; missing joints keep their value).

        Velocities are zeroed and the base does not move. RHipYawPitch follows LHipYawPitch;
        ``strict=False`` accepts the two slightly apart, as an engine may have reached them.
        """
        self._check_open()
        values = {name: float(v) for name, v in kinematics.resolve_mimic(
            self.robot, _validated(self.robot, q), strict=strict).items()}  # fmt: skip
        self._set_joint_positions(values)

    @abstractmethod
    def _set_joint_positions(self, q: dict[str, float]) -> None: ...

    def set_pose(self, q: np.ndarray) -> None:
        """Kinematic fast path: the joints to ``q`` [rad] (joint_names order), taken as
        given: no validation, no shared-motor coupling. The replay validates whole
        trajectories once (:func:`validated_targets`) and replays reached angles as they are.
        """
        self._set_joint_positions(dict(zip(self.joint_names, q.tolist(), strict=True)))

    def set_joint_velocities(self, dq: Mapping[str, float]) -> None:
        """Set joint velocities [rad/s] (NAOqi names) without moving anything: a kick, e.g.
        to test what a disturbance does."""
        self._check_open()
        values = {name: float(v) for name, v in _validated(self.robot, dq).items()}
        self._set_joint_velocities(values)

    @abstractmethod
    def _set_joint_velocities(self, dq: dict[str, float]) -> None: ...

    def set_base_pose(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Teleport the torso frame to ``position`` (3,) [m] with orientation ``rotation``
        (3, 3) (columns = torso axes in the world), base velocity zero; the joints stay.
        For known-answer tests (a free fall, an imposed tilt)."""
        self._check_open()
        position = np.asarray(position, dtype=float).reshape(3)
        rotation = np.asarray(rotation, dtype=float).reshape(3, 3)
        if not (np.isfinite(position).all() and np.isfinite(rotation).all()) or not np.allclose(
            rotation.T @ rotation, np.eye(3), atol=1e-9
        ) or np.linalg.det(rotation) < 0:
            raise ValueError("base pose must be a finite position and a rotation matrix")
        self._set_base_pose(position, rotation)

    @abstractmethod
    def _set_base_pose(self, position: np.ndarray, rotation: np.ndarray) -> None: ...

    def joint_positions(self) -> dict[str, float]:
        """Current joint angles [rad], every joint of the robot."""
        self._check_open()
        q, _ = self._joint_arrays()
        return dict(zip(self.joint_names, map(float, q), strict=True))

    def frame_positions(self) -> dict[str, np.ndarray]:
        """``{frame: (3,) [m]}`` for every joint frame and ``LSole``/``RSole``, in the root
        (torso) frame."""
        self._check_open()
        return {name: np.array(p, dtype=float) for name, p in self._frame_positions().items()}

    @abstractmethod
    def _frame_positions(self) -> dict[str, np.ndarray]: ...

    @abstractmethod
    def self_collisions(self) -> list[tuple[str, str, float]]:
        """Penetrating pairs of the shared list, as ``(link_a, link_b, depth [m] > 0)``."""

    @abstractmethod
    def total_mass(self) -> float:
        """Total mass of the loaded model [kg]."""

    # -- dynamic mode -----------------------------------------------------------------------
    def reset(self, q: Mapping[str, float] | None = None) -> None:
        """Stand the robot in pose ``q`` (missing joints at 0 rad, everything clamped into the
        joint limits) with an upright torso and its lowest sole corner on the floor; zero
        velocities, time 0, servo targets = that pose."""
        self._check_open()
        pose: dict[str, float | np.ndarray] = {name: 0.0 for name in self.joint_names}
        pose.update(kinematics.resolve_mimic(self.robot, _validated(self.robot, q or {})))
        pose = {name: min(max(float(v), self._limits[name][0]), self._limits[name][1])
                for name, v in pose.items()}  # fmt: skip
        corners = kinematics.sole_corners(self.robot, pose)
        lowest = min(float(c[..., 2].min()) for c in corners.values())
        targets = np.array([float(pose[name]) for name in self.joint_names])
        self._reset(targets, np.array([0.0, 0.0, -lowest]))
        self._time = 0.0
        self._set_targets(targets)

    def set_targets(self, q: Mapping[str, float] | np.ndarray) -> None:
        """Servo targets [rad]: a mapping by joint name, or an (n,) array in joint_names order
        (a shared motor's follower is then taken to equal its leader)."""
        self._check_open()
        if isinstance(q, Mapping):
            current, _ = self._joint_arrays()
            values = dict(zip(self.joint_names, current, strict=True))
            values.update(kinematics.resolve_mimic(self.robot, _validated(self.robot, q)))
            q = np.array([float(values[name]) for name in self.joint_names])
        self._set_targets(validated_targets(q, self.robot))

    def step(self, n: int = 1) -> None:
        """Advance ``n`` time steps; raises :class:`SimulationDiverged` on NaN/inf or joint
        speeds over ``DIVERGENCE_SPEED``, and :class:`EngineError` if the engine fails."""
        self._check_open()
        self._guarded_step(int(n))
        _, dq = self._raw_joint_state()
        self._check_speed(dq)

    def tick(self, targets: np.ndarray, n: int, start: np.ndarray | None = None
             ) -> tuple[Sample, float]:
        """Replay fast path: servo ``targets`` (26,) [rad], already validated (finite, JOINT_
        NAMES order, hip yaw-pitch equal), then ``n`` steps; with ``start`` (26,) [rad] the
        targets move linearly from it to ``targets`` over the ``n`` steps (step i of n servos
        to ``start + (targets - start) i / n``: the fairness protocol's interpolated
        targets). Returns the :class:`Sample` after them, its floor contacts the mean over
        the ``n`` steps (the fairness protocol's ``CONTACTS``: :func:`mean_contacts`), and
        the wall time [s] spent in the engine's step. Same errors as :meth:`step`."""
        if start is None or n <= 1:
            rows = None
        else:  # every step's targets at once: numpy per step is a share of MuJoCo's step
            fractions = _FRACTIONS.get(n)
            if fractions is None:
                fractions = _FRACTIONS[n] = (np.arange(1, n + 1) / n)[:, None]
            rows = start + fractions * (targets - start)
        if n <= 1:  # nothing to average: the contacts of the one step (or of the start)
            self._set_targets(targets)
            seconds = self._timed_steps(n) if n else 0.0
            contacts = self._floor_contacts()
        else:
            seconds, contacts = self._tick_steps(targets, rows, n)
        sample = Sample(*self._pose(), *contacts)
        self._check_speed(self._tick_speeds(sample))
        return sample, seconds

    def ticks(self, targets: np.ndarray, counts: list[int], sync_every: int | None = None):
        """The replay's ticks in order: yields :meth:`tick`'s (Sample, seconds) of
        ``tick(targets[k], counts[k], targets[k - 1])`` for k = 0, 1, ... (tick 0 from no
        start). An engine may step several ticks in one go (the same samples, its own state
        then a few ticks ahead of the last one yielded), but not past a multiple of
        ``sync_every`` ticks: there the caller may act on the engine (the replay's progress
        callback). The caller may stop early."""
        for k, n in enumerate(counts):
            yield self.tick(targets[k], n, targets[k - 1] if k else None)

    def _timed_steps(self, n: int) -> float:
        begin = time.perf_counter()
        self._guarded_step(n)
        return time.perf_counter() - begin

    def _tick_steps(self, targets: np.ndarray, rows: np.ndarray | None, n: int
                    ) -> tuple[float, tuple]:
        """The ``n`` (> 1) steps of a tick, step i servoing to ``rows[i]`` (None: to
        ``targets`` throughout): the wall time [s] in the engine's step and the mean floor
        contact of the steps (as :func:`mean_contacts` returns it). Each step's readout is
        kept raw (:meth:`_step_contacts`) and turned into arrays once a tick
        (:meth:`_mean_step_contacts`): numpy calls per step are a share of a fast engine's
        step. Engines may override it with a cheaper way to the same quantities."""
        if rows is None:
            self._set_targets(targets)
        seconds, steps = 0.0, []
        for i in range(n):
            if rows is not None:
                self._set_targets(rows[i])
            seconds += self._timed_steps(1)
            steps.append(self._step_contacts())
        return seconds, self._mean_step_contacts(steps)

    def _step_contacts(self):
        """This step's floor contacts, in the raw form :meth:`_mean_step_contacts` takes
        (default: :meth:`_floor_contacts`)."""
        return self._floor_contacts()

    def _mean_step_contacts(self, steps: list) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The mean floor contact of the steps' :meth:`_step_contacts`."""
        return mean_contacts(steps)

    def _floor_contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The floor contacts now: points (K, 3) [m], normal forces (K,) [N], parts (K,) or
        None (as :class:`Sample`'s)."""
        return self._sample()[4:]

    def _pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The :class:`Sample` fields but the contacts: q, dq, base position, base
        quaternion (w, x, y, z)."""
        return self._sample()[:4]

    def _tick_speeds(self, sample: Sample) -> np.ndarray:
        """The speeds the replay's divergence check looks at: the joints' by default; an
        engine that has the free base's at no cost adds them."""
        return sample.dq

    def _guarded_step(self, n: int) -> None:
        try:
            self._step(n)
        except SimulationDiverged:
            raise
        except Exception as error:
            raise EngineError(
                f"{self.name}: engine step failed at t={self._time:.3f} s: {error}"
            ) from error
        self._time += n * self.timestep

    def _check_speed(self, dq: np.ndarray) -> None:
        # One reduction catches both: NaN fails every comparison, and finite velocities keep
        # the positions finite.
        fastest = float(np.abs(dq).max())
        if fastest <= DIVERGENCE_SPEED:
            return
        q, joint_dq = self._joint_arrays()
        if not (np.isfinite(q).all() and np.isfinite(joint_dq).all()):
            raise SimulationDiverged(f"{self.name}: non-finite state at t={self._time:.3f} s")
        joint = self.joint_names[int(np.abs(joint_dq).argmax())]
        raise SimulationDiverged(
            f"{self.name}: {joint} at {np.abs(joint_dq).max():.0f} rad/s, or the base at "
            f"{fastest:.0f} (> {DIVERGENCE_SPEED:.0f}) at t={self._time:.3f} s"
        )

    @property
    def time(self) -> float:
        """Simulated time since the last :meth:`reset` [s]."""
        return self._time

    def state(self) -> State:
        """The current :class:`State`."""
        self._check_open()
        return self._state()

    def sample(self) -> Sample:
        """The current :class:`Sample` (cheaper than :meth:`state`; for per-tick recording)."""
        return self._sample()

    def _sample(self) -> Sample:
        """Default: derived from :meth:`_state`; engines override it where that is slow."""
        s = self._state()
        links = np.asarray(s.contact_links, dtype=object)
        parts = np.full(len(links), 2)
        for foot, link in enumerate(self.robot.feet):
            parts[links == link] = foot
        return Sample(
            s.q,
            s.dq,
            s.base_position,
            matrix_to_quaternion(s.base_rotation),
            s.contact_points,
            s.contact_forces,
            parts,
        )

    @abstractmethod
    def _reset(self, q: np.ndarray, base_position: np.ndarray) -> None: ...

    @abstractmethod
    def _set_targets(self, q: np.ndarray) -> None: ...

    @abstractmethod
    def _step(self, n: int) -> None: ...

    @abstractmethod
    def _joint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq), each (n,) in joint_names order."""

    def _raw_joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities for the divergence check; may be engine views that
        include more coordinates (e.g. the free base)."""
        return self._joint_arrays()

    @abstractmethod
    def _state(self) -> State: ...

    # -- lifetime ---------------------------------------------------------------------------
    def close(self) -> None:
        """Release the engine. Calling it again does nothing."""
        if not self._closed:
            self._closed = True
            self._close()

    @abstractmethod
    def _close(self) -> None: ...

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{self.name} backend is closed")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # best effort; explicit close() is the contract
        try:
            self.close()
        except Exception:
            pass


def validated_targets(q: np.ndarray, robot: RobotModel = NAO) -> np.ndarray:
    """A copy of target angles (..., n) [rad] for ``robot``'s joints, checked finite, each
    shared motor's follower set to its leader (NAO: RHipYawPitch to LHipYawPitch)."""
    q = np.array(q, dtype=float)
    names = robot.joint_names
    if q.shape[-1:] != (len(names),) or not np.isfinite(q).all():
        raise RobotModelError(
            f"targets must be finite angles for the {len(names)} {robot.name.upper()} joints, "
            f"got shape {q.shape}" + ("" if np.isfinite(q).all() else " with non-finite values")
        )
    for follower, leader in robot.mimic.items():
        q[..., names.index(follower)] = q[..., names.index(leader)]
    return q


def _validated_options(name: str, allowed: dict, options: dict) -> dict:
    """``options`` checked against a backend's ``OPTIONS`` (names, types, values)."""
    out = {}
    for key, value in options.items():
        if key not in allowed:
            raise ValueError(f"{name}: unknown backend option {key!r}; known: "
                             f"{', '.join(sorted(allowed)) or 'none'}")  # fmt: skip
        kind = allowed[key]
        if isinstance(kind, tuple):
            if value not in kind:
                raise ValueError(f"{name}: option {key} must be one of {kind}, got {value!r}")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name}: option {key} must be an integer >= 0, got {value!r}")
        elif not (isinstance(value, int | float) and not isinstance(value, bool)
                  and math.isfinite(value) and value > 0):  # fmt: skip
            raise ValueError(f"{name}: option {key} must be a positive number, got {value!r}")
        out[key] = value
    return out


def _validated(robot: RobotModel, q: Mapping[str, float]) -> Mapping[str, float]:
    unknown = sorted(set(q) - set(robot.joint_names))
    if unknown:
        raise RobotModelError(
            f"unknown {robot.name.upper()} joint(s) {', '.join(unknown)}; known: "
            f"{', '.join(robot.joint_names)}"
        )
    bad = {k: v for k, v in q.items() if not math.isfinite(float(v))}
    if bad:
        raise RobotModelError(f"joint angles must be finite, got {bad}")
    return q


__all__ = [
    "DEFAULT_TIMESTEP",
    "FOOT_LINKS",
    "FRAME_NAMES",
    "JOINT_NAMES",
    "Backend",
    "Sample",
    "State",
]
