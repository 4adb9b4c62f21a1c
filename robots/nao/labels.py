"""Where the paper's body-model labels sit on NAO, and NAO's forward kinematics as labels.

:func:`robot_points` is the inverse of the retargeting
(:func:`dancebench.retarget.analytic.nao_angles`): ``nao_angles(robot_points(q)) == q``.

Which NAO frame each label is (torso frame of :mod:`.kinematics`, z-up, metres):

=========  =====================================================================
HEAD       the head joints' frame (HeadYaw/HeadPitch, NeckOffsetZ 126.5 mm)
LSH, RSH   the ShoulderPitch frames
CSH        midpoint of LSH and RSH (as in both rig maps)
LELB ...   the ElbowYaw frames (ElbowOffsetY 15 mm off the upper-arm axis)
LHND ...   the WristYaw frames (the wrist, as the rigs' ``lHand``/``CC_Base_L_Hand``)
LHIP ...   the HipYawPitch frames
CHIP       midpoint of LHIP and RHIP (as in both rig maps)
LKNEE ...  the KneePitch frames
LANK ...   the AnklePitch frames
LFOOT ...  :data:`FOOT_POINT` in the foot (AnkleRoll) frame: on the sole, 100 mm ahead
=========  =====================================================================

LFOOT is NAO's "ball of the foot". The ankle->ball line dips ``atan(45.11/100)`` = 24 deg
below the sole, close to the 25-27 deg the bundled salsa dancers' ankle->ball lines dip on
average over their frames, so a flat human foot gives a flat NAO foot (AnklePitch near 0).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from . import joint
from .description import FOOT_HEIGHT
from .kinematics import link_poses

FOOT_POINT = np.array([0.100, 0.0, -FOOT_HEIGHT])  # [m] LFOOT/RFOOT in the foot frame

#: Labels :func:`robot_points` returns: the body model's, without MSP.
ROBOT_LABELS = (
    "HEAD", "CSH", "LSH", "RSH", "LELB", "RELB", "LHND", "RHND",
    "CHIP", "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK", "RANK", "LFOOT", "RFOOT",
)  # fmt: skip

# label -> (NAO joint whose frame it is) for the labels that are a joint frame
_JOINT_FRAME = {
    "HEAD": "HeadPitch",
    **{f"{s}SH": f"{s}ShoulderPitch" for s in "LR"},
    **{f"{s}ELB": f"{s}ElbowYaw" for s in "LR"},
    **{f"{s}HND": f"{s}WristYaw" for s in "LR"},
    **{f"{s}HIP": f"{s}HipYawPitch" for s in "LR"},
    **{f"{s}KNEE": f"{s}KneePitch" for s in "LR"},
    **{f"{s}ANK": f"{s}AnklePitch" for s in "LR"},
}


def robot_points(angles: Mapping[str, object]) -> dict[str, np.ndarray]:
    """The body-model labels of NAO in joint angles ``angles`` (NAO's forward kinematics).

    Args:
        angles: NAOqi joint name -> angle [rad], scalar or shape (frames,); missing joints
            are 0. RHipYawPitch follows LHipYawPitch.

    Returns:
        :data:`ROBOT_LABELS` -> positions [m] in NAO's torso frame, each (frames, 3).
    """
    poses = link_poses(angles)
    by_joint = {j: poses[joint(j).child][1] for j in _JOINT_FRAME.values()}
    out = {label: by_joint[name] for label, name in _JOINT_FRAME.items()}
    for side, foot_link in (("L", "l_ankle"), ("R", "r_ankle")):
        rotation, position = poses[foot_link]
        out[f"{side}FOOT"] = position + rotation @ FOOT_POINT
    out["CSH"] = 0.5 * (out["LSH"] + out["RSH"])
    out["CHIP"] = 0.5 * (out["LHIP"] + out["RHIP"])
    return {label: np.array(out[label]) for label in ROBOT_LABELS}
