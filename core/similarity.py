"""Pose similarity of the paper's eq. 16, and a normalised form of it.

Eq. 16 compares two poses by their internal distances: for every pair of labels (i, j) it
takes the distance in each pose and sums the absolute differences,
``s = sum_{i<j} | |p_i - p_j| - |r_i - r_j| |``. Only distances enter, so the two poses may be
in different frames (a key-pose in the dancer's body frame, the robot in its torso frame).
The printed sum runs over ``i >= j``; the ``i = j`` terms are 0, so this is the same number.

Groups (the paper's columns "Arms", "Legs", "Total"):

- arms: the pairs among the six arm labels of both arms (15 pairs);
- legs: the pairs among the eight leg labels of both legs (28 pairs);
- total: the pairs among all labels both poses have except MSP, which NAO lacks (17 labels,
  136 pairs). It includes the pairs across groups, which is why the paper's totals exceed
  arms + legs.

:func:`normalised_similarity` supplies the zero the paper notes eq. 16 lacks (sec. 4.3).
Positions are metres; eq. 16 values are returned in millimetres, as the paper's Table 1.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from core.errors import RetargetError

ARM_LABELS = ("LSH", "LELB", "LHND", "RSH", "RELB", "RHND")
LEG_LABELS = ("LHIP", "LKNEE", "LANK", "LFOOT", "RHIP", "RKNEE", "RANK", "RFOOT")
TOTAL_LABELS = (
    "HEAD", "CSH", "LSH", "RSH", "LELB", "RELB", "LHND", "RHND",
    "CHIP", "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK", "RANK", "LFOOT", "RFOOT",
)  # fmt: skip
GROUPS: dict[str, tuple[str, ...]] = {"arms": ARM_LABELS, "legs": LEG_LABELS, "total": TOTAL_LABELS}


def pairwise_distances(points: Mapping[str, np.ndarray], labels: Sequence[str]) -> np.ndarray:
    """Distances [m] between every pair ``i < j`` of ``labels``, per frame.

    Args:
        points: Label -> positions [m], each shape (frames, 3) (or (3,) for one pose).
        labels: Which labels, in order; pairs are in ``numpy.triu_indices`` order.

    Returns:
        Shape (frames, n * (n - 1) / 2).

    Raises:
        RetargetError: a label is missing.
    """
    missing = [label for label in labels if label not in points]
    if missing:
        raise RetargetError(f"pose lacks label(s) {', '.join(missing)} needed for eq. 16")
    stacked = np.stack([np.atleast_2d(np.asarray(points[k], dtype=float)) for k in labels], axis=1)
    i, j = np.triu_indices(len(labels), k=1)
    return np.linalg.norm(stacked[:, i] - stacked[:, j], axis=2)


def pose_difference(
    pose: Mapping[str, np.ndarray], robot: Mapping[str, np.ndarray], labels: Sequence[str]
) -> np.ndarray:
    """Eq. 16 over ``labels`` [mm], per frame: shape (frames,). 0 for equal internal distances."""
    difference = pairwise_distances(pose, labels) - pairwise_distances(robot, labels)
    return 1e3 * np.abs(difference).sum(axis=1)


def similarity(
    pose: Mapping[str, np.ndarray], robot: Mapping[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """Eq. 16 for each of :data:`GROUPS` [mm]: ``{"arms", "legs", "total"} -> (frames,)``.

    Lower is more similar; 0 means every internal distance agrees.
    """
    return {group: pose_difference(pose, robot, labels) for group, labels in GROUPS.items()}


def normalised_similarity(
    pose: Mapping[str, np.ndarray],
    robot: Mapping[str, np.ndarray],
    neutral: Mapping[str, np.ndarray],
) -> dict[str, np.ndarray]:
    """``1 - s(pose, robot) / s(pose, neutral)`` per group, per frame.

    1 is identical internal distances, 0 is no better than the robot's neutral pose (all
    joints 0), negative is worse than doing nothing. Where the neutral pose itself matches
    (``s(pose, neutral) = 0``) the value is 1 if the robot matches too, else ``-inf``.
    """
    ours, baseline = similarity(pose, robot), similarity(pose, neutral)
    out = {}
    for group in GROUPS:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = ours[group] / baseline[group]
        ratio = np.where(baseline[group] > 0, ratio, np.where(ours[group] > 0, np.inf, 0.0))
        out[group] = 1.0 - ratio
    return out


__all__ = [
    "ARM_LABELS", "GROUPS", "LEG_LABELS", "TOTAL_LABELS",
    "normalised_similarity", "pairwise_distances", "pose_difference", "similarity",
]  # fmt: skip
