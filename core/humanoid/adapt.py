"""The key-poses adapted to a robot's morphology (paper eqs. 2-5) with its own segment lengths.

Eq. 2 needs the robot's length of every segment of the body model's tree
(:data:`dancebench.keyposes.synthesis.PARENT`); they are measured on the robot's labels
(:func:`dancebench.robots.labels.robot_points`) in its neutral pose, as NAO's are in its zero
pose (:func:`dancebench.keyposes.adapt.nao_segment_lengths`): the zero pose of OP3 holds its
arms out sideways and of G1 its knees straight, and a segment's length between two label
frames moves slightly with the joints between them. No robot has the middle spine joint
(Fig. 2): its CHIP->CSH is split in the dancer's proportion, as NAO's is.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.keyposes.adapt import NAO_PARENT, adapt_to_nao
from dancebench.keyposes.synthesis import PARENT, KeyPoses
from dancebench.robots.labels import robot_points
from dancebench.robots.model import RobotModel


def segment_lengths(model: RobotModel, human_lengths: Mapping[str, float]) -> dict[str, float]:
    """The robot's length [m] of every segment of ``PARENT``, in its neutral pose;
    CHIP->MSP and MSP->CSH split its CHIP->CSH in the proportion of ``human_lengths``."""
    neutral = {k: v[0] for k, v in robot_points(model, model.neutral).items()}
    out = {child: float(np.linalg.norm(neutral[child] - neutral[parent]))
           for child, parent in NAO_PARENT.items()}  # fmt: skip
    spine = out.pop("CSH")
    lower, upper = human_lengths["MSP"], human_lengths["CSH"]
    out["MSP"] = spine * lower / (lower + upper)
    out["CSH"] = spine * upper / (lower + upper)
    return {k: out[k] for k in PARENT}


def adapt_to_robot(model: RobotModel, tga, human_lengths: Mapping[str, float],
                   seed: int = 0) -> KeyPoses:  # fmt: skip
    """Key-poses of every metrical class adapted to ``model`` (eqs. 1-5, as
    :func:`dancebench.keyposes.adapt.adapt_to_nao` with the robot's :func:`segment_lengths`)."""
    return adapt_to_nao(tga, human_lengths, seed,
                        robot_lengths=segment_lengths(model, human_lengths))  # fmt: skip
