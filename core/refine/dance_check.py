"""The check every refined dance passes: the whole 100 Hz trajectory its key-poses make.

Kinematic ZMP and CoM (:func:`dancebench.retarget.kinematic_balance.kinematic_balance`, over
the planted sole) at least :data:`MARGIN` inside both soles, no single support, self-collision
clearance :data:`CLEARANCE` on the shared pair list at :data:`CHECK_SAMPLES` points of every
transition's joint-space segment (whatever the tempo), every joint within its position and
velocity limits, every arm motor within its planned torque
(:mod:`dancebench.robots.nao.arm_effort`). Angles in radians, distances in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.refine.collision_repair import path_clearance
from dancebench.refine.variables import angles_of
from dancebench.robots.nao.collision_pairs import collision_pairs

MARGIN = 0.020  #: [m] CoM and ZMP inside the support polygon, checked on the 100 Hz trajectory
CLEARANCE = 0.010  #: [m] self-collision clearance, checked along every transition
CHECK_SAMPLES = 41  #: points per transition of the clearance check


@dataclass(frozen=True)
class DanceCheck:
    """What the whole 100 Hz trajectory of refined key-poses asks of NAO.

    Attributes:
        ok: Every constraint holds.
        zmp_margin_m / com_margin_m: Smallest margin of the kinematic ZMP / CoM [m].
        clearance_m: Smallest signed distance over all pairs, key-poses and transitions [m].
        colliding_keyposes: Key-poses whose pose or outgoing transition is under CLEARANCE.
        pairs_left: Pairs under CLEARANCE anywhere, "a|b".
        limit_excess_rad / speed_excess: Largest position excess [rad] / velocity ratio - 1.
        effort_excess: Largest modelled arm torque over its planned budget, minus 1
            (:mod:`dancebench.robots.nao.arm_effort`; <= 0 when every arm motor can do it).
    """

    ok: bool
    zmp_margin_m: float
    com_margin_m: float
    clearance_m: float
    colliding_keyposes: tuple[int, ...]
    pairs_left: tuple[str, ...]
    limit_excess_rad: float
    speed_excess: float
    effort_excess: float = -1.0


def arm_effort_excess(times: np.ndarray, angles: dict) -> float:
    """Largest ``|tau| / budget - 1`` over the samples and arm joints of a trajectory
    (``angles``: joint -> (T,) [rad] at ``times`` [s]; the torque model of
    :mod:`dancebench.robots.nao.arm_effort`, accelerations by central differences)."""
    from dancebench.robots.nao.arm_effort import ARM_JOINTS, arm_torques, effort_budget

    if len(times) < 3:
        return -1.0
    q = np.stack([angles[n] for n in ARM_JOINTS], axis=1)
    acceleration = np.gradient(np.gradient(q, times, axis=0), times, axis=0)
    return float(np.max(np.abs(arm_torques(angles, acceleration)) / effort_budget()) - 1.0)


def check_dance(x: np.ndarray, meter, duration_s: float) -> DanceCheck:
    """Check refined key-poses (n, 19) on the trajectory they make (100 Hz, the whole dance)."""
    from dancebench.retarget.kinematic_balance import kinematic_balance
    from dancebench.retarget.trajectory import build_trajectory
    from dancebench.robots import nao
    from dancebench.robots.nao import JOINT_NAMES

    angles = angles_of(x)
    times, traj = build_trajectory(angles, meter, duration_s)
    q = np.stack([traj[name] for name in JOINT_NAMES], axis=1)
    balance = kinematic_balance(times, q)
    zmp = (balance["zmp_margin_min_mm"] or -np.inf) / 1e3
    com = (balance["com_margin_min_mm"] or -np.inf) / 1e3
    limits = nao.limits()
    lo = np.array([limits[n][0] for n in JOINT_NAMES])
    hi = np.array([limits[n][1] for n in JOINT_NAMES])
    speed = np.array([limits[n][2] for n in JOINT_NAMES])
    excess = float(np.max(np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)))
    velocity = np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None]
    speed_excess = float(np.max(velocity / speed) - 1.0)
    pairs = collision_pairs()
    at, along = path_clearance(x, CHECK_SAMPLES, pairs)
    worst = np.minimum(at, along.min(axis=1))
    short = worst < CLEARANCE
    single = balance["single_support_fraction"] or 0.0
    effort = arm_effort_excess(times, traj)
    ok = (zmp >= MARGIN - 1e-4 and com >= MARGIN - 1e-4 and not short.any()
          and excess <= 1e-9 and speed_excess <= 0.0 and single == 0.0
          and effort <= 0.0 and not balance["zmp_outside_fraction"])  # fmt: skip
    return DanceCheck(
        ok=bool(ok),
        zmp_margin_m=zmp,
        com_margin_m=com,
        clearance_m=float(worst.min()),
        colliding_keyposes=tuple(int(k) for k in np.flatnonzero(short.any(axis=1))),
        pairs_left=tuple(f"{a}|{b}" for (a, b), s in zip(pairs, short.any(axis=0), strict=True)
                         if s),  # fmt: skip
        limit_excess_rad=excess,
        speed_excess=speed_excess,
        effort_excess=effort,
    )


__all__ = ["CHECK_SAMPLES", "CLEARANCE", "MARGIN", "DanceCheck", "arm_effort_excess", "check_dance"]
