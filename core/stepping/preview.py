"""ZMP preview control (Kajita et al., ICRA 2003): the centre of mass that makes a given ZMP.

The cart-table model of a robot whose CoM stays at height ``z_c`` over the floor: with the
CoM's horizontal position ``x`` and its jerk ``u`` as the input, per axis,

    x_{k+1} = A x_k + B u_k,   x = (c, c', c''),   p_k = C x_k = c - (z_c / g) c''

sampled every ``dt``. The servo with preview (Katayama et al. 1985, the form of Kajita 2003,
eqs. 14-16) minimises ``sum Q e_k^2 + R du_k^2`` over an infinite horizon, ``e = p - p_ref``,
with the reference known :data:`PREVIEW_S` ahead:

    u_k = -G_I sum_{i<=k} e_i - G_x x_k - sum_{j=1..N} G_p(j) p_ref(k + j)

from the discrete Riccati equation of the error-and-increment system (scipy's
``solve_discrete_are``). The gains depend only on ``dt``, ``z_c``, Q, R and N; the reference
is padded with its last value beyond its end (the robot comes to rest over the last foot).

Why this and not placo: placo (MIT) has a walk pattern generator and a whole-body QP, but it
pins pin == 3.8 and numpy < 2.4, which the default install (mujoco, dartpy, numpy 2.4) cannot
share; the in-house controller is 60 lines of numpy/scipy and a discrete Riccati solve.

Positions in metres, times in seconds, z-up; both horizontal axes are independent.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from dancebench.common.balance import GRAVITY

PREVIEW_S = 1.6  #: [s] how far ahead the controller reads the reference (Kajita: 1.6 s)
Q_ERROR = 1.0  #: weight of the ZMP error
R_INPUT = 1e-6  #: weight of the jerk increment (Kajita: R/Q = 1e-6)


@dataclass(frozen=True)
class PreviewGains:
    """The servo's gains for one sampling time and CoM height (see the module docstring)."""

    dt: float  #: [s]
    com_height: float  #: [m] z_c
    a: np.ndarray  #: (3, 3)
    b: np.ndarray  #: (3,)
    c: np.ndarray  #: (3,)
    g_i: float
    g_x: np.ndarray  #: (3,)
    g_p: np.ndarray  #: (N,), G_p(1..N)


@lru_cache(maxsize=16)
def preview_gains(dt: float, com_height: float, preview_s: float = PREVIEW_S,
                  q_error: float = Q_ERROR, r_input: float = R_INPUT) -> PreviewGains:  # fmt: skip
    """The gains of :func:`track` (cached: they depend on the arguments alone)."""
    from scipy.linalg import solve_discrete_are

    if not (dt > 0 and com_height > 0 and preview_s >= dt):
        raise ValueError(f"bad preview parameters dt={dt}, z_c={com_height}, N={preview_s}")
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    c = np.array([1.0, 0.0, -com_height / GRAVITY])
    # the error-and-increment system: state (e_k, dx_k), input du_k (Kajita 2003, eq. 14)
    a_t = np.zeros((4, 4))
    a_t[0, 0], a_t[0, 1:], a_t[1:, 1:] = 1.0, c @ a, a
    b_t = np.concatenate([[c @ b], b])[:, None]
    q_t = np.zeros((4, 4))
    q_t[0, 0] = q_error
    p = solve_discrete_are(a_t, b_t, q_t, np.array([[r_input]]))
    gain = 1.0 / (r_input + (b_t.T @ p @ b_t).item())
    i_t = np.array([1.0, 0.0, 0.0, 0.0])
    f_t = np.vstack([c @ a, a])
    g_i = gain * (b_t.T @ p @ i_t).item()
    g_x = gain * (b_t.T @ p @ f_t).ravel()
    a_c = a_t - gain * b_t @ (b_t.T @ p @ a_t)
    steps = int(round(preview_s / dt))
    g_p = np.empty(steps)
    g_p[0] = -g_i
    x = -a_c.T @ p @ i_t
    for j in range(1, steps):
        g_p[j] = gain * (b_t.T @ x).item()
        x = a_c.T @ x
    return PreviewGains(dt, com_height, a, b, c, g_i, g_x, g_p)


@dataclass(frozen=True)
class CoMTrajectory:
    """The CoM preview control makes, and the cart-table ZMP it has (all (T, 2))."""

    position: np.ndarray  #: [m]
    velocity: np.ndarray  #: [m/s]
    acceleration: np.ndarray  #: [m/s^2]
    zmp: np.ndarray  #: [m] ``c - (z_c / g) c''``


def track(reference: np.ndarray, dt: float, com_height: float,
          start: np.ndarray | None = None,
          preview_s: float = PREVIEW_S) -> CoMTrajectory:  # fmt: skip
    """The CoM (T, 2) whose cart-table ZMP follows ``reference`` (T, 2) [m], sampled every
    ``dt`` [s], for a CoM ``com_height`` [m] over the floor, starting at rest at ``start``
    (2,) [m] (default: the reference's first point).

    Both axes at once; the preview sum of every sample is one correlation of the padded
    reference with the preview gains, so the loop left is the 3-state recursion.
    """
    reference = np.asarray(reference, dtype=float)
    if reference.ndim != 2 or reference.shape[1] != 2 or len(reference) == 0:
        raise ValueError(f"reference must be (T, 2), got {reference.shape}")
    if not np.isfinite(reference).all():
        raise ValueError("the ZMP reference must be finite")
    gains = preview_gains(float(dt), float(com_height), float(preview_s))
    n, steps = len(reference), len(gains.g_p)
    padded = np.vstack([reference, np.repeat(reference[-1:], steps, axis=0)])
    # feed[k] = sum_{j=1..N} G_p(j) p_ref(k + j)
    windows = np.lib.stride_tricks.sliding_window_view(padded[1:], steps, axis=0)[:n]
    feed = np.einsum("knj,j->kn", windows, gains.g_p)
    x = np.zeros((3, 2))
    x[0] = reference[0] if start is None else np.asarray(start, dtype=float)
    integral = np.zeros(2)
    out = np.empty((n, 3, 2))
    a, b, c, g_x = gains.a, gains.b, gains.c, gains.g_x
    for k in range(n):
        out[k] = x
        integral += c @ x - reference[k]
        u = -gains.g_i * integral - g_x @ x - feed[k]
        x = a @ x + np.outer(b, u)
    zmp = out[:, 0] - (com_height / GRAVITY) * out[:, 2]
    return CoMTrajectory(out[:, 0], out[:, 1], out[:, 2], zmp)


__all__ = ["PREVIEW_S", "CoMTrajectory", "PreviewGains", "preview_gains", "track"]
