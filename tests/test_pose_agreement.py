"""Kinematic agreement of the pose measures: a normalised similarity is judged by eq. 16
where its denominator vanishes (a group that barely leaves the neutral pose), and only there."""

from __future__ import annotations

import numpy as np

from dancebench.measures.agreement import KINEMATIC_TOLERANCES, compare
from dancebench.measures.recording import pose_measures
from dancebench.report.agreement_words import kinematic_sentences
from dancebench.robots.registry import robot

G1 = robot("g1")
RNG = np.random.default_rng(7)


def standing_dance(frames: int = 40) -> np.ndarray:
    """G1's neutral pose with arms that dance (0.3 rad) and legs that barely move (1e-5 rad)."""
    names = G1.joint_names
    q = np.tile([G1.neutral.get(n, 0.0) for n in names], (frames, 1))
    legs = np.array([n in G1.leg_joints for n in names])
    phase = 1.5 + np.sin(np.linspace(0, 2 * np.pi, frames))[:, None]  # never at neutral
    q[:, ~legs] += 0.3 * phase
    q[:, legs] += 1e-5 * phase
    return q


def engines(off_by: float) -> dict:
    """Two exact engines and one whose every angle is off by up to ``off_by`` [rad]."""
    q = standing_dance()
    exact = {"pose": pose_measures(q, q, model=G1)}
    near = q + off_by * RNG.uniform(-1, 1, q.shape)
    return {"mujoco": exact, "dart": exact, "pybullet": {"pose": pose_measures(q, near, model=G1)}}


def test_a_leg_that_barely_leaves_neutral_is_judged_by_eq16():
    measured = engines(1e-7)
    legs = measured["pybullet"]["pose"]
    # the premise: eq. 16 is within the pose tolerance, its normalised form is not
    assert legs["eq16_max_mm"]["legs"] <= KINEMATIC_TOLERANCES["_mm"]
    assert 1.0 - legs["normalised_mean"]["legs"] > 10 * KINEMATIC_TOLERANCES["normalised_mean"]
    result = compare(measured, "kinematic")
    assert result["agree"] is True, result["disagreements"]
    entry = result["measures"]["pose.normalised_mean.legs"]
    assert entry["agree"] and entry["judged_by"] == "pose.eq16_max_mm.legs"
    # the arms, well away from neutral, are judged by their own tolerance
    assert "judged_by" not in result["measures"]["pose.normalised_mean.arms"]


def test_an_engine_off_by_more_than_the_pose_tolerance_still_disagrees():
    measured = engines(1e-4)
    assert measured["pybullet"]["pose"]["eq16_max_mm"]["legs"] > KINEMATIC_TOLERANCES["_mm"]
    result = compare(measured, "kinematic")
    assert result["agree"] is False
    assert any(s.startswith("pose.normalised_mean.legs") for s in result["disagreements"])
    assert "judged_by" not in result["measures"]["pose.normalised_mean.legs"]


def test_the_rule_needs_every_engine_s_eq16():
    measured = engines(1e-7)
    del measured["pybullet"]["pose"]["eq16_max_mm"]
    assert compare(measured, "kinematic")["agree"] is False


def test_the_report_says_which_normalised_measure_eq16_judged():
    words = kinematic_sentences(compare(engines(1e-7), "kinematic"))
    assert len(words) == 1 and "agree on all" in words[0]
    assert words[0].count("barely leaves the neutral pose") == 1
