"""The mink peer (dancebench.refine.ik_peer): its model and alignment against NAO's own kinematics,
its solves on poses NAO can reach, and the side-by-side comparison on every bundled clip."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("mink", reason="the IK comparison needs mink: pip install 'dancebench[ik]'")

import mujoco  # noqa: E402

from dancebench.data import clips  # noqa: E402
from dancebench.refine.ik_peer import (  # noqa: E402
    LIMB_SITES,
    IKPeerUnavailable,
    MinkRetargeter,
    compare,
    ik_model,
    in_torso_frame,
    rigid_fit,
)
from dancebench.refine.optimise import keypose_spacing  # noqa: E402
from dancebench.retarget.limits import joint_limit_violations  # noqa: E402
from dancebench.robots import nao  # noqa: E402
from dancebench.robots.nao import JOINT_NAMES  # noqa: E402
from dancebench.robots.nao.labels import robot_points  # noqa: E402
from dancebench.run.pipeline import DanceInputs, prepare_dance  # noqa: E402


@pytest.fixture(scope="module")
def peer():
    return MinkRetargeter()


def test_rigid_fit_recovers_a_known_motion():
    rng = np.random.default_rng(0)
    source = rng.normal(size=(7, 3))
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]])  # fmt: skip
    shift = np.array([0.3, -0.2, 1.0])
    r, t = rigid_fit(source, source @ rotation.T + shift)
    np.testing.assert_allclose(r, rotation, atol=1e-12)
    np.testing.assert_allclose(t, shift, atol=1e-12)


def test_alignment_undoes_any_rigid_motion_of_naos_own_poses():
    q = nao.sample_configurations(5, seed=2)
    points = robot_points(q)
    moved = {k: v @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]).T + [1.0, 2.0, 0.5]
             for k, v in points.items()}  # fmt: skip
    aligned = in_torso_frame(moved)
    for label in points:
        np.testing.assert_allclose(aligned[label], points[label], atol=1e-12)


def test_ik_model_sites_are_naos_labels(peer):
    q = nao.sample_configurations(4, seed=3)
    expected = robot_points(q)
    model = ik_model()
    data = mujoco.MjData(model)
    for i in range(4):
        for name in JOINT_NAMES:
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q[name][i]
        mujoco.mj_kinematics(model, data)
        for label, site in LIMB_SITES.items():
            np.testing.assert_allclose(data.site(site).xpos, expected[label][i], atol=1e-12)


def test_mink_reaches_poses_nao_can_reach(peer):
    q = nao.sample_configurations(6, seed=4)
    result = peer.retarget(robot_points(q))
    assert np.all(result.eq16_mm["total"] < 5.0), result.eq16_mm["total"]
    assert joint_limit_violations(result.angles) == []
    np.testing.assert_array_equal(result.angles["LHipYawPitch"], result.angles["RHipYawPitch"])
    assert result.seconds_per_pose > 0 and np.all(result.iterations >= 1)


@pytest.mark.slow  # a long run: in the slow set CI runs once
@pytest.mark.parametrize("clip", clips(), ids=[c.name for c in clips()])
def test_optimised_is_at_least_as_similar_as_mink_in_the_same_run(clip):
    dance = prepare_dance(DanceInputs(clip), with_table=False)
    # The same problem for both: mink has no velocity limits between key-poses, so the
    # optimiser is compared without them (measured totals, mm, seed 0: optimised
    # 1112/1636/945/1090, mink 1418/2257/1404/1555); with them (what the dance plays) it
    # still beats the analytic angles (1192/1864/1497/1426 against 2410/3347/1785/2134)
    result = compare(dance.keyposes.points, None)
    assert set(result) == {"analytic", "optimised", "mink"}
    assert result["optimised"]["total"] <= result["mink"]["total"]
    assert result["mink"]["total"] < result["analytic"]["total"]
    spacing = keypose_spacing(dance.meter, float(dance.motion.times[-1]))
    spaced = compare(dance.keyposes.points, spacing)
    assert spaced["optimised"]["total"] < spaced["analytic"]["total"]
    for method in ("optimised", "mink"):
        assert result[method]["seconds_per_pose"] > 0


def test_missing_mink_names_the_extra(monkeypatch):
    from dancebench.refine import ik_peer

    monkeypatch.setitem(sys.modules, "mink", None)  # what an uninstalled package looks like
    with pytest.raises(IKPeerUnavailable, match=r"pip install 'dancebench\[ik\]'"):
        ik_peer.MinkRetargeter()


def test_keyposes_compare_ik_prints_and_writes_all_three(tmp_path, capsys):
    import json

    from dancebench.cli import main

    out = tmp_path / "t.json"
    assert main(["keyposes", "--compare-ik", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    methods = [line.split()[0] for line in lines[-4:-1]]
    assert methods == ["analytic", "optimised", "mink"]
    document = json.loads(out.read_text())
    assert set(document["ik_comparison"]["mink"]) == {"arms", "legs", "total", "seconds_per_pose"}
