"""The whole-body ZMP of a robot standing on both feet through sine transitions (sec. 3.3).

Between key-poses ``q_a`` and ``q_b`` the trajectory moves every joint by the sine blend
``q(t) = q_a + (q_b - q_a) (1 - cos(pi t / T)) / 2`` over the transition's duration ``T``
[s]. At sample points ``s`` in [0, 1] of it the multibody ZMP
(:func:`dancebench.robots.nao.momentum.multibody_zmp`: the CoM's acceleration, vertical
included, and the rate of angular momentum about it) is computed from the robot's
kinematics by central differences in time, each transition from its own analytic blend (the
acceleration jumps at a key-pose: both sides are sampled, as the end of one transition and
the start of the next). Positions are taken in the left sole's frame, the feet standing
still on the floor: the ZMP is where the floor must push, against the support polygon of
both soles. Vectorised over transitions, samples and finite-difference configurations.
Metres, seconds, the left sole frame (z-up, the floor at z = 0).
"""

from __future__ import annotations

import numpy as np

from dancebench.common import balance
from dancebench.robots.kinematics import link_poses
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.momentum import inertia_matrix, multibody_zmp

#: points of each transition the ZMP is checked at. At 5 (every quarter) G1's ZMP came
#: 6.4 mm from the soles' edge between them where they said 15 (CMU 05_03, at 3/8 of a
#: transition); at 9 the least margin is within 1.4 mm of 41 points' on the four clips
SAMPLES = np.linspace(0.0, 1.0, 9)
_H = 1e-3  #: [s] the finite-difference step in time
_OFFSETS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0]) * _H


def transition_zmp(model: RobotModel, angles_of, q_a: np.ndarray, q_b: np.ndarray,
                   duration: np.ndarray, samples: np.ndarray = SAMPLES, *,
                   pivot: np.ndarray | None = None):  # fmt: skip
    """ZMP (B, S, 2) [m, left sole frame] of B transitions ``q_a`` -> ``q_b`` ((B, m)
    variables, ``angles_of`` turning (N, m) into joint angles) lasting ``duration`` (B,) [s],
    at ``samples`` (S,) of each; NaN where the floor would carry under
    ``balance.CONTACT_FRACTION`` of the weight. With ``pivot`` ((2,) [m], left sole frame)
    also the vertical moment (B, S) [N m] the floor must give about it: the rate of the
    vertical angular momentum about the CoM plus the moment of the CoM's horizontal
    acceleration, ``L'_z + m ((c - p) x a)_z`` (what the feet's friction must hold: the
    turning of a dance)."""
    n, m = q_a.shape
    duration = np.asarray(duration, dtype=float).reshape(n, 1, 1)
    t = samples[None, :, None] * duration + _OFFSETS[None, None, :]  # (B, S, 5)
    blend = 0.5 - 0.5 * np.cos(np.pi * t / duration)
    q = q_a[:, None, None, :] + (q_b - q_a)[:, None, None, :] * blend[..., None]
    poses = link_poses(model, angles_of(q.reshape(-1, m)))
    left = model.fixed_frames[0].name
    r_sole, p_sole = poses[left]
    r_t = np.swapaxes(r_sole, 1, 2)
    links = list(model.inertials)
    masses = np.array([model.inertials[k].mass for k in links])
    # link CoMs and rotations in the sole frame, (N, L, 3) and (N, L, 3, 3)
    rotations = np.stack([r_t @ poses[k][0] for k in links], axis=1)
    centres = np.stack([np.einsum("nij,nj->ni", r_t, poses[k][1] - p_sole) for k in links],
                       axis=1) + np.einsum("nlij,lj->nli", rotations,
                                           np.array([model.inertials[k].com for k in links]))
    shape = (n, len(samples), len(_OFFSETS))
    centres = centres.reshape(*shape, len(links), 3)
    rotations = rotations.reshape(*shape, len(links), 3, 3)
    com = np.einsum("l,...lj->...j", masses, centres) / model.total_mass  # (B, S, 5, 3)
    # velocities at the offsets -h, 0, +h (indices 1..3) from their neighbours
    velocity = (centres[:, :, 2:] - centres[:, :, :-2]) / (2 * _H)  # (B, S, 3, L, 3)
    spin = (rotations[:, :, 2:] - rotations[:, :, :-2]) / (2 * _H) @ np.swapaxes(
        rotations[:, :, 1:-1], -1, -2)  # fmt: skip
    omega = 0.5 * np.stack([spin[..., 2, 1] - spin[..., 1, 2], spin[..., 0, 2] - spin[..., 2, 0],
                            spin[..., 1, 0] - spin[..., 0, 1]], axis=-1)  # fmt: skip
    inertia = np.stack([inertia_matrix(model.inertials[k].inertia) for k in links])
    middle = centres[:, :, 1:-1]
    about = middle - com[:, :, 1:-1, None, :]
    momentum = np.einsum("l,...lj->...j", masses, np.cross(about, velocity))
    local = np.einsum("...lji,...lj->...li", rotations[:, :, 1:-1], omega)
    spun = np.einsum("...lij,...lj->...li", rotations[:, :, 1:-1],
                     np.einsum("lij,...lj->...li", inertia, local))  # fmt: skip
    momentum = momentum + spun.sum(axis=-2)  # (B, S, 3, 3): at -h, 0, +h
    rate = (momentum[:, :, 2] - momentum[:, :, 0]) / (2 * _H)
    acceleration = (com[:, :, 3] - 2 * com[:, :, 2] + com[:, :, 1]) / _H**2
    zmp = multibody_zmp(com[:, :, 2], acceleration, rate, balance.GRAVITY,
                        balance.CONTACT_FRACTION, mass=model.total_mass)  # fmt: skip
    if pivot is None:
        return zmp
    arm = com[:, :, 2, :2] - np.asarray(pivot)
    turning = rate[..., 2] + model.total_mass * (arm[..., 0] * acceleration[..., 1]
                                                 - arm[..., 1] * acceleration[..., 0])
    return zmp, turning


def half_planes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The convex hull of ``points`` (K, 2) as half-planes ``normals @ p <= offsets``
    (outward unit normals (E, 2), offsets (E,)): ``offsets - normals @ p`` is a point's
    distance inside each edge."""
    pts = sorted(map(tuple, np.round(np.asarray(points, dtype=float), 12)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])  # counter-clockwise
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, hull)


def turning_capacity(model: RobotModel, corners: np.ndarray) -> float:
    """[N m] the largest vertical moment the feet's friction can hold about the middle of
    the soles' ``corners`` (K, 2) [m], the weight shared equally among them: ``mu m g / K
    sum |corner - middle|`` (``backends.fairness.FRICTION``)."""
    from dancebench.backends.fairness import FRICTION

    middle = corners.mean(axis=0)
    reach = float(np.linalg.norm(corners - middle, axis=1).sum())
    return FRICTION * model.total_mass * balance.GRAVITY * reach / len(corners)


def support_in_left_sole(model: RobotModel, neutral_poses) -> np.ndarray:
    """Both soles' corners (8, 2) [m] in the left sole frame, the feet where the neutral
    pose has them (``neutral_poses``: its link poses)."""
    left = model.fixed_frames[0].name
    r_sole, p_sole = neutral_poses[left][0][0], neutral_poses[left][1][0]
    out = []
    for foot in model.feet:
        r, p = neutral_poses[foot][0][0], neutral_poses[foot][1][0]
        for corner in model.sole_corners[foot]:
            out.append(r_sole.T @ (p + r @ np.asarray(corner) - p_sole))
    return np.array(out)[:, :2]
