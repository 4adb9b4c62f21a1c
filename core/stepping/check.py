"""The check of a stepping dance that does not trust its plan: the commanded joint angles alone.

Where is the robot? Joint angles do not say; the floor does. The torso's world pose is
reconstructed from the commanded angles (:func:`floating_base`): one sole stands still where
it stands on the floor (the *anchor*, the left sole at the start, flat at the origin's
height), the torso hangs from it by the legs' kinematics, and when the other sole would sink
into the floor, it is the one standing and becomes the anchor. A sole is on the floor where
its lowest corner is within :data:`ON_FLOOR` of it.

On that motion (:func:`check_stepping`):

- the whole-body ZMP (multibody: CoM acceleration, vertical included, and the rate of angular
  momentum, :func:`dancebench.robots.nao.momentum.multibody_zmp`) at least :data:`MARGIN`
  inside the support polygon of the soles on the floor at every 100 Hz sample (none where the
  floor would carry under 2 % of the weight: counted outside);
- the soles on the floor lie flat (tilt under :data:`FLAT`) and, within each contact, stand
  still (:data:`STILL`): a foot the angles drag over the floor would slip in any engine;
- which soles are on the floor, sample by sample, is the plan's (``contact_mismatch``);
- the ZMP reference at least :data:`REFERENCE_MARGIN` inside the planned support polygon;
- every joint within its position and velocity limits, every arm motor within its planned
  torque (:func:`dancebench.refine.dance_check.arm_effort_excess`), every stance leg's motor
  within 80 % of its effort limit in single support
  (:func:`dancebench.stepping.leg_effort.stance_effort_excess`), the vertical moment within
  :data:`TURNING_SHARE` of the soles' friction (:func:`turning_share`), self-collision clearance
  :data:`CLEARANCE` on the shared pair list at every sample
  (:func:`dancebench.refine.collision_repair.pair_distances`).

Another robot (``robot``): its own kinematics, limits, self-collision pairs
(:func:`dancebench.humanoid.clearance.pair_distances`) and stance legs, the ZMP margin its
standing dance keeps (:func:`zmp_margin`). Its arms' torque is not checked here: they play its
key-poses on the beat grid, each step between them within what its motors can accelerate
(:mod:`dancebench.humanoid.effort`, when they were solved).

Metres, radians, seconds; world frame z-up, floor z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.common import balance
from dancebench.humanoid.solve import TURNING_SHARE
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot

ON_FLOOR = 0.001  #: [m] a sole this close to the floor is on it
#: [m] another robot's anchor passes to the other sole once it would sink this far (NAO's:
#: :data:`ON_FLOOR`, which its baselines keep). Until it passes, the torso rises with a
#: lifting anchor foot; up to 1 mm over the few samples a swing takes to lift it is an
#: acceleration spike in the reconstructed ZMP (measured on G1, whose swing lifts 3 times
#: NAO's height in the same time: the check's ZMP 30-40 mm off the solve's at every lift)
SINK = 1e-6
MARGIN = 0.015  #: [m] the commanded whole-body ZMP this far inside the support polygon
REFERENCE_MARGIN = 0.015  #: [m] the ZMP reference this far inside the planned polygon
FLAT = 1e-3  #: [rad] a sole on the floor is tilted less than this
STILL = 1e-3  #: [m] a sole on the floor moves less than this within a contact
CLEARANCE = 0.005  #: [m] self-collision clearance at every sample
FEET = ("LSole", "RSole")


@dataclass(frozen=True)
class FloatingBase:
    """The torso's world pose reconstructed from joint angles (:func:`floating_base`) and
    the soles on the floor: ``rotation`` (T, 3, 3), ``position`` (T, 3) [m],
    ``on_floor`` (T, 2) bool (left, right), ``corners`` (T, 2, 4, 3) [m] world."""

    rotation: np.ndarray
    position: np.ndarray
    on_floor: np.ndarray
    corners: np.ndarray


def _inverse(r, p):
    rt = np.swapaxes(r, -1, -2)
    return rt, -np.einsum("...ij,...j->...i", rt, p)


def zmp_margin(robot: SteppingRobot = NAO_STEPPING) -> float:
    """[m] the commanded ZMP's margin the check asks of ``robot``: NAO's :data:`MARGIN`
    (measured), another robot's the standing dance's
    (:func:`dancebench.humanoid.solve.zmp_margin_target`: 0.06 of its CoM's height, which
    gives NAO 18 mm, OP3 16, G1 41): the CoP an engine makes strays from the commanded ZMP by
    the CoM's acceleration error times its height over g."""
    if robot is NAO_STEPPING:
        return MARGIN
    from dancebench.humanoid.solve import zmp_margin_target

    return zmp_margin_target(robot.model)


def single_support_reach(robot: SteppingRobot = NAO_STEPPING) -> float:
    """[m] the largest margin a ZMP can keep inside one sole: half its width (NAO's 44 mm,
    OP3's 39, G1's 30)."""
    outline = robot.outlines["left"]
    return 0.5 * float(min(np.ptp(outline[:, 0]), np.ptp(outline[:, 1])))


def floating_base(q: np.ndarray, model: RobotModel = NAO) -> FloatingBase:
    """The torso's world pose over a motion (T, n) [rad] of ``model`` (module docstring)."""
    angles = dict(zip(model.joint_names, np.asarray(q).T, strict=True))
    poses = kinematics.link_poses(model, angles)
    corners_torso = kinematics.sole_corners(model, angles)
    ankles = {frame.name: frame.parent for frame in model.fixed_frames}
    sole = {f: poses[ankles[f]] for f in FEET}  # the sole's rotation is its ankle's
    sink = ON_FLOOR if model is NAO else SINK
    origin = {f: poses[f][1] for f in FEET}
    n = len(q)
    rotation, position = np.zeros((n, 3, 3)), np.zeros((n, 3))
    world_corners = np.zeros((n, 2, 4, 3))
    # the anchor: the left sole, flat on the floor at the origin at the start
    anchor, anchor_r, anchor_p = 0, _yaw_only(sole[FEET[0]][0][0]), np.zeros(3)
    torso_r, torso_p = np.eye(3), np.zeros(3)
    for k in range(n):
        for _ in range(2):
            f = FEET[anchor]
            inv_r, inv_p = _inverse(sole[f][0][k], origin[f][k])
            torso_r = anchor_r @ inv_r
            torso_p = anchor_p + anchor_r @ inv_p
            other = FEET[1 - anchor]
            low = torso_p[2] + float(np.min(corners_torso[other][k] @ torso_r.T[:, 2]))
            if low < -sink:  # the other sole would sink: it is the one standing
                r = torso_r @ sole[other][0][k]
                anchor_r = _yaw_only(r)
                anchor_p = torso_p + torso_r @ origin[other][k]
                anchor_p[2] = 0.0
                anchor = 1 - anchor
                continue
            break
        rotation[k], position[k] = torso_r, torso_p
        for j, f in enumerate(FEET):
            world_corners[k, j] = torso_p + corners_torso[f][k] @ torso_r.T
    on_floor = world_corners[..., 2].min(axis=2) <= ON_FLOOR
    # the reconstruction started with the torso over the origin's floor point: move it so
    # the torso starts at the origin, as the engines stand it
    shift = np.array([position[0, 0], position[0, 1], 0.0])
    return FloatingBase(rotation, position - shift, on_floor, world_corners - shift)


def _yaw_only(r: np.ndarray) -> np.ndarray:
    yaw = np.arctan2(r[1, 0], r[0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def commanded_motion(times: np.ndarray, q: np.ndarray, model: RobotModel = NAO):
    """The commanded motion of ``model`` on its floating base: ``(base, com (T, 3) [m], zmp
    (T, 2) [m])``, the whole-body ZMP NaN where the floor would carry under 2 % of the
    weight."""
    base, com, _, _, zmp = _motion(times, q, model)
    return base, com, zmp


def _motion(times: np.ndarray, q: np.ndarray, model: RobotModel):
    """:func:`commanded_motion`'s ``(base, com, its acceleration (T, 3) [m/s^2], the rate of
    the angular momentum about it (T, 3) [N m], zmp)``."""
    from dancebench.robots.nao.momentum import com_and_angular_momentum, multibody_zmp

    times, q = np.asarray(times, dtype=float), np.asarray(q, dtype=float)
    base = floating_base(q, model)
    com, momentum = com_and_angular_momentum(
        times, dict(zip(model.joint_names, q.T, strict=True)), None,
        base=(base.rotation, base.position), model=model)  # fmt: skip
    if len(times) > 2:
        acceleration = np.gradient(np.gradient(com, times, axis=0), times, axis=0)
        rate = np.gradient(momentum, times, axis=0)
    else:
        acceleration = rate = np.zeros_like(com)
    zmp = multibody_zmp(com, acceleration, rate, balance.GRAVITY, balance.CONTACT_FRACTION,
                        mass=model.total_mass)  # fmt: skip
    return base, com, acceleration, rate, zmp


def turning_share(base: FloatingBase, com: np.ndarray, acceleration: np.ndarray,
                  rate: np.ndarray, model: RobotModel = NAO) -> np.ndarray:
    """Per sample (T,), the vertical moment the floor's friction must give, over what it can
    (:func:`dancebench.humanoid.zmp.turning_capacity` of the soles on the floor): about the
    middle of their corners, the rate of the vertical angular momentum about the CoM plus the
    moment of its horizontal acceleration, ``|L'_z + m ((c - p) x a)_z|``; NaN with no sole on
    the floor. A sole turns on the floor beyond a share of it (measured on G1 stepping the
    salsa lead at 0.43 of one sole's: 12 N m of 29, DART turned 70 deg over the dance; NAO
    asks 0.10-0.28 on the bundled clips)."""
    from dancebench.backends.fairness import FRICTION

    down = base.on_floor[:, :, None, None]  # (T, 2, 1, 1)
    count = 4.0 * base.on_floor.sum(axis=1)  # corners on the floor
    with np.errstate(invalid="ignore", divide="ignore"):
        middle = (base.corners[..., :2] * down).sum(axis=(1, 2)) / count[:, None]
        reach = (np.linalg.norm(base.corners[..., :2] - middle[:, None, None, :], axis=-1)
                 * base.on_floor[:, :, None]).sum(axis=(1, 2)) / count  # fmt: skip
        arm = com[:, :2] - middle
        moment = rate[:, 2] + model.total_mass * (arm[:, 0] * acceleration[:, 1]
                                                  - arm[:, 1] * acceleration[:, 0])
        capacity = FRICTION * model.total_mass * balance.GRAVITY * reach
        return np.where(count > 0, np.abs(moment) / capacity, np.nan)


@dataclass(frozen=True)
class SteppingCheck:
    """What the commanded stepping dance asks of NAO (module docstring).

    Attributes:
        ok: Every constraint holds.
        zmp_margin_m: Smallest margin of the whole-body ZMP [m] (finite samples).
        zmp_outside: Samples with the ZMP outside, or with none.
        reference_margin_m: Smallest margin of the ZMP reference in the planned polygon [m].
        contact_mismatch: Samples whose soles on the floor are not the plan's.
        sole_tilt_rad, sole_travel_m: Largest tilt of a sole on the floor; largest travel of
            one within a contact.
        clearance_m: Smallest self-collision distance [m]; ``pairs_left``: pairs under
            :data:`CLEARANCE` anywhere ("a|b").
        limit_excess_rad, speed_excess, effort_excess: Largest position excess [rad],
            velocity over its limit minus 1, arm torque over its budget minus 1.
        leg_effort_excess, leg_effort_joint: Largest stance-leg torque over its budget minus
            1, and the joint.
        single_support_fraction: Share of the samples on one sole.
        first_failure_s: Time [s] of the first sample where the ZMP, the contacts, the
            clearance, a velocity or a stance leg's torque fails (None if none does).
        margin_required_m: The ZMP margin asked (:func:`zmp_margin`), of the whole-body ZMP
            and of the reference [m].
        turning_share_max: The largest vertical moment asked of the soles' friction over
            what it can give (:func:`turning_share`; at most :data:`TURNING_SHARE`).
    """

    ok: bool
    zmp_margin_m: float
    zmp_outside: int
    reference_margin_m: float
    contact_mismatch: int
    sole_tilt_rad: float
    sole_travel_m: float
    clearance_m: float
    pairs_left: tuple[str, ...]
    limit_excess_rad: float
    speed_excess: float
    effort_excess: float
    single_support_fraction: float
    first_failure_s: float | None = None
    leg_effort_excess: float = -1.0
    leg_effort_joint: str | None = None
    margin_required_m: float = MARGIN
    turning_share_max: float = 0.0

    def failures(self) -> list[str]:
        """What failed, as short phrases (empty when ``ok``)."""
        out = []
        if self.zmp_margin_m < self.margin_required_m or self.zmp_outside:
            out.append(f"whole-body ZMP {1e3 * self.zmp_margin_m:.1f} mm inside at worst, "
                       f"{self.zmp_outside} samples outside")  # fmt: skip
        if self.reference_margin_m < self.margin_required_m * REFERENCE_MARGIN / MARGIN - 1e-9:
            out.append(f"ZMP reference {1e3 * self.reference_margin_m:.1f} mm inside at worst")
        if self.contact_mismatch:
            out.append(f"{self.contact_mismatch} samples' contacts differ from the plan")
        if self.sole_tilt_rad > FLAT or self.sole_travel_m > STILL:
            out.append("a sole on the floor tilts or moves")
        if self.clearance_m < CLEARANCE:
            out.append(f"self-collision clearance {1e3 * self.clearance_m:.1f} mm "
                       f"({', '.join(self.pairs_left)})")  # fmt: skip
        if self.limit_excess_rad > 1e-9:
            out.append(f"a joint {self.limit_excess_rad:.3g} rad beyond its limit")
        if self.speed_excess > 0:
            out.append(f"a joint {100 * self.speed_excess:.1f} % over its velocity limit")
        if self.effort_excess > 0:
            out.append(f"an arm motor {100 * self.effort_excess:.1f} % over its torque")
        if self.turning_share_max > TURNING_SHARE:
            out.append(f"a vertical moment of {self.turning_share_max:.2f} of the soles' "
                       f"friction (at most {TURNING_SHARE:g})")  # fmt: skip
        if self.leg_effort_excess > 0:
            out.append(f"{self.leg_effort_joint} {100 * self.leg_effort_excess:.1f} % over its "
                       "torque budget in single support")  # fmt: skip
        return out


def check_stepping(times: np.ndarray, q: np.ndarray, plan=None, tracks=None,
                   reference: np.ndarray | None = None,
                   robot: SteppingRobot = NAO_STEPPING) -> SteppingCheck:  # fmt: skip
    """Check a commanded stepping dance (module docstring): joint angles ``q`` (T, n)
    [rad] of ``robot`` at ``times`` (T,) [s]; with ``plan`` (and its ``tracks`` and ZMP
    ``reference`` (T, 2)), its contacts and reference are compared too."""
    model = robot.model
    nao = model is NAO
    times, q = np.asarray(times, dtype=float), np.asarray(q, dtype=float)
    angles = dict(zip(model.joint_names, q.T, strict=True))
    base, com, acceleration, rate, zmp = _motion(times, q, model)
    polygons = balance.support_polygons(base.corners, base.on_floor)
    margin = balance.margins(zmp, polygons)
    finite = np.isfinite(margin)
    required = zmp_margin(robot)
    turning = turning_share(base, com, acceleration, rate, model)
    # the soles on the floor: flat, and still within each contact
    poses = kinematics.link_poses(model, angles)
    ankles = {frame.name: frame.parent for frame in model.fixed_frames}
    tilt, travel = 0.0, 0.0
    for j, f in enumerate(FEET):
        r = base.rotation @ poses[ankles[f]][0]
        down = base.on_floor[:, j]
        if down.any():
            tilt = max(tilt, float(np.arccos(np.clip(r[down, 2, 2], -1.0, 1.0)).max()))
        centre = base.corners[:, j].mean(axis=1)
        travel = max(travel, float(balance.foot_slip(centre[:, None, :], down[:, None])[0]))
    mismatch, reference_margin = 0, np.inf
    differs = np.zeros(len(times), bool)
    if plan is not None:
        planned = plan.support_at(times)
        found = base.on_floor[:, 0] * 1 + base.on_floor[:, 1] * 2
        differs = planned != found
        if tracks is not None:  # a swing sole not yet (or no longer) ON_FLOOR up may be either
            low = np.stack([tracks[f][:, 2] <= ON_FLOOR for f in ("left", "right")], axis=1)
            either = (low[:, 0] * 1 + low[:, 1] * 2) | planned
            differs &= ~((found | planned) == either)
        mismatch = int(np.sum(differs))
        if tracks is not None and reference is not None:
            from dancebench.stepping.swing import support_polygons

            reference_margin = float(balance.margins(reference, support_polygons(
                plan, times, tracks, robot)).min())  # fmt: skip
    if nao:
        from dancebench.refine.collision_repair import pair_distances
        from dancebench.robots.nao.collision_pairs import collision_pairs

        pairs = collision_pairs()
        distances = pair_distances(angles, pairs, exact_below=0.04)
    else:
        from dancebench.humanoid.clearance import pair_distances as robot_distances
        from dancebench.robots.pairs import collision_pairs as robot_pairs

        pairs = robot_pairs(model)
        distances = robot_distances(model, poses=poses, pairs=pairs)
    worst = distances.min(axis=0)
    lim = model.limits()
    names = model.joint_names
    lo = np.array([lim[n][0] for n in names])
    hi = np.array([lim[n][1] for n in names])
    speed = np.array([lim[n][2] for n in names])
    excess = float(np.max(np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)))
    velocity = np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None] if len(q) > 1 else 0 * q
    from dancebench.stepping.leg_effort import stance_effort_excess

    leg_excess, leg_joint, leg_over = stance_effort_excess(
        times, q, base.rotation, base.position, base.on_floor, model)
    failing = (~(margin >= required) | differs | (turning > TURNING_SHARE)
               | (distances.min(axis=1) < CLEARANCE) | leg_over)  # fmt: skip
    if len(q) > 1:
        failing[1:] |= (velocity > speed).any(axis=1)
    check = SteppingCheck(
        ok=False,
        zmp_margin_m=float(margin[finite].min()) if finite.any() else -np.inf,
        zmp_outside=int(np.sum(~(margin >= 0))),
        reference_margin_m=reference_margin,
        contact_mismatch=mismatch,
        sole_tilt_rad=tilt,
        sole_travel_m=travel,
        clearance_m=float(worst.min()),
        pairs_left=tuple(f"{a}|{b}" for (a, b), d in zip(pairs, worst, strict=True)
                         if d < CLEARANCE),  # fmt: skip
        limit_excess_rad=excess,
        speed_excess=float(np.max(velocity / speed) - 1.0) if len(q) > 1 else -1.0,
        effort_excess=_arm_effort_excess(times, angles) if nao else -1.0,
        single_support_fraction=float(np.mean(base.on_floor.sum(axis=1) == 1)),
        first_failure_s=float(times[np.argmax(failing)]) if failing.any() else None,
        leg_effort_excess=leg_excess,
        leg_effort_joint=leg_joint,
        margin_required_m=required,
        turning_share_max=float(np.nanmax(turning)) if np.isfinite(turning).any() else 0.0,
    )
    from dataclasses import replace

    return replace(check, ok=not check.failures())




def _arm_effort_excess(times, angles) -> float:
    from dancebench.refine.dance_check import arm_effort_excess

    return arm_effort_excess(times, angles)


def commanded_balance(times: np.ndarray, q: np.ndarray, model: RobotModel = NAO) -> dict:
    """metrics.json ``kinematic_balance`` of a stepping dance: the whole-body ZMP and the CoM
    of the commanded motion on its floating base (:func:`floating_base`) against the support
    polygon of the soles on the floor (margins in mm; the same fields as
    :func:`dancebench.retarget.kinematic_balance.kinematic_balance`)."""
    from dancebench.common.numbers import finite_min_mm, fraction

    base, com, zmp = commanded_motion(times, q, model)
    polygons = balance.support_polygons(base.corners, base.on_floor)
    zmp_margins = balance.margins(zmp, polygons)
    com_margin = balance.margins(com[:, :2], polygons)
    return {
        "zmp_margin_min_mm": finite_min_mm(zmp_margins),
        "zmp_outside_fraction": fraction(~(zmp_margins >= 0)),
        "com_margin_min_mm": finite_min_mm(com_margin),
        "com_outside_fraction": fraction(com_margin < 0),
        "single_support_fraction": fraction(base.on_floor.sum(axis=1) == 1),
        "samples": int(len(times)),
    }


__all__ = ["CLEARANCE", "MARGIN", "ON_FLOOR", "REFERENCE_MARGIN", "FloatingBase",
           "SteppingCheck", "check_stepping", "commanded_balance", "commanded_motion",
           "floating_base", "single_support_reach", "turning_share", "zmp_margin"]  # fmt: skip
