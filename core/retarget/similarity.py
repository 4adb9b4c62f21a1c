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

from dancebench.common.errors import RetargetError
from dancebench.keyposes.adapt import adapt_to_nao
from dancebench.keyposes.synthesis import DEFAULT_ATTEMPTS, synthesise
from dancebench.retarget.analytic import nao_angles
from dancebench.retarget.limits import clamp_to_limits
from dancebench.robots.nao.labels import robot_points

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


# --- Table 1 (sec. 4.2) ---------------------------------------------------------------------

#: The three comparisons of sec. 4.2, by their JSON names: the adapted key-pose against NAO
#: in the angles extracted from it, in the neutral pose, and in the angles extracted from the
#: key-pose synthesised without adaptation.
COMPARISONS = ("adapted", "neutral", "non_adapted")
#: The comparison beyond the paper: NAO in the similarity-optimised angles
#: (dancebench.refine.optimise).
OPTIMISED = "optimised"


def keypose_table(
    tga,
    human_lengths,
    seed: int = 0,
    *,
    attempts: int | None = None,
    optimised: Mapping[str, np.ndarray] | None = None,
) -> list[dict]:
    """The paper's Table 1 as plain data: one row per key-pose, eq. 16 in mm.

    Both key-pose sets come from the same seed, so each joint draws the same random numbers
    in both (:func:`dancebench.keyposes.synthesis.label_rng`) and the comparison isolates the
    adaptation. The robot's poses are NAO's forward kinematics in the extracted angles after
    clamping to the joint limits, since that is what the robot can show.

    Args:
        tga: The dancer's :class:`dancebench.keyposes.tga.TGA`.
        human_lengths: The dancer's segment lengths [m]
            (:func:`dancebench.keyposes.synthesis.segment_lengths`).
        seed: Seed of the key-pose synthesis.
        attempts: Directions drawn per joint (default
            :data:`dancebench.keyposes.synthesis.DEFAULT_ATTEMPTS`).
        optimised: NAO joint -> (n_classes,) [rad], the optimised retargeting of the same
            adapted key-poses (:func:`dancebench.refine.optimise.optimise_keyposes`); if given,
            each row also has :data:`OPTIMISED`, scored as the others.

    Returns:
        ``[{"pose": 1, "adapted": {"arms": mm, "legs": mm, "total": mm}, "neutral": {...},
        "non_adapted": {...}[, "optimised": {...}]}, ...]`` in metrical-class order; values
        are Python floats.
    """
    attempts = DEFAULT_ATTEMPTS if attempts is None else attempts
    adapted = adapt_to_nao(tga, human_lengths, seed, attempts=attempts).points
    normal = synthesise(tga, human_lengths, seed, attempts=attempts).points
    n = tga.n_classes
    robots = {
        "adapted": robot_points(clamp_to_limits(nao_angles(adapted))),
        "neutral": {k: np.repeat(v, n, axis=0) for k, v in robot_points({}).items()},
        "non_adapted": robot_points(clamp_to_limits(nao_angles(normal))),
    }
    names: tuple[str, ...] = COMPARISONS
    if optimised is not None:
        robots[OPTIMISED] = robot_points(optimised)
        names = (*COMPARISONS, OPTIMISED)
    scores = {name: similarity(adapted, robot) for name, robot in robots.items()}
    return [
        {"pose": i + 1} | {name: {g: float(scores[name][g][i]) for g in GROUPS} for name in names}
        for i in range(n)
    ]


__all__ = [
    "ARM_LABELS", "COMPARISONS", "GROUPS", "LEG_LABELS", "OPTIMISED", "TOTAL_LABELS",
    "keypose_table",
    "normalised_similarity", "pairwise_distances", "pose_difference", "similarity",
]  # fmt: skip
