"""What NAO's arm motors can do: the torques an arm motion asks of them.

The engines bound every servo's torque by the joint's effort limit (1.33 N m at the shoulder
pitch). A dance that asks more is not tracked: measured on refined salsas at 164 bpm, the
shoulders lagged their commands by up to 1.1 rad in all three engines and the wrists then hit
the torso although the commanded path kept 16 mm clear.

With the torso still (both feet planted, it sways by centimetres), the motor torques of the
arm joints are modelled as ``tau = M(q) q'' - G(q)``: ``M`` the arm joints' block of the
joint-space mass matrix (``sum over links of m Jv^T Jv + Jw^T I Jw``, each arm a 4 x 4
block), ``G`` gravity's torque about each joint's axis with the torso upright (the motor holds
against it). The velocity products (Coriolis, centrifugal) are left out (measured on the
bundled salsa against MuJoCo's inverse dynamics: 0.02 N m of 1.6) and so are the wrists and
hands (2e-6 kg hand links); a planned torque uses only :data:`EFFORT_USE` of the limit to
leave the servo room for them and for correcting its error. Torso frame, z-up; angles [rad],
torques [N m].
"""

from __future__ import annotations

import numpy as np

from dancebench.common.rotations import cross

from . import JOINT_NAMES, joint, joints_above
from .description import INERTIALS
from .kinematics import link_poses
from .momentum import inertia_matrix

#: Fraction of the effort limit a planned motion may use.
EFFORT_USE = 0.8
GRAVITY_Z = -9.81  # [m/s^2] along the torso's z axis (upright)
ARM_JOINTS: tuple[str, ...] = tuple(
    n for n in JOINT_NAMES if "Shoulder" in n or "Elbow" in n
)


def arm_torque_model(angles: dict) -> tuple[np.ndarray, np.ndarray]:
    """``(M, G)``: the arm joints' mass matrix (configurations, 8, 8) [kg m^2] (zero between
    the arms) and gravity torques (configurations, 8) [N m], in :data:`ARM_JOINTS` order, at
    ``angles`` (NAOqi joint -> (configurations,) [rad])."""
    poses = link_poses(angles)
    n = len(next(iter(poses.values()))[1])
    m = len(ARM_JOINTS)
    axes, origins = [], []
    for name in ARM_JOINTS:
        j = joint(name)
        rotation, origin = poses[j.child]
        axes.append(rotation @ (np.asarray(j.axis) / np.linalg.norm(j.axis)))
        origins.append(origin)
    mass_matrix = np.zeros((n, m, m))
    gravity = np.zeros((n, m))
    for link, part in INERTIALS.items():
        moved = [k for k, name in enumerate(ARM_JOINTS) if name in joints_above(link)]
        if not moved:
            continue
        r, p = poses[link]
        com = p + r @ np.asarray(part.com)
        axis = np.stack([axes[k] for k in moved], axis=1)  # (n, moved, 3), torso frame
        linear = cross(axis, com[:, None, :] - np.stack([origins[k] for k in moved], axis=1))
        # m (a x r).(b x r) + a^T R I R^T b: the axes taken into the link's frame once
        in_link = np.einsum("nki,nij->nkj", axis, r)
        block = part.mass * np.einsum("nai,nbi->nab", linear, linear) + np.einsum(
            "nai,nbi->nab", in_link @ inertia_matrix(part.inertia), in_link)
        mass_matrix[:, np.array(moved)[:, None], np.array(moved)[None, :]] += block
        for a in moved:
            # (r x m g) . axis with g = (0, 0, g_z): m g_z (axis_x r_y - axis_y r_x)
            lever = com - origins[a]
            gravity[:, a] += part.mass * GRAVITY_Z * (lever[:, 1] * axes[a][:, 0]
                                                      - lever[:, 0] * axes[a][:, 1])  # fmt: skip
    return mass_matrix, gravity


def arm_torques(angles: dict, accelerations: np.ndarray) -> np.ndarray:
    """Modelled motor torques (configurations, 8) [N m] of the arm joints for joint
    accelerations (configurations, 8) [rad/s^2] in :data:`ARM_JOINTS` order."""
    mass_matrix, gravity = arm_torque_model(angles)
    return np.einsum("nij,nj->ni", mass_matrix, accelerations) - gravity


def effort_budget() -> np.ndarray:
    """Planned torque bound (8,) [N m]: EFFORT_USE of each arm joint's effort limit."""
    from . import limits

    table = limits()
    return EFFORT_USE * np.array([table[n][3] for n in ARM_JOINTS])


__all__ = ["ARM_JOINTS", "EFFORT_USE", "arm_torque_model", "arm_torques", "effort_budget"]
