"""Where NAO may put a foot: its footstep range, and soles that never overlap.

A footstep is the pose of the foot that lands relative to the other (support) foot, in the
support foot's frame on the floor (its ankle's projection, x forward along the sole, y left,
yaw counter-clockwise): ``(dx, dy, dtheta)``. NAO's walking engine (NAOqi ALMotion's footstep
limits) accepts per step

- :data:`STEP_X` = -0.04 ... +0.08 m forward,
- :data:`STEP_Y` = 0.088 ... 0.16 m foot to foot sideways (the left foot that far left of the
  right one; mirrored for the right),
- :data:`STEP_THETA` = |dtheta| <= 0.5 rad,

and the two soles' outlines (:data:`dancebench.robots.nao.description.SOLE_CORNERS_OF`) must
never overlap. :func:`clip_step` brings a wanted step into that range: clipped box-wise, then,
if the soles would still overlap (a foot turned in toward the other), moved outward
sideways until they are :data:`SOLE_GAP` apart.

Another robot's range is NAO's scaled by leg length (:mod:`dancebench.stepping.robot`): every
function takes the robot's :class:`~dancebench.stepping.robot.SteppingRobot` (default NAO's).

Metres and radians; poses ``(x, y, yaw)`` in the world's floor plane.
"""

from __future__ import annotations

import numpy as np

from dancebench.stepping.robot import NAO_STEPPING, SteppingRobot

STEP_X = NAO_STEPPING.step_x  #: [m] forward range of a step (NAOqi: minStepX, maxStepX)
STEP_Y = NAO_STEPPING.step_y  #: [m] foot-to-foot sideways range (NAOqi: minStepY, maxStepY)
STEP_THETA = NAO_STEPPING.step_theta  #: [rad] largest turn of a step (NAOqi: maxStepTheta)
SOLE_GAP = 0.010  #: [m] the soles kept at least this far apart (the check asks 5 mm of the feet)
#: NAO's sole outlines (4, 2) [m] around each ankle (its projection on the floor),
#: counter-clockwise
SOLE_OUTLINE = NAO_STEPPING.outlines


def compose(pose: np.ndarray, step: np.ndarray) -> np.ndarray:
    """The pose (x, y, yaw) reached by ``step`` (dx, dy, dtheta) from ``pose`` (its frame)."""
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([x + c * step[0] - s * step[1], y + s * step[0] + c * step[1],
                     yaw + step[2]])  # fmt: skip


def relative(pose: np.ndarray, of: np.ndarray) -> np.ndarray:
    """``pose`` (x, y, yaw) in the frame of ``of``: the step that reaches it (compose's
    inverse)."""
    c, s = np.cos(of[2]), np.sin(of[2])
    d = np.asarray(pose[:2], dtype=float) - np.asarray(of[:2], dtype=float)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1],
                     float(np.angle(np.exp(1j * (pose[2] - of[2]))))])  # fmt: skip


def outline(pose: np.ndarray, side: str, robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:
    """The sole's corners (4, 2) [m] of the ``side`` foot at ``pose`` (x, y, yaw)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return robot.outlines[side] @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """The largest separation [m] of two convex polygons (K, 2) along an edge normal of
    either (separating axis theorem): > 0 apart by at least that much, <= 0 overlapping."""
    best = -np.inf
    for poly, other in ((a, b), (b, a)):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        for n, p in zip(normals, poly, strict=True):
            gap = float(np.min((other - p) @ n)) - float(np.max((poly - p) @ n))
            best = max(best, gap)
    return best


def soles_gap(left: np.ndarray, right: np.ndarray,
              robot: SteppingRobot = NAO_STEPPING) -> float:  # fmt: skip
    """Separation [m] of the left sole at pose ``left`` and the right one at ``right``."""
    return polygon_gap(outline(left, "left", robot), outline(right, "right", robot))


def clip_step(step: np.ndarray, foot: str, robot: SteppingRobot = NAO_STEPPING) -> np.ndarray:
    """The step (dx, dy, dtheta) of ``foot`` ("left" or "right": the one landing) from the
    other foot, brought into the robot's range (module docstring)."""
    side = 1.0 if foot == "left" else -1.0
    step_y = robot.step_y
    dx = float(np.clip(step[0], *robot.step_x))
    dy = side * float(np.clip(side * step[1], *step_y))
    dtheta = float(np.clip(step[2], -robot.step_theta, robot.step_theta))
    out = np.array([dx, dy, dtheta])
    while step_gap(out, foot, robot) < SOLE_GAP and side * out[1] < step_y[1]:
        out[1] = side * min(side * out[1] + 0.002, step_y[1])  # outward, 2 mm at a time
    if step_gap(out, foot, robot) < SOLE_GAP:  # turned in too far even for the widest step
        out[2] = 0.5 * out[2] if abs(out[2]) > 1e-3 else 0.0
        return clip_step(out, foot, robot)
    return out


def step_gap(step: np.ndarray, foot: str, robot: SteppingRobot = NAO_STEPPING) -> float:
    """Separation [m] of the soles after ``foot`` lands ``step`` from the other foot."""
    landed = compose(np.zeros(3), step)
    if foot == "left":
        return soles_gap(landed, np.zeros(3), robot)
    return soles_gap(np.zeros(3), landed, robot)


__all__ = ["SOLE_GAP", "SOLE_OUTLINE", "STEP_THETA", "STEP_X", "STEP_Y", "clip_step",
           "compose", "outline", "polygon_gap", "relative", "soles_gap", "step_gap"]  # fmt: skip
