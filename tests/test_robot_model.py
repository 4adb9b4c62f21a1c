"""Our NAO model against the vendor-derived URDF shipped in the qibullet wheel.

The reference forward kinematics is PyBullet's, run on the vendor file itself (meshes removed,
since their licence forbids using them); ours is the numpy FK generated from
robots/nao/description.py. Nothing of ours goes into the reference.
"""

from __future__ import annotations

import importlib.util
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from dancebench.robots import nao
from dancebench.robots.nao.description import FIXED_FRAMES, INERTIALS, JOINTS
from dancebench.robots.nao.kinematics import frame_positions

qibullet_spec = importlib.util.find_spec("qibullet")
pytestmark = pytest.mark.skipif(qibullet_spec is None, reason="qibullet (test extra) missing")

VENDOR_SOLES = {"LSole": "l_sole", "RSole": "r_sole"}


@pytest.fixture(scope="module")
def vendor_urdf() -> Path:
    root = Path(qibullet_spec.submodule_search_locations[0])
    return root / "robot_data" / "nao.urdf"


@pytest.fixture(scope="module")
def vendor(vendor_urdf):
    return ET.parse(vendor_urdf).getroot()


def test_joint_table_is_the_vendors(vendor):
    joints = {j.get("name"): j for j in vendor.findall("joint")}
    for ours in JOINTS:
        theirs = joints[ours.name]
        limit = theirs.find("limit")
        assert (ours.lower, ours.upper) == (float(limit.get("lower")), float(limit.get("upper")))
        assert ours.velocity == float(limit.get("velocity"))
        assert ours.effort == float(limit.get("effort"))
        assert ours.parent == theirs.find("parent").get("link")
        assert ours.child == theirs.find("child").get("link")
        assert ours.origin == tuple(float(v) for v in theirs.find("origin").get("xyz").split())
        assert ours.axis == tuple(float(v) for v in theirs.find("axis").get("xyz").split())


def test_inertials_are_the_vendors(vendor):
    links = {link.get("name"): link for link in vendor.findall("link")}
    for name, ours in INERTIALS.items():
        inertial = links[name].find("inertial")
        assert ours.mass == float(inertial.find("mass").get("value"))
        origin = inertial.find("origin")
        com = (0.0, 0.0, 0.0) if origin is None else tuple(map(float, origin.get("xyz").split()))
        assert ours.com == com
        attrs = inertial.find("inertia").attrib
        assert ours.inertia == tuple(
            float(attrs[k]) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        )
    vendor_total = sum(
        float(link.find("inertial/mass").get("value"))
        for link in links.values()
        if link.find("inertial") is not None
    )
    assert abs(nao.total_mass() - vendor_total) < 1e-3  # [kg]: dropped finger/sensor links


def test_public_names_and_limits():
    assert len(nao.JOINT_NAMES) == 26
    assert nao.JOINT_NAMES[:2] == ("HeadYaw", "HeadPitch")
    limits = nao.limits()
    assert set(limits) == set(nao.JOINT_NAMES)
    assert limits["LKneePitch"] == (-0.0923279, 2.11255, 6.40239, 3.023)


def _mesh_free(vendor_urdf: Path, out: Path) -> Path:
    text = vendor_urdf.read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    out.write_text(text)
    return out


def test_forward_kinematics_matches_vendor_urdf(vendor_urdf, tmp_path):
    pybullet = pytest.importorskip("pybullet")
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(
            str(_mesh_free(vendor_urdf, tmp_path / "nao_vendor.urdf")),
            useFixedBase=True,
            physicsClientId=client,
        )
        joint_index, link_index = {}, {}
        for i in range(pybullet.getNumJoints(robot, physicsClientId=client)):
            info = pybullet.getJointInfo(robot, i, physicsClientId=client)
            joint_index[info[1].decode()] = i
            link_index[info[12].decode()] = i
        torso = link_index["torso"]
        q = nao.sample_configurations(200, seed=1)
        ours = frame_positions(q)
        frames = {name: joint_index[name] for name in nao.JOINT_NAMES}
        frames.update({ours_name: link_index[v] for ours_name, v in VENDOR_SOLES.items()})
        worst = 0.0
        for k in range(200):
            for name, value in q.items():
                pybullet.resetJointState(robot, joint_index[name], value[k], physicsClientId=client)
            torso_state = pybullet.getLinkState(
                robot, torso, computeForwardKinematics=True, physicsClientId=client
            )
            to_torso = pybullet.invertTransform(torso_state[4], torso_state[5])
            for name, link in frames.items():
                state = pybullet.getLinkState(
                    robot, link, computeForwardKinematics=True, physicsClientId=client
                )
                theirs = pybullet.multiplyTransforms(*to_torso, state[4], state[5])[0]
                worst = max(worst, float(np.abs(np.subtract(theirs, ours[name][k])).max()))
        assert worst < 1e-4, f"worst frame difference {worst * 1e3:.4f} mm"
    finally:
        pybullet.disconnect(client)


def test_sole_frames_are_foot_height_below_ankles():
    q = nao.sample_configurations(5, seed=2)
    frames = frame_positions(q)
    for f in FIXED_FRAMES:
        ankle = "LAnkleRoll" if f.name == "LSole" else "RAnkleRoll"
        distance = np.linalg.norm(frames[f.name] - frames[ankle], axis=1)
        np.testing.assert_allclose(distance, 0.04511, atol=1e-12)


def test_hip_yaw_pitch_is_one_motor():
    from dancebench.common.errors import RobotModelError
    from dancebench.robots.nao.kinematics import resolve_mimic

    with pytest.raises(RobotModelError, match="RHipYawPitch must equal LHipYawPitch"):
        resolve_mimic({"LHipYawPitch": 0.1, "RHipYawPitch": -0.1})
    only_right = frame_positions({"RHipYawPitch": -0.3})
    both = frame_positions({"LHipYawPitch": -0.3, "RHipYawPitch": -0.3})
    for name in only_right:
        np.testing.assert_array_equal(only_right[name], both[name])
