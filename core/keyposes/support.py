"""The human's support on the meter: a part of the TGA representation beside the spheres.

Per metrical class, from :class:`dancebench.mocap.support.HumanSupport`:

- ``support``: the class's support state (:func:`dancebench.mocap.support.class_support`, over
  the frames TGA samples the class at);
- ``steps``: the mean step of each foot that lands at the class (a step lands at the class of
  the metrical point nearest its touchdown), :class:`ClassStep`: ``(dx, dy, dtheta)`` [m, m,
  rad] relative to the other foot and the swing's height [m], in the human's metres, and how
  many steps it is the mean of;
- the dancer's leg length and hip width [m], which scale those steps to a robot.

Metres, radians; times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dancebench.meter.beats import grid_points
from dancebench.mocap.support import HumanSupport, class_support, wrap


@dataclass(frozen=True)
class ClassStep:
    """The mean of the steps of one foot landing at one class (human metres, radians)."""

    dx_m: float
    dy_m: float
    dtheta_rad: float
    height_m: float
    count: int
    #: where the foot lands in the pelvis' frame over the floor (x, y [m], yaw [rad])
    pelvis_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MetricalSupport:
    """Support per metrical class (module docstring).

    Attributes:
        support: Support code per class (n_classes,) (:mod:`dancebench.mocap.support`).
        steps: ``{(foot, class): ClassStep}``.
        leg_length_m: Hip to ankle [m] (median over the clip).
        hip_width_m: Hip to hip [m] (median).
        human: The per-frame support it was made from.
    """

    support: np.ndarray
    steps: dict = field(default_factory=dict)
    leg_length_m: float = 0.0
    hip_width_m: float = 0.0
    human: HumanSupport | None = None

    def step(self, foot: str, metrical_class: int) -> ClassStep | None:
        """The mean step of ``foot`` landing at ``metrical_class``, else at the nearest class
        (cyclically) where it lands (the one of more steps on a tie); None if it never
        lands."""
        n = len(self.support)
        for distance in range(n // 2 + 1):
            found = [self.steps[key] for key in {(foot, (metrical_class + d) % n)
                                                 for d in (distance, -distance)}
                     if key in self.steps]  # fmt: skip
            if found:
                return max(found, key=lambda s: (s.count, -s.dx_m))
        return None


def _circular_mean(angles) -> float:
    return float(wrap(np.arctan2(np.mean(np.sin(angles)), np.mean(np.cos(angles)))))


def _mean(steps) -> ClassStep:
    return ClassStep(float(np.mean([s.dx_m for s in steps])),
                     float(np.mean([s.dy_m for s in steps])),
                     _circular_mean([s.dtheta_rad for s in steps]),
                     float(np.mean([s.height_m for s in steps])), len(steps),
                     (float(np.mean([s.pelvis_x_m for s in steps])),
                      float(np.mean([s.pelvis_y_m for s in steps])),
                      _circular_mean([s.pelvis_yaw_rad for s in steps])))  # fmt: skip


def metrical_support(human: HumanSupport, points: dict, meter, class_index: np.ndarray,
                     n_classes: int, resolution: str = "quarter") -> MetricalSupport:  # fmt: skip
    """The :class:`MetricalSupport` of a clip.

    Args:
        human: The clip's support (:func:`dancebench.mocap.support.human_support`).
        points: Its body-model labels in the world [m] (for the leg length and hip width).
        meter: The beat grid; ``class_index`` (frames,): the class TGA samples each frame at
            (-1 for none); ``n_classes``: classes per bar.
    """
    support = class_support(human.state, class_index, n_classes, human.height)
    grid, classes, _ = grid_points(meter, resolution)
    sums: dict = {}
    for step in human.steps:
        if not (grid[0] - 1e-9 <= step.land_s <= grid[-1] + 1e-9) or len(grid) == 0:
            continue
        c = int(classes[int(np.argmin(np.abs(grid - step.land_s)))])
        sums.setdefault((step.foot, c), []).append(step)
    steps = {key: _mean(found) for key, found in sorted(sums.items())}
    legs = [np.linalg.norm(points[f"{s}HIP"] - points[f"{s}KNEE"], axis=1)
            + np.linalg.norm(points[f"{s}KNEE"] - points[f"{s}ANK"], axis=1) for s in "LR"]
    hips = np.linalg.norm(points["LHIP"] - points["RHIP"], axis=1)
    return MetricalSupport(support, steps, float(np.median(np.concatenate(legs))),
                           float(np.median(hips)), human)  # fmt: skip


__all__ = ["ClassStep", "MetricalSupport", "metrical_support"]
