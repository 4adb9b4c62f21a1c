"""Where the paper's body-model labels sit on a robot: its forward kinematics as labels.

Each :class:`~dancebench.robots.model.RobotModel` names, for every label but CSH and CHIP, a
link and an offset in that link's frame (``model.labels``); CSH and CHIP are the midpoints of
the shoulders and of the hips, as in both rig maps. NAO's table
(:mod:`dancebench.robots.nao.labels`) is the same as data: HEAD the neck joint frame, the
shoulder, elbow and wrist frames, the hips, knees and ankles, and the foot point on the sole
ahead of the ankle. Root frame, z-up, metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.common.errors import RobotModelError

from .kinematics import link_poses
from .model import RobotModel

#: The labels :func:`robot_points` returns: the body model's, without MSP (no robot has a
#: middle spine joint; paper Fig. 2).
ROBOT_LABELS = (
    "HEAD", "CSH", "LSH", "RSH", "LELB", "RELB", "LHND", "RHND",
    "CHIP", "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK", "RANK", "LFOOT", "RFOOT",
)  # fmt: skip
MIDPOINTS = {"CSH": ("LSH", "RSH"), "CHIP": ("LHIP", "RHIP")}


def robot_points(model: RobotModel, angles: Mapping[str, object], *,
                 poses: Mapping | None = None) -> dict[str, np.ndarray]:  # fmt: skip
    """The body-model labels of ``model`` in joint angles ``angles`` [rad] (scalars or
    (frames,); missing joints at 0): :data:`ROBOT_LABELS` -> (frames, 3) [m] in the root
    frame. ``poses``: the :func:`~dancebench.robots.kinematics.link_poses` of those angles,
    if already computed."""
    missing = [k for k in ROBOT_LABELS if k not in MIDPOINTS and k not in model.labels]
    if missing:
        raise RobotModelError(f"{model.title} has no place for label(s) {', '.join(missing)}")
    poses = link_poses(model, angles) if poses is None else poses
    out = {}
    for label, (link, offset) in model.labels.items():
        rotation, position = poses[link]
        out[label] = position + rotation @ np.asarray(offset) if any(offset) else position
    for label, (a, b) in MIDPOINTS.items():
        out[label] = 0.5 * (out[a] + out[b])
    return {label: np.array(out[label]) for label in ROBOT_LABELS}
