"""Balance-safe key-poses: both soles flat on the floor, the CoM and the kinematic ZMP inside
the support polygon with a margin, by changing the leg joints as little as possible.

The paper leaves balance "outside the scope". Here the retargeted key-poses (analytic or
optimised) are refined so that the trajectory :mod:`dancebench.retarget.trajectory` builds from
them can be danced standing, in any engine:

Contact. The dance is played in double support: both soles flat on the floor, side by side in
NAO's stance (:data:`STANCE`: parallel, 100 mm apart, as NAO's neutral pose), and they stay
where they are. The key-poses do lift a foot now and then (by 0-250 mm at NAO's scale on the
bundled clips), but one quarter-beat (0.14-0.18 s) is far too short to move the weight onto
one foot and back: shifting the CoM the 50 mm to over a sole and back within it asks for a
ZMP excursion of ``(h/g) pi^2/(2 T^2) x 50 mm`` = 250-400 mm, beyond any foot. A foot the
dance has on the floor is kept there flat; a foot it lifts is kept there too.

Constraints, per key-pose, in NAO's torso frame (z-up: the torso is held upright, so the floor
is parallel to its xy plane; the frame
:func:`dancebench.retarget.kinematic_balance.kinematic_balance` assumes):

- each sole's orientation is the torso's (flat, pointing forward: 3 residuals each);
- the right sole sits at :data:`STANCE` from the left one (3 residuals; same height);
- the CoM projection and the ZMP lie at least :data:`MARGIN` inside the support rectangle
  (the hull of both soles). The trajectory moves each joint by a sine from rest to rest
  between key-poses ``T`` apart, so the CoM acceleration peaks at the key-poses themselves at
  about ``pi^2 / (2 T^2)`` times the CoM step; the cart-table ZMP there is
  ``d_k + kappa (d_k - d_{k-1})`` on arrival and ``d_k - kappa (d_{k+1} - d_k)`` on departure,
  ``kappa = (h / g) pi^2 / (2 T^2)``, with ``d`` the CoM over the floor and ``h`` NAO's
  standing CoM height (an upper bound: bending lowers it). All three points are kept inside.
- the velocity limits between consecutive key-poses (as :mod:`dancebench.refine.optimise`).

Objective: the least change of the leg joints, ``sum (q - q_start)^2`` over HipYawPitch
(shared), HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll of both legs (the knee has to
take part: with both feet planted it sets the hip height). Arms, head and hands keep their
angles; their mass counts in the CoM. With the feet flat and parallel the hip yaw-pitch motor
must come to 0 (its two joints toe the feet in or out, opposite ways).

Solver: :func:`scipy.optimize.least_squares` (bounded by the joint limits) on the joint change
plus heavily weighted constraint residuals, analytic Jacobians (vectorised over key-poses);
the constraints hold to :data:`TOLERANCE` and velocity limits exactly (checked).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from dancebench.common.balance import GRAVITY
from dancebench.common.errors import RetargetError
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
from dancebench.retarget.limits import joint_limit_violations
from dancebench.robots.nao import JOINT_NAMES, joint
from dancebench.robots.nao.description import FIXED_FRAMES, SOLE_CORNERS_OF
from dancebench.robots.nao.kinematics import com_position, frame_positions, link_poses

#: The joints the refinement moves (LHipYawPitch stands for both).
LEG_VARIABLES: tuple[str, ...] = tuple(v for v in VARIABLES if "Hip" in v or "Knee" in v
                                       or "Ankle" in v)  # fmt: skip
STANCE = np.array([0.0, -0.100, 0.0])  # [m] right sole origin from the left one, torso frame
# Where the solve starts: the torso 10 mm above the straight-leg height over the left sole,
# midway between the feet.
_TORSO_START = np.array([0.0, -0.050, 0.323])
MARGIN = 0.020  # [m] CoM and ZMP at least this far inside the support polygon
TOLERANCE = 1e-4  # [m] / [rad] the feet constraints hold to this after the solve
#: Weight of the leg joints' steps between consecutive key-poses against their change from the
#: start. Measured: without it the legs shift the pelvis every quarter-beat to hold the CoM
#: while the arms swing, and two of the four bundled dances fall in MuJoCo and DART although
#: the kinematic ZMP stays inside; at 1 none falls, 3 leaves room.
STEADINESS = 3.0
MAX_NFEV = 200
_W_FOOT = 1e3  # residual weight per rad beyond a joint limit / m beyond reach
_W_SUPPORT = 1e3  # per m of CoM/ZMP beyond the margin, against rad of joint change
_W_STEP = 1e3  # per rad of step beyond the velocity limit
_LEG = np.array([VARIABLES.index(v) for v in LEG_VARIABLES])
_SOLES = {f.name: f for f in FIXED_FRAMES}
_CORNERS = np.asarray(SOLE_CORNERS_OF["l_ankle"])[:, :2]  # (4, 2) left sole, ankle frame [m]
_RIGHT_CORNERS = np.asarray(SOLE_CORNERS_OF["r_ankle"])[:, :2]  # the right one (mirrored)
# Support rectangle over the floor, from the left sole origin: both soles, STANCE apart.
_SUPPORT_LOW = np.minimum(_CORNERS.min(axis=0), _RIGHT_CORNERS.min(axis=0) + STANCE[:2])
_SUPPORT_HIGH = np.maximum(_CORNERS.max(axis=0), _RIGHT_CORNERS.max(axis=0) + STANCE[:2])


def _neutral_com_height() -> float:
    """NAO's CoM height over its soles standing straight [m] (0.297): the highest it gets."""
    return float(com_position({})[0, 2] - frame_positions({})["LSole"][0, 2])


COM_HEIGHT = _neutral_com_height()


def _rotation_error(rotation: np.ndarray) -> np.ndarray:
    """``vee((R - R^T) / 2)`` (n, 3): 0 for R = I, the rotation vector near it [rad]."""
    m = rotation
    return 0.5 * np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0],
                           m[:, 1, 0] - m[:, 0, 1]], axis=1)  # fmt: skip


def feet_and_com(angles: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``{"LSole"/"RSole": (n, 3) [m], "LSole_rot"/"RSole_rot": (n, 3) [rad] (orientation
    error from the torso's), "com": (n, 3) [m]}`` in the torso frame, by NAO's FK."""
    poses = link_poses(angles)
    out = {}
    for name, frame in _SOLES.items():
        rotation, position = poses[frame.parent]
        out[name] = position + rotation @ np.asarray(frame.origin)
        out[f"{name}_rot"] = _rotation_error(rotation)
    out["com"] = com_position(angles)
    return out


# --- the problem -------------------------------------------------------------------------------


def zmp_gain(spacing_s: np.ndarray, height: float = COM_HEIGHT) -> np.ndarray:
    """``kappa = (h/g) pi^2 / (2 T^2)`` per transition: the cart-table ZMP's offset from the
    CoM at a key-pose, per metre of the adjacent CoM step (module docstring)."""
    return height / GRAVITY * np.pi**2 / (2.0 * np.asarray(spacing_s, dtype=float) ** 2)


def _outside(points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """How far (…, 2, 2) [m] 2-D ``points`` (…, 2) are closer than ``margin`` to the low and
    high sides of the support rectangle (0 where they are not), and the sign of d/dpoint."""
    low = (_SUPPORT_LOW + margin) - points
    high = points - (_SUPPORT_HIGH - margin)
    over = np.maximum(np.stack([low, high], axis=-2), 0.0)
    sign = np.array([-1.0, 1.0])[:, None] * (over > 0)
    return over, sign


def leg_angles(torso_from_sole: np.ndarray) -> dict[str, np.ndarray]:
    """Leg joints [rad] that put both soles flat on the floor at :data:`STANCE`, the torso
    upright at ``torso_from_sole`` (n, 3) [m] from the left sole (closed form, HipYawPitch 0).

    Each leg: HipRoll rolls the hip->ankle line into the leg's pitch plane, the knee sets its
    length (thigh 100 mm, tibia 102.9 mm), HipPitch aims it, and AnklePitch = -(HipPitch +
    KneePitch), AnkleRoll = -HipRoll keep the sole parallel to the torso. Out of reach, the
    knee is straight (cos clipped); :func:`reach_excess` says by how much.
    """
    out = {"LHipYawPitch": np.zeros(len(torso_from_sole))}
    out["RHipYawPitch"] = out["LHipYawPitch"].copy()
    for side, sole in (("L", -torso_from_sole), ("R", -torso_from_sole + STANCE)):
        v = sole + _ANKLE_FROM_SOLE - _HIP[side]
        roll = np.arctan2(v[:, 1], -v[:, 2])
        down = -np.hypot(v[:, 1], v[:, 2])
        length = np.hypot(v[:, 0], down)
        cos_knee = (length**2 - _THIGH**2 - _TIBIA**2) / (2 * _THIGH * _TIBIA)
        knee = np.arccos(np.clip(cos_knee, -1.0, 1.0))
        bent = np.arctan2(-_TIBIA * np.sin(knee), -_THIGH - _TIBIA * np.cos(knee))
        pitch = (np.arctan2(v[:, 0], down) - bent + np.pi) % (2 * np.pi) - np.pi
        out |= {f"{side}HipRoll": roll, f"{side}HipPitch": pitch, f"{side}KneePitch": knee,
                f"{side}AnklePitch": -(pitch + knee), f"{side}AnkleRoll": -roll}  # fmt: skip
    return out


def reach_excess(torso_from_sole: np.ndarray) -> np.ndarray:
    """How far (n, 2) [m] each hip->ankle distance exceeds the straight leg (0 if within)."""
    out = []
    for side, sole in (("L", -torso_from_sole), ("R", -torso_from_sole + STANCE)):
        v = sole + _ANKLE_FROM_SOLE - _HIP[side]
        out.append(np.maximum(np.linalg.norm(v, axis=1) - _STRAIGHT, 0.0))
    return np.stack(out, axis=1)


_HIP = {s: np.asarray(joint(f"{s}HipYawPitch").origin) for s in "LR"}
_THIGH = -joint("LKneePitch").origin[2]
_TIBIA = -joint("LAnklePitch").origin[2]
_ANKLE_FROM_SOLE = -np.asarray(_SOLES["LSole"].origin)
_STRAIGHT = (_THIGH + _TIBIA) * (1 - 1e-6)


class _Problem:
    """Residuals of the refinement of all key-poses at once; the variables are the torso
    positions from the left sole, (n, 3) flattened [m]."""

    def __init__(self, start, spacing_s, margin, steadiness):
        self.start = start  # (n, 19) variables of dancebench.refine.optimise
        self.n = len(start)
        self.prev = (np.arange(self.n) - 1) % self.n
        self.next = (np.arange(self.n) + 1) % self.n
        self.kappa_in = zmp_gain(spacing_s[self.prev])  # arriving from k-1
        self.kappa_out = zmp_gain(spacing_s)  # leaving to k+1
        self.limit = step_limits(spacing_s)[:, _LEG]
        self.margin, self.steadiness = margin, steadiness

    def variables(self, flat: np.ndarray) -> np.ndarray:
        """All 19 variables (n, 19): the start's arms, the legs from :func:`leg_angles`."""
        x = self.start.copy()
        legs = leg_angles(flat.reshape(self.n, 3))
        x[:, _LEG] = np.stack([legs[v] for v in LEG_VARIABLES], axis=1)
        return x

    def com_over_floor(self, flat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The CoM's horizontal position (n, 2) [m] from the left sole."""
        com = com_position(angles_of(x))
        return com[:, :2] + flat.reshape(self.n, 3)[:, :2]

    def support_points(self, d):
        """The CoM and its ZMPs at arrival and departure, each (n, 2) [m]."""
        ki, ko = self.kappa_in[:, None], self.kappa_out[:, None]
        return d, d + ki * (d - d[self.prev]), d - ko * (d[self.next] - d)

    def residuals(self, flat: np.ndarray) -> np.ndarray:
        x = self.variables(flat)
        legs = x[:, _LEG]
        step = legs[self.next] - legs
        d = self.com_over_floor(flat, x)
        beyond = np.maximum(LOWER[_LEG] - legs, 0.0) + np.maximum(legs - UPPER[_LEG], 0.0)
        return np.concatenate([
            (legs - self.start[:, _LEG]).ravel(),
            self.steadiness * step.ravel(),
            *[_W_SUPPORT * _outside(p, self.margin)[0].ravel() for p in self.support_points(d)],
            _W_STEP * np.maximum(np.abs(step) - self.limit, 0.0).ravel(),
            _W_FOOT * beyond.ravel(),
            _W_FOOT * reach_excess(flat.reshape(self.n, 3)).ravel(),
        ])  # fmt: skip

    def sparsity(self) -> sparse.csr_matrix:
        """Which residuals each pose's variables touch (pose k: its own rows, the steps and
        ZMPs next to it): the finite-difference Jacobian then takes 9 evaluations, not 3 n."""
        n, m = self.n, len(LEG_VARIABLES)
        own = np.eye(n, dtype=bool)
        near = own | own[self.prev] | own[self.next]
        blocks = [np.repeat(own, m, axis=0), np.repeat(near, m, axis=0)]
        blocks += [np.repeat(own if k == 0 else near, 4, axis=0) for k in range(3)]
        blocks += [np.repeat(near, m, axis=0), np.repeat(own, m, axis=0), np.repeat(own, 2, 0)]
        return sparse.csr_matrix(np.repeat(np.vstack(blocks), 3, axis=1))


@dataclass(frozen=True)
class BalanceRefinement:
    """Refined key-poses and what the refinement did.

    Attributes:
        angles: All 26 joints -> (n,) [rad]: the balance-safe key-poses.
        start: The key-poses it started from, same form.
        eq16_mm / start_eq16_mm: eq. 16 against the adapted key-poses (if given), per group
            (n,) [mm]; empty dicts without them.
        feet_error: Largest sole orientation [rad] / placement [m] error left (<= TOLERANCE).
        support_margin_m: Smallest margin (n,) [m] of the CoM and of the key-pose ZMPs.
        seconds: Wall time [s].
    """

    angles: dict[str, np.ndarray]
    start: dict[str, np.ndarray]
    eq16_mm: dict[str, np.ndarray]
    start_eq16_mm: dict[str, np.ndarray]
    feet_error: float
    support_margin_m: np.ndarray
    seconds: float


def _margins(problem: _Problem, flat: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Smallest distance (n,) [m] of the CoM and its key-pose ZMPs inside the rectangle."""
    d = problem.com_over_floor(flat, x)
    inside = [np.minimum(p - _SUPPORT_LOW, _SUPPORT_HIGH - p).min(axis=1)
              for p in problem.support_points(d)]  # fmt: skip
    return np.min(inside, axis=0)


def feet_error(angles: Mapping[str, np.ndarray]) -> float:
    """Largest deviation of the soles from flat-and-at-STANCE [rad or m], from NAO's FK."""
    k = feet_and_com(angles)
    return float(max(np.abs(k["LSole_rot"]).max(), np.abs(k["RSole_rot"]).max(),
                     np.abs(k["RSole"] - k["LSole"] - STANCE).max()))  # fmt: skip


def refine_balance(
    keypose_angles: Mapping[str, np.ndarray],
    spacing_s: np.ndarray,
    *,
    target: Mapping[str, np.ndarray] | None = None,
    margin: float = MARGIN,
    steadiness: float = STEADINESS,
) -> BalanceRefinement:
    """Balance-safe versions of cyclic key-poses (module docstring).

    Args:
        keypose_angles: NAOqi joint -> (n,) [rad], within the joint limits (e.g. the optimised
            key-poses of :func:`dancebench.refine.optimise.optimise_keyposes`).
        spacing_s: Time from key-pose k to k+1 [s], shape (n,) (cyclic:
            :func:`dancebench.refine.optimise.keypose_spacing`).
        target: The adapted key-poses (label -> (n, 3) [m]) to report eq. 16 against.
        margin: Distance [m] the CoM and ZMP keep from the support polygon's edge.
        steadiness: Weight of the leg joints' steps between key-poses against their change
            from the start [rad/rad] (:data:`STEADINESS`).

    Raises:
        RetargetError: the constraints cannot be met (the residual is reported).
    """
    begin = time.perf_counter()
    start = np.clip(variables_of(keypose_angles), LOWER, UPPER)
    n = len(start)
    spacing = np.broadcast_to(np.asarray(spacing_s, dtype=float), (n,)).copy()
    problem = _Problem(start, spacing, margin, steadiness)
    result = least_squares(problem.residuals, np.tile(_TORSO_START, n), method="trf",
                           jac_sparsity=problem.sparsity(), max_nfev=MAX_NFEV)  # fmt: skip
    x = problem.variables(result.x)
    angles, start_angles = angles_of(x), angles_of(start)
    margins, feet = _margins(problem, result.x, x), feet_error(angles)
    steps = np.abs(x[problem.next] - x)[:, _LEG] - problem.limit
    if (feet > TOLERANCE or margins.min() < margin - TOLERANCE or steps.max() > 0
            or joint_limit_violations(angles)):  # fmt: skip
        raise RetargetError(
            f"balance refinement could not plant both feet and keep the CoM/ZMP {1e3 * margin:g}"
            f" mm inside within NAO's limits: feet error {feet:.2g}, smallest margin "
            f"{1e3 * margins.min():.1f} mm, largest step excess {steps.max():.2g} rad"
        )
    keep_other_joints(angles, start_angles, keypose_angles)
    scores = before_after_similarity(target, angles, start_angles)
    return BalanceRefinement(
        angles=angles,
        start=start_angles,
        eq16_mm=scores[0],
        start_eq16_mm=scores[1],
        feet_error=feet,
        support_margin_m=margins,
        seconds=time.perf_counter() - begin,
    )


def balance_record(refinement: BalanceRefinement, repair, meter, duration_s: float) -> dict:
    """JSON-ready summary of a refinement (and the collision repair that went with it): the
    kinematic balance margins (:func:`dancebench.retarget.kinematic_balance.kinematic_balance`, mm)
    of the trajectory before and after, eq. 16 before and after (mean per group, mm) and what was
    repaired."""
    from dancebench.retarget.kinematic_balance import kinematic_balance
    from dancebench.retarget.trajectory import keypose_trajectory

    def margins(angles):
        trajectory = keypose_trajectory(angles, meter, duration_s)
        q = np.stack([trajectory.angles[name] for name in JOINT_NAMES], axis=1)
        return kinematic_balance(trajectory.times, q)

    def mean(scores):
        return {g: round(float(np.mean(v)), 3) for g, v in scores.items()}

    out = {
        "kinematic_before": margins(refinement.start),
        "kinematic_after": margins(refinement.angles),
        "eq16_before_mm": mean(refinement.start_eq16_mm),
        "eq16_after_mm": mean(refinement.eq16_mm),
        "keypose_margin_min_mm": round(1e3 * float(refinement.support_margin_m.min()), 3),
        "feet_error": refinement.feet_error,
        "seconds": round(refinement.seconds, 3),
    }
    if repair is not None:
        out["collisions_repaired"] = {
            "keyposes": list(repair.colliding_before),
            "pairs": list(repair.pairs_before),
            "min_distance_mm": round(1e3 * repair.min_distance_m, 3),
        }
    return out


__all__ = [
    "COM_HEIGHT", "LEG_VARIABLES", "MARGIN", "STANCE", "STEADINESS", "BalanceRefinement",
    "balance_record",
    "feet_and_com", "feet_error", "leg_angles", "reach_excess", "refine_balance", "zmp_gain",
]  # fmt: skip
