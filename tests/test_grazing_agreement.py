"""Kinematic agreement with grazing self-contacts (issue 27): engines that differ only by
contacts a fraction of a millimetre deep agree within tolerance, and the pair and its depth
are named; a deeper contact that only one engine sees is still a disagreement."""

from __future__ import annotations

from dancebench.measures.agreement import GRAZING_MM, compare
from dancebench.report.agreement_words import kinematic_sentences


def block(pairs: dict, depths: dict) -> dict:
    frames = sum(pairs.values())
    return {"pose": {"eq16_mean_mm": {"arms": 1.0, "legs": 2.0, "total": 3.0}},
            "self_collisions": {"frames": frames, "fraction": frames / 100,
                                "first_s": 0.5 if frames else None, "pairs": pairs,
                                "pair_depth_mm": depths,
                                "max_depth_mm": max(depths.values(), default=0.0)}}  # fmt: skip


def test_a_grazing_contact_one_engine_sees_is_agreement_named():
    result = compare({"mujoco": block({"LThigh|RThigh": 3}, {"LThigh|RThigh": 0.24}),
                      "pybullet": block({}, {}), "dart": block({}, {})}, "kinematic")  # fmt: skip
    assert result["agree"] is True, result["disagreements"]
    assert result["grazing"] == [{"pair": "LThigh|RThigh", "depth_mm": 0.24,
                                  "frames": {"dart": 0, "mujoco": 3, "pybullet": 0}}]  # fmt: skip
    assert not result["disagreements"]
    words = kinematic_sentences(result)[0]
    assert "`LThigh|RThigh` grazes (0.24 mm deep" in words and "mujoco 3" in words


def test_a_deeper_contact_one_engine_sees_is_a_disagreement():
    deep = GRAZING_MM + 0.5
    result = compare({"mujoco": block({"LThigh|RThigh": 3}, {"LThigh|RThigh": deep}),
                      "pybullet": block({}, {})}, "kinematic")  # fmt: skip
    assert result["agree"] is False and "grazing" not in result
    assert any("self_collisions.frames" in s for s in result["disagreements"])
    # and the depths per pair are never themselves compared (they back the rule above)
    assert not any("pair_depth_mm" in k for k in result["measures"])


def test_the_same_contacts_agree_whatever_their_depth():
    same = {"LForeArm|torso": 5}
    result = compare({"mujoco": block(same, {"LForeArm|torso": 12.0}),
                      "dart": block(same, {"LForeArm|torso": 13.5})}, "kinematic")  # fmt: skip
    assert result["agree"] is True and "grazing" not in result
