"""The CoM and ZMP of the whole sine-blended trajectory, per transition, in closed form along
the joint-space segment (no time grid needed, whatever the tempo): the cart-table ZMP with its
derivatives, and the whole body's offset from it (:func:`segment_zmp_offset`).

Between key-poses ``a`` and ``b`` ``T`` apart the trajectory of
:mod:`dancebench.retarget.trajectory` plays ``q(t) = q_a + (q_b - q_a) w(s)``,
``w(s) = (1 - cos(pi s)) / 2``, ``s = t / T``: every joint runs along the same straight segment
and only the pace changes. So the CoM over the left sole is a function ``C(w)`` of the segment
coordinate alone, and by the chain rule

    c''(t) = (C''(w) w'(s)^2 + C'(w) w''(s)) / T^2,
    w' = (pi/2) sin(pi s),  w'' = (pi^2/2) cos(pi s)

``C`` is evaluated by NAO's FK on a uniform ``w`` grid (:data:`SAMPLES` intervals) and
differentiated there; the cart-table ZMP (Kajita) is ``p = C_xy - C_z / g c''_xy`` (the sole
is the floor: both soles planted, torso upright, so the torso frame's axes are the world's).
At ``w = 0`` this is the key-pose formula ``d + kappa (d - d_prev)`` of
:mod:`dancebench.refine.balance`; here every point of the transition counts.

A transition that occurs with several spacings (a beat grid that is not regular) is checked at
its shortest and longest: ``p`` moves on a straight line as ``1 / T^2`` grows, so a convex
support polygon that holds both ends holds every spacing between.

Positions in metres, torso frame (z-up), from the left sole; times in seconds.
"""

from __future__ import annotations

import numpy as np

from dancebench.common.balance import GRAVITY
from dancebench.common.rotations import cross
from dancebench.refine.variables import VARIABLES, angles_of
from dancebench.robots.nao import MIMIC, joint, joints_above
from dancebench.robots.nao.description import FIXED_FRAMES, INERTIALS
from dancebench.robots.nao.kinematics import link_poses
from dancebench.robots.nao.momentum import com_and_angular_momentum, multibody_zmp

SAMPLES = 16  #: intervals of the w grid per transition (17 points, ends included)


def blend_grid(samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Uniform ``w`` (samples + 1,) on [0, 1] and the blend's ``w'(s)``, ``w''(s)`` there."""
    w = np.linspace(0.0, 1.0, samples + 1)
    s = np.arccos(np.clip(1.0 - 2.0 * w, -1.0, 1.0)) / np.pi
    return w, 0.5 * np.pi * np.sin(np.pi * s), 0.5 * np.pi**2 * np.cos(np.pi * s)


_SOLE = next(f for f in FIXED_FRAMES if f.name == "LSole")
_MASS = sum(i.mass for i in INERTIALS.values())
# (variable, joint) pairs through which a variable moves each link (the hip variable drives
# both hip yaw-pitch joints)
_MOVED_BY = {
    link: [(VARIABLES.index(MIMIC.get(j, j)), j) for j in joints_above(link)
           if MIMIC.get(j, j) in VARIABLES]
    for link in {*INERTIALS, _SOLE.parent}
}  # fmt: skip


def com_from_left_sole(x: np.ndarray, *, jacobian: bool = False):
    """CoM (poses, 3) [m] from the left sole's origin, in torso axes, for variables ``x``
    (poses, 19) of :data:`dancebench.refine.variables.VARIABLES`; with ``jacobian``, also its
    derivative (poses, 3, 19) [m/rad] (``axis x (point - joint origin)`` per joint above)."""
    x = np.atleast_2d(x)
    poses = link_poses(angles_of(x))
    rotation, position = poses[_SOLE.parent]
    sole = position + rotation @ np.asarray(_SOLE.origin)
    points = {link: poses[link][1] + poses[link][0] @ np.asarray(i.com)
              for link, i in INERTIALS.items()}  # fmt: skip
    com = sum(INERTIALS[link].mass * p for link, p in points.items()) / _MASS
    if not jacobian:
        return com - sole
    axes = {}
    jac = np.zeros((len(x), 3, len(VARIABLES)))

    def add(link, point, scale):
        for column, name in _MOVED_BY[link]:
            if name not in axes:
                j = joint(name)
                r, origin = poses[j.child]
                axes[name] = (r @ (np.asarray(j.axis) / np.linalg.norm(j.axis)), origin)
            axis, origin = axes[name]
            jac[:, :, column] += scale * cross(axis, point - origin)

    for link, point in points.items():
        add(link, point, INERTIALS[link].mass / _MASS)
    add(_SOLE.parent, sole, -1.0)
    return com - sole, jac


def segment_com(x_a: np.ndarray, x_b: np.ndarray, samples: int = SAMPLES, *,
                jacobian: bool = False):
    """``C(w)`` (n, samples + 1, 3) [m] along each segment ``x_a[k] -> x_b[k]`` (n, 19); with
    ``jacobian`` also ``dC/dx`` at each point (n, samples + 1, 3, 19) [m/rad] (times ``1 - w``
    for ``x_a``, ``w`` for ``x_b``)."""
    w = np.linspace(0.0, 1.0, samples + 1)
    x = x_a[:, None, :] + (x_b - x_a)[:, None, :] * w[None, :, None]
    shape = (len(x_a), samples + 1)
    out = com_from_left_sole(x.reshape(-1, x_a.shape[1]), jacobian=jacobian)
    if not jacobian:
        return out.reshape(*shape, 3)
    return out[0].reshape(*shape, 3), out[1].reshape(*shape, 3, x_a.shape[1])


def segment_zmp(com: np.ndarray, spacing_s: np.ndarray) -> np.ndarray:
    """Cart-table ZMP (n, spacings, samples + 1, 2) [m] of segments ``C(w)`` (n, samples + 1,
    3) played in ``spacing_s`` (n, spacings) [s] (module docstring)."""
    samples = com.shape[1] - 1
    _, w1, w2 = blend_grid(samples)
    dw = 1.0 / samples
    d1 = np.gradient(com, dw, axis=1, edge_order=2)
    d2 = np.gradient(d1, dw, axis=1, edge_order=2)
    shape = (d2 * (w1**2)[None, :, None] + d1 * w2[None, :, None])[:, None, :, :2]
    acc = shape / (np.asarray(spacing_s, dtype=float) ** 2)[:, :, None, None]
    height = com[:, None, :, 2:3]
    return com[:, None, :, :2] - height / GRAVITY * acc


def segment_zmp_derivative(com: np.ndarray, d_com: np.ndarray, spacing_s: np.ndarray):
    """Derivative (n, spacings, samples + 1, 2, m) of :func:`segment_zmp` given the
    derivative ``d_com`` (n, samples + 1, 3, m) of ``com`` with respect to m variables (the
    ZMP is linear in the xy path and bilinear with its height)."""
    samples = com.shape[1] - 1
    _, w1, w2 = blend_grid(samples)
    dw = 1.0 / samples
    t2 = (np.asarray(spacing_s, dtype=float) ** 2)[:, :, None, None]

    def shape_of(c):  # C'' w'^2 + C' w'' along axis 1 of c (n, samples + 1, ...)
        d1 = np.gradient(c, dw, axis=1, edge_order=2)
        d2 = np.gradient(d1, dw, axis=1, edge_order=2)
        extra = (1,) * (c.ndim - 2)
        return d2 * (w1**2).reshape(-1, *extra) + d1 * w2.reshape(-1, *extra)

    acc = shape_of(com[..., :2])[:, None] / t2  # (n, sp, k, 2)
    d_acc = shape_of(d_com[:, :, :2])[:, None] / t2[..., None]  # (n, sp, k, 2, m)
    height = com[:, None, :, 2, None, None]
    d_height = d_com[:, None, :, 2, None, :]
    return d_com[:, None, :, :2] - (d_height * acc[..., None] + height * d_acc) / GRAVITY


def segment_vertical_acceleration(com, d_com, spacing_s):
    """The CoM's vertical acceleration (n, spacings, samples + 1) [m/s^2] along segments
    ``C(w)`` played in ``spacing_s`` (n, spacings), and its derivative (..., m) given
    ``d_com`` (n, samples + 1, 3, m)."""
    samples = com.shape[1] - 1
    _, w1, w2 = blend_grid(samples)
    dw = 1.0 / samples
    t2 = (np.asarray(spacing_s, dtype=float) ** 2)[:, :, None]

    def shape_of(c):
        d1 = np.gradient(c, dw, axis=1, edge_order=2)
        d2 = np.gradient(d1, dw, axis=1, edge_order=2)
        extra = (1,) * (c.ndim - 2)
        return d2 * (w1**2).reshape(-1, *extra) + d1 * w2.reshape(-1, *extra)

    return (shape_of(com[..., 2])[:, None] / t2,
            shape_of(d_com[:, :, 2])[:, None] / t2[..., None])  # fmt: skip


def segment_zmp_offset(x_a: np.ndarray, x_b: np.ndarray, spacing_s: np.ndarray,
                       samples: int = SAMPLES) -> np.ndarray:
    """How far (n, spacings, samples + 1, 2) [m] the whole body's ZMP
    (:func:`dancebench.robots.nao.momentum.multibody_zmp`: vertical acceleration and angular
    momentum included) lies from :func:`segment_zmp` along each segment ``x_a -> x_b``
    (n, 19) played in ``spacing_s`` (n, spacings) [s].

    Along the segment the momentum is ``L(t) = B(w) w'(s) / T`` with ``B`` the momentum per
    unit of ``w``, so ``L' = (B_w w'^2 + B w'') / T^2``, as the CoM's acceleration."""
    w, w1, w2 = blend_grid(samples)
    spacing = np.asarray(spacing_s, dtype=float)
    out = np.zeros((len(x_a), spacing.shape[1], samples + 1, 2))
    for k in range(len(x_a)):
        x = x_a[k] + (x_b[k] - x_a[k]) * w[:, None]
        angles = angles_of(x)
        poses = link_poses(angles)
        rotation, position = poses[_SOLE.parent]
        sole = position + rotation @ np.asarray(_SOLE.origin)
        com, per_w = com_and_angular_momentum(w, angles, sole)
        d1 = np.gradient(com, w, axis=0, edge_order=2)
        d2 = np.gradient(d1, w, axis=0, edge_order=2)
        b1 = np.gradient(per_w, w, axis=0, edge_order=2)
        shape_c = d2 * (w1**2)[:, None] + d1 * w2[:, None]
        shape_l = b1 * (w1**2)[:, None] + per_w * w2[:, None]
        for j, t in enumerate(spacing[k]):
            acceleration, rate = shape_c / t**2, shape_l / t**2
            whole = multibody_zmp(com, acceleration, rate, GRAVITY)
            cart = com[:, :2] - com[:, 2:3] / GRAVITY * acceleration[:, :2]
            # no ZMP where the floor would pull (g + a_z <= 0): no offset there either; the
            # solve's vertical-acceleration bound (0.15 g) keeps the dance far from it
            out[k, j] = np.nan_to_num(whole - cart, nan=0.0)
    return out


__all__ = ["SAMPLES", "blend_grid", "com_from_left_sole", "segment_com", "segment_zmp",
           "segment_zmp_derivative", "segment_zmp_offset", "segment_vertical_acceleration"]
