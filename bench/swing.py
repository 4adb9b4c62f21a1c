"""A reproducible dance-like test trajectory for benchmarks: arms swinging over a squat."""

from __future__ import annotations

import numpy as np

from dancebench.robots.nao import JOINT_NAMES

RATE_HZ = 100.0


def swing(duration_s: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(times (T,) [s], q (T, 26) [rad]): arms swinging at 1 Hz over a slow, shallow squat
    (0.5 Hz) that every engine keeps standing through."""
    times = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    column = JOINT_NAMES.index
    phase = 2 * np.pi * times
    q[:, column("LShoulderPitch")] = 1.4 + 0.5 * np.sin(phase)
    q[:, column("RShoulderPitch")] = 1.4 - 0.5 * np.sin(phase)
    q[:, column("LElbowRoll")] = -0.5
    q[:, column("RElbowRoll")] = 0.5
    bounce = 0.1 * (1 - np.cos(phase / 2))
    for side in "LR":
        q[:, column(f"{side}HipPitch")] = -bounce
        q[:, column(f"{side}KneePitch")] = 2 * bounce
        q[:, column(f"{side}AnklePitch")] = -bounce
    return times, q
