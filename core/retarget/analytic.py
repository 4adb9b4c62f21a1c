"""NAO joint angles from body-model joint positions (paper eqs. 6-15), and back.

:func:`nao_angles` extracts the angles,
:func:`dancebench.robots.nao.labels.robot_points` is its inverse (NAO's forward
kinematics expressed as body-model labels), so ``nao_angles(robot_points(q)) == q``.

Which NAO frame each label is: :mod:`dancebench.robots.nao.labels`.

Angles are radians, before any clamping (see :mod:`dancebench.retarget.limits`). MSP is ignored
(NAO has no middle spine joint; :mod:`dancebench.keyposes.adapt` removes it). Joints the paper does
not retarget (head, wrists, hands) and the ankle rolls are 0.

Deviations from the printed equations (the geometric intent wins; each is tested by a round
trip on NAO's own poses in ``tests/test_retarget.py``):

- Eq. 7: NAO's positive ShoulderPitch lowers the arm (a rotation about +y takes x to -z), so
  ``ShoulderPitch = atan2(-v'_z, v'_x)``, not ``atan2(v'_z, v'_x)``.
- Eq. 8: the shoulder->elbow line is not NAO's upper-arm x axis: the elbow sits ElbowOffsetY
  = 15 mm to the side, ``atan2(15, 105)`` = 8.1 deg of roll away. That offset is subtracted,
  which makes the extraction exact on NAO's geometry; the printed equation would be 8 deg off.
- Eq. 9: the forearm is undone by ``Rz(-ShoulderRoll) Ry(-ShoulderPitch) R_ub^T`` (inverse
  rotations, in that order), and then ElbowRoll is the forearm's bend away from the upper-arm
  axis (z axis) and ElbowYaw the azimuth of that bend about the upper-arm axis (x axis). The
  printed equation applies roll before yaw, which would be NAO's chain in the wrong order.
- Eqs. 11-12: NAO's HipRoll is the parent of HipPitch (thigh = Rx(roll) Ry(pitch)), so the
  roll is read first, ``HipRoll = atan2(t_y, -t_z)``, then the pitch. Eq. 11 also calls the
  pitch "roll".
- Eq. 13: HipYawPitch is not a yaw about z: NAO's axis is (0, 1, -+1)/sqrt(2), in the
  sagittal-transverse diagonal. It is the rotation about that axis which brings the leg's
  bending plane (thigh, shank and foot, spanned by the pitch joints) upright; see
  :func:`hip_yaw_pitch_of_leg`. One motor drives both legs: the two legs' values are averaged,
  weighted by how well each leg's plane is defined.
- Eqs. 14-15: the knee and ankle are read in the thigh and shank frames
  ``R_hyp Rx(HipRoll) Ry(HipPitch [+ KneePitch])``, which is NAO's chain; the printed rotation
  order (yaw after roll) is not. Eq. 15's foot vector is offset by the 24 deg of the ball
  point below the ankle, which is subtracted as the elbow offset is.

Two solutions: a thigh direction is reached by (HipRoll, HipPitch) and by (HipRoll + pi,
pi - HipPitch). The first, with |HipPitch| <= 90 deg, is taken unless the second is nearer
NAO's ranges (a thigh raised behind the body), so that clamping starts from the better one.

Singularities and what is done there:

- ElbowYaw is undefined with a straight elbow (the hand does not depend on it): 0 when the
  bend is below :data:`STRAIGHT` rad.
- ShoulderRoll/ShoulderPitch are undefined with the upper arm along the shoulder line, beyond
  NAO's ShoulderRoll limits; HipRoll with the thigh horizontal (HipPitch = -+90 deg).
- HipYawPitch needs a leg plane: from the knee bend, else from the foot. Within NAO's
  AnklePitch limits the ankle->ball line is at least 12.9 deg off the shank, so the plane,
  and HipYawPitch, is defined on every in-limit pose. Only a human leg that is straight with
  the ball of the foot in line with the shank leaves it undefined; if both legs are like
  that it tends to 0 (the paper's choice), and the points are still reproduced, since no
  label then depends on it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.common.errors import RetargetError
from dancebench.robots.nao import JOINT_NAMES, joint
from dancebench.robots.nao.labels import FOOT_POINT

STRAIGHT = 1e-9  # [rad] elbow bend below which ElbowYaw is set to 0
CHUNK = 8192  # frames per block in nao_angles (speed only; results do not depend on it)
# Weight of the foot against the knee when fixing a leg's bending plane (HipYawPitch): both
# lie in the plane of NAO's pitch joints; a bent knee defines it best, the foot takes over
# on a straight leg. Both cues agree exactly on NAO's own poses, whatever the weight.
FOOT_PLANE_WEIGHT = 0.25
# Added to the two legs' plane weights so that two straight legs give HipYawPitch -> 0.
_PLANE_EPS = 1e-12

#: Labels :func:`nao_angles` needs.
REQUIRED_LABELS = (
    "LSH", "RSH", "CSH", "CHIP", "LELB", "RELB", "LHND", "RHND",
    "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK", "RANK", "LFOOT", "RFOOT",
)  # fmt: skip
#: Joints :func:`nao_angles` extracts; every other NAO joint comes out 0.
RETARGETED_JOINTS = tuple(
    f"{side}{name}"
    for side in "LR"
    for name in (
        "ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll",
        "HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch",
    )
)  # fmt: skip

# Roll [rad] of the shoulder->elbow line off the upper-arm x axis (ElbowOffsetY).
_ELBOW_OFFSET = {
    s: float(np.arctan2(joint(f"{s}ElbowYaw").origin[1], joint(f"{s}ElbowYaw").origin[0]))
    for s in "LR"
}
# Pitch [rad] of the ankle->ball line below the foot's x axis.
_FOOT_OFFSET = float(np.arctan2(-FOOT_POINT[2], FOOT_POINT[0]))
_RANGE = {j: (joint(j).lower, joint(j).upper) for j in JOINT_NAMES}
_HYP_AXIS = {
    s: np.asarray(joint(f"{s}HipYawPitch").axis) / np.linalg.norm(joint(f"{s}HipYawPitch").axis)
    for s in "LR"
}


# --- vector kernels -------------------------------------------------------------------------
# A vector is a tuple (x, y, z) of arrays of shape (frames,): every kernel below is a handful
# of elementwise operations on contiguous arrays, which is what makes the extraction fast.
# Rotations are undone with cosines and sines read off vector components, not with trig.

Vec = tuple[np.ndarray, np.ndarray, np.ndarray]


def _sub(a, b) -> Vec:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _dot(a, b) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b) -> Vec:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _scale(a, k) -> Vec:
    return a[0] * k, a[1] * k, a[2] * k


def _unit(a) -> Vec:
    return _scale(a, 1.0 / np.sqrt(_dot(a, a)))


def _cos_sin(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of ``atan2(y, x)`` without trig; (1, 0) where x = y = 0, as atan2 gives 0."""
    rho = np.sqrt(x * x + y * y)
    zero = rho == 0.0
    inverse = 1.0 / (rho + zero)
    return x * inverse + zero, y * inverse


def _undo_y(v, c, s) -> Vec:
    """``Ry(-angle) v`` given cos and sin of the angle."""
    return c * v[0] - s * v[2], v[1], s * v[0] + c * v[2]


def _undo_x(v, c, s) -> Vec:
    """``Rx(-angle) v`` given cos and sin of the angle."""
    return v[0], c * v[1] + s * v[2], c * v[2] - s * v[1]


def _undo_z(v, c, s) -> Vec:
    """``Rz(-angle) v`` given cos and sin of the angle."""
    return c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]


def _undo_axis(v, axis: np.ndarray, c, s) -> Vec:
    """Rotation of ``v`` by minus an angle about the fixed unit ``axis`` (Rodrigues)."""
    ax, ay, az = (float(a) for a in axis)
    along = (ax * v[0] + ay * v[1] + az * v[2]) * (1.0 - c)
    return (
        c * v[0] - s * (ay * v[2] - az * v[1]) + ax * along,
        c * v[1] - s * (az * v[0] - ax * v[2]) + ay * along,
        c * v[2] - s * (ax * v[1] - ay * v[0]) + az * along,
    )


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _excess(angle: np.ndarray, lower: float, upper: float) -> np.ndarray:
    """How far [rad] ``angle`` lies outside ``[lower, upper]`` on the circle; 0 inside."""
    outside = np.minimum(np.mod(lower - angle, 2.0 * np.pi), np.mod(angle - upper, 2.0 * np.pi))
    return np.where((angle >= lower) & (angle <= upper), 0.0, outside)


# --- body frames (eqs. 6 and 10) --------------------------------------------------------------


def body_axes(left, right, top, bottom) -> tuple[Vec, Vec, Vec]:
    """Unit axes (x, y, z) of a body frame (eqs. 6 and 10); points are :data:`Vec`.

    y along ``left - right``, z the spine ``top - bottom`` made perpendicular to y, x = y x z
    (forward). ``R_ub`` is (LSH, RSH, CSH, CHIP); ``R_lb`` is (LHIP, RHIP, CSH, CHIP).
    """
    y = _unit(_sub(left, right))
    x = _unit(_cross(y, _sub(top, bottom)))
    return x, y, _cross(x, y)


def _local(axes, v) -> Vec:
    """``R^T v``: the vector ``v`` in the frame whose axes are ``axes``."""
    return _dot(axes[0], v), _dot(axes[1], v), _dot(axes[2], v)


# --- arms (eqs. 7-9) ------------------------------------------------------------------------


def arm_angles(upper, forearm, side: str) -> dict[str, np.ndarray]:
    """ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll [rad] of one arm (eqs. 7-9).

    Args:
        upper: Shoulder -> elbow in the upper-body frame R_ub, a :data:`Vec`.
        forearm: Elbow -> hand in R_ub.
        side: "L" or "R".
    """
    sign = 1.0 if side == "L" else -1.0
    pitch = np.arctan2(-upper[2], upper[0])
    c_pitch, s_pitch = _cos_sin(upper[0], -upper[2])
    in_plane = np.sqrt(upper[0] * upper[0] + upper[2] * upper[2])  # x once the pitch is undone
    line = np.arctan2(upper[1], in_plane)
    c_line, s_line = _cos_sin(in_plane, upper[1])
    offset = _ELBOW_OFFSET[side]
    c_off, s_off = np.cos(offset), np.sin(offset)
    c_roll, s_roll = c_line * c_off + s_line * s_off, s_line * c_off - c_line * s_off
    w = _undo_z(_undo_y(forearm, c_pitch, s_pitch), c_roll, s_roll)
    bend = np.arctan2(np.sqrt(w[1] * w[1] + w[2] * w[2]), w[0])
    yaw = np.arctan2(-sign * w[2], -sign * w[1])
    return {
        f"{side}ShoulderPitch": pitch,
        f"{side}ShoulderRoll": line - offset,
        f"{side}ElbowYaw": np.where(bend < STRAIGHT, 0.0, yaw),
        f"{side}ElbowRoll": -sign * bend,
    }


# --- legs (eqs. 11-15) ----------------------------------------------------------------------


def leg_plane_normal(thigh, shank, ball) -> Vec:
    """Normal of a leg's bending plane, not normalised; its squared length is the weight.

    NAO's knee and ankle pitch joints keep thigh, shank and the ankle->ball line in one plane
    (AnkleRoll 0), whose normal is the leg's y axis ``R_hyp Rx(HipRoll) e_y``. The knee bend
    gives it with weight sin(bend); the foot, always ahead of the shank on NAO, with
    :data:`FOOT_PLANE_WEIGHT` x sin(foot-shank angle):
    ``t x s + w b x s = (t + w b) x s`` for unit thigh, shank and ball vectors.
    """
    t, s, b = _unit(thigh), _unit(shank), _unit(ball)
    return _cross(_sub(t, _scale(b, -FOOT_PLANE_WEIGHT)), s)


def hip_yaw_pitch_of_leg(normal, side: str) -> np.ndarray:
    """HipYawPitch [rad] that makes one leg's plane reachable (replaces eq. 13).

    With thigh = ``R_hyp Rx(roll) Ry(pitch)``, the leg's y axis ``R_hyp Rx(roll) e_y`` is
    perpendicular to ``R_hyp e_x``; for the hip axis ``a`` (a_x = 0) that is
    ``cos(h) n_x + sin(h) (a_z n_y - a_y n_z) = 0``. The root in (-90, 90] deg is taken (NAO's
    range is -65.6..42.4 deg); the sign of ``normal`` does not matter.
    """
    a = _HYP_AXIS[side]
    g = a[2] * normal[1] - a[1] * normal[2]
    return np.arctan2(-normal[0] * np.sign(g), np.abs(g))


def shared_hip_yaw_pitch(normal_left, normal_right) -> np.ndarray:
    """The one HipYawPitch of both legs [rad]: each leg's value weighted by its plane's weight.

    On NAO's own poses both legs give the same value, so the average is exact; on a human
    pose it is the compromise the single motor can make.
    """
    h_left = hip_yaw_pitch_of_leg(normal_left, "L")
    h_right = hip_yaw_pitch_of_leg(normal_right, "R")
    w_left, w_right = _dot(normal_left, normal_left), _dot(normal_right, normal_right)
    return (w_left * h_left + w_right * h_right) / (w_left + w_right + _PLANE_EPS)


def _nearer_thigh_branch(roll, pitch, c_roll, s_roll, c_pitch, side: str):
    """Swap to the other thigh solution where it is nearer NAO's HipRoll/HipPitch ranges.

    ``(roll + pi, pi - pitch)`` points the thigh the same way, with the knee bending forward.
    It can only be nearer where ``roll`` is out of range: with the roll in range, the other
    roll is at least 1.97 rad out, more than the 1.09 rad any pitch in [-90, 90] deg can be.
    A thigh raised behind the dancer is such a case. Returns the (possibly swapped) roll,
    pitch and the cosines/sines of :func:`leg_angles` (sin of the pitch is unchanged).
    """
    roll_range, pitch_range = _RANGE[f"{side}HipRoll"], _RANGE[f"{side}HipPitch"]
    rows = np.flatnonzero((roll < roll_range[0]) | (roll > roll_range[1]))
    if rows.size == 0:
        return roll, pitch, c_roll, s_roll, c_pitch
    r, q = roll[rows], pitch[rows]
    r2, q2 = _wrap(r + np.pi), _wrap(np.pi - q)
    swap = rows[
        _excess(r2, *roll_range) + _excess(q2, *pitch_range)
        < _excess(r, *roll_range) + _excess(q, *pitch_range)
    ]
    roll, pitch = roll.copy(), pitch.copy()
    c_roll, s_roll, c_pitch = c_roll.copy(), s_roll.copy(), c_pitch.copy()
    roll[swap], pitch[swap] = _wrap(roll[swap] + np.pi), _wrap(np.pi - pitch[swap])
    c_roll[swap], s_roll[swap], c_pitch[swap] = -c_roll[swap], -s_roll[swap], -c_pitch[swap]
    return roll, pitch, c_roll, s_roll, c_pitch


def leg_angles(thigh, shank, ball, hip_yaw_pitch, side: str) -> dict[str, np.ndarray]:
    """HipRoll, HipPitch, KneePitch, AnklePitch [rad] of one leg given HipYawPitch.

    The thigh direction is matched exactly; the shank and the ankle->ball line are projected
    onto the leg's bending plane, which gives the knee and foot positions NAO can reach with
    that thigh that are nearest to the given ones.

    Args:
        thigh, shank, ball: Hip -> knee, knee -> ankle, ankle -> foot in the lower-body frame
            R_lb, each a :data:`Vec`.
        hip_yaw_pitch: Shape (frames,) [rad].
        side: "L" or "R".
    """
    axis = _HYP_AXIS[side]
    c_hyp, s_hyp = np.cos(hip_yaw_pitch), np.sin(hip_yaw_pitch)
    t = _undo_axis(thigh, axis, c_hyp, s_hyp)
    roll = np.arctan2(t[1], -t[2])
    c_roll, s_roll = _cos_sin(-t[2], t[1])
    across = np.sqrt(t[1] * t[1] + t[2] * t[2])
    pitch = np.arctan2(-t[0], across)
    c_pitch, s_pitch = _cos_sin(across, -t[0])
    roll, pitch, c_roll, s_roll, c_pitch = _nearer_thigh_branch(
        roll, pitch, c_roll, s_roll, c_pitch, side
    )
    s = _undo_y(_undo_x(_undo_axis(shank, axis, c_hyp, s_hyp), c_roll, s_roll), c_pitch, s_pitch)
    knee = np.arctan2(-s[0], -s[2])
    c_knee, s_knee = _cos_sin(-s[2], -s[0])
    c_shank = c_pitch * c_knee - s_pitch * s_knee  # the pitches add up about the same y axis
    s_shank = s_pitch * c_knee + c_pitch * s_knee
    b = _undo_y(_undo_x(_undo_axis(ball, axis, c_hyp, s_hyp), c_roll, s_roll), c_shank, s_shank)
    ankle = _wrap(np.arctan2(-b[2], b[0]) - _FOOT_OFFSET)
    return {
        f"{side}HipRoll": roll,
        f"{side}HipPitch": pitch,
        f"{side}KneePitch": knee,
        f"{side}AnklePitch": ankle,
    }


def _extract(p: dict[str, Vec], out: dict[str, np.ndarray], rows: slice) -> None:
    """Angles of the frames ``rows`` into ``out``, from points ``p`` given as :data:`Vec`."""
    upper = body_axes(p["LSH"], p["RSH"], p["CSH"], p["CHIP"])
    lower = body_axes(p["LHIP"], p["RHIP"], p["CSH"], p["CHIP"])
    angles = {}
    for side in "LR":
        upper_arm, forearm = [_local(upper, _sub(p[f"{side}{k1}"], p[f"{side}{k0}"]))
                              for k0, k1 in (("SH", "ELB"), ("ELB", "HND"))]  # fmt: skip
        angles.update(arm_angles(upper_arm, forearm, side))
    legs = {
        side: [_local(lower, _sub(p[f"{side}{k1}"], p[f"{side}{k0}"]))
               for k0, k1 in (("HIP", "KNEE"), ("KNEE", "ANK"), ("ANK", "FOOT"))]
        for side in "LR"
    }  # fmt: skip
    hyp = shared_hip_yaw_pitch(leg_plane_normal(*legs["L"]), leg_plane_normal(*legs["R"]))
    angles["LHipYawPitch"] = angles["RHipYawPitch"] = hyp
    for side in "LR":
        thigh, shank, ball = legs[side]
        angles.update(leg_angles(thigh, shank, ball, hyp, side))
    for name, value in angles.items():
        out[name][rows] = value


# --- public API -----------------------------------------------------------------------------


def _checked(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    missing = [label for label in REQUIRED_LABELS if label not in points]
    if missing:
        raise RetargetError(
            f"nao_angles needs the labels {', '.join(REQUIRED_LABELS)}; "
            f"missing: {', '.join(missing)}"
        )
    out = {label: np.asarray(points[label], dtype=float) for label in REQUIRED_LABELS}
    shapes = {label: p.shape for label, p in out.items()}
    first = shapes["CHIP"]
    if len(first) != 2 or first[1] != 3 or any(s != first for s in shapes.values()):
        raise RetargetError(f"every label must be an array of shape (frames, 3); got {shapes}")
    return out


def nao_angles(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """NAO joint angles [rad] from body-model joint positions, before any clamping.

    Args:
        points: Label -> positions [m], each shape (frames, 3), in any one right-handed frame
            (only differences of points are used). Needs :data:`REQUIRED_LABELS`.

    Returns:
        All 26 NAOqi joints -> shape (frames,). :data:`RETARGETED_JOINTS` are extracted,
        RHipYawPitch equals LHipYawPitch, every other joint is 0.

    Raises:
        RetargetError: a required label is missing or the shapes are wrong.
    """
    p = _checked(points)
    n = p["CHIP"].shape[0]
    out = {name: np.zeros(n) for name in JOINT_NAMES}
    # Blocks of frames small enough that the intermediates stay in the CPU cache.
    for start in range(0, n, CHUNK):
        rows = slice(start, min(start + CHUNK, n))
        block = {k: (v[rows, 0], v[rows, 1], v[rows, 2]) for k, v in p.items()}
        _extract(block, out, rows)
    return out


__all__ = [
    "REQUIRED_LABELS", "RETARGETED_JOINTS", "nao_angles",
]  # fmt: skip
