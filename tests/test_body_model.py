"""Body model: labels, rig maps as data, rig detection, and the body-centred frame."""

import numpy as np
import pytest

from dancebench import data
from dancebench.common.errors import SkeletonMapError
from dancebench.mocap.body_model import LABELS, body_frame, body_points, to_body_frame
from dancebench.mocap.load import load_motion
from dancebench.mocap.rigs import bundled_rigs, detect_rig, load_rig

PAPER_LABELS = (
    "HEAD CSH LSH RSH LELB RELB LHND RHND MSP CHIP LHIP RHIP LKNEE RKNEE LANK RANK LFOOT RFOOT"
)


def test_labels_are_the_papers_in_order():
    assert LABELS == tuple(PAPER_LABELS.split())


def test_every_bundled_rig_maps_every_label():
    rigs = bundled_rigs()
    assert [rig.name for rig in rigs] == [
        "bandai_namco", "cc_base", "cgspeed_max", "cgspeed_mb", "daz_cmu", "lafan1", "mixamo",
        "perfume",
    ]
    for rig in rigs:
        assert tuple(rig.labels) == LABELS


@pytest.mark.parametrize(
    ("name", "rig"),
    [
        ("cmu_60_05_salsa_lead.bvh", "daz_cmu"),
        ("cmu_61_05_salsa_follow.bvh", "daz_cmu"),
        ("cmu_05_03_modern_dance_cc.bvh", "cc_base"),
        ("cmu_05_02_modern_dance_pirouette_cc.bvh", "cc_base"),
    ],
)
def test_rig_is_detected_from_joint_names(name, rig):
    motion = load_motion(data.DATA_DIR / name)
    assert motion.rig.name == rig
    points = body_points(motion)
    assert tuple(points) == LABELS
    assert all(p.shape == (motion.n_frames, 3) and np.isfinite(p).all() for p in points.values())


def test_expressions_pick_joints_midpoints_and_end_sites():
    motion = load_motion(data.default_clip())
    points = body_points(motion, rig="daz_cmu")
    np.testing.assert_array_equal(points["LSH"], motion.joint("lShldr"))
    np.testing.assert_allclose(
        points["CHIP"], (motion.joint("lThigh") + motion.joint("rThigh")) / 2
    )
    np.testing.assert_array_equal(points["LFOOT"], motion.joint("lFoot/end"))


SEGMENTS = """\
HIERARCHY
ROOT pelvis
{
  OFFSET 0 100 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT L_leg { OFFSET 10 0 0 CHANNELS 0 End Site { OFFSET 0 -100 0 } }
  JOINT R_leg { OFFSET -10 0 0 CHANNELS 0 End Site { OFFSET 0 -100 0 } }
  JOINT neck { OFFSET 0 50 0 CHANNELS 0
    JOINT L_arm { OFFSET 20 0 0 CHANNELS 0 End Site { OFFSET 50 0 0 } }
    JOINT R_arm { OFFSET -20 0 0 CHANNELS 0 End Site { OFFSET -50 0 0 } }
    End Site { OFFSET 0 20 0 }
  }
}
MOTION
Frames: 1
Frame Time: 0.1
0 0 0 0 0 0
"""

MAP = """\
name = "stick"
unit = "cm"
[labels]
HEAD = "end(neck)"
CSH = "neck"
LSH = "L_arm"
RSH = "R_arm"
LELB = "mid(L_arm, end(L_arm))"
RELB = "mid(R_arm, end(R_arm))"
LHND = "end(L_arm)"
RHND = "end(R_arm)"
MSP = "mid(pelvis, neck)"
CHIP = "pelvis"
LHIP = "L_leg"
RHIP = "R_leg"
LKNEE = "mid(L_leg, end(L_leg))"
RKNEE = "mid(R_leg, end(R_leg))"
LANK = "end(L_leg)"
RANK = "end(R_leg)"
LFOOT = "end(L_leg)"
RFOOT = "end(R_leg)"
"""


def test_a_new_rig_is_a_new_map_file(tmp_path):
    clip, rig_file = tmp_path / "stick.bvh", tmp_path / "stick.toml"
    clip.write_text(SEGMENTS)
    rig_file.write_text(MAP)
    motion = load_motion(clip, rig=rig_file)
    assert motion.rig.name == "stick" and motion.metres_per_unit == 0.01
    points = body_points(motion, rig=rig_file)
    # file (x, y, z) cm -> z-up (z, x, y) m
    np.testing.assert_allclose(points["HEAD"][0], [0, 0, 1.7])
    np.testing.assert_allclose(points["LELB"][0], [0, 0.45, 1.5])
    np.testing.assert_allclose(points["RKNEE"][0], [0, -0.1, 0.5])
    np.testing.assert_allclose(points["MSP"][0], [0, 0, 1.25])
    # the motion remembers its map, so later steps need not be told again
    np.testing.assert_array_equal(body_points(motion)["HEAD"], points["HEAD"])


def test_an_unmappable_skeleton_names_missing_joints_and_rigs_tried(tmp_path):
    clip = tmp_path / "stick.bvh"
    clip.write_text(SEGMENTS)
    motion = load_motion(clip, unit="cm")
    with pytest.raises(SkeletonMapError) as caught:
        body_points(motion)
    message = str(caught.value)
    assert message.startswith(str(clip))
    assert "cc_base lacks CC_Base_" in message and "daz_cmu lacks " in message
    assert "lShldr" in message or "in all" in message
    with pytest.raises(SkeletonMapError, match="unknown rig 'nao'; bundled rigs: bandai_namco, "):
        body_points(motion, rig="nao")
    with pytest.raises(SkeletonMapError, match="needs nodes it lacks: "):
        body_points(load_motion(data.default_clip()), rig="cc_base")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda m: m.replace('unit = "cm"', 'unit = "cubit"'), "unit 'cubit' is not one of"),
        (lambda m: m.replace('MSP = "mid(pelvis, neck)"\n', ""), r"missing: \['MSP'\]"),
        (lambda m: m + 'NOSE = "neck"\n', r"unknown: \['NOSE'\]"),
        (lambda m: m.replace('"mid(pelvis, neck)"', '"mid(pelvis)"'), "label MSP: bad expression"),
        (lambda m: m.replace('"end(neck)"', '"end(neck, pelvis)"'), "label HEAD: bad expression"),
        (lambda m: m.replace('"pelvis"', "3"), "label CHIP: bad expression"),
        (lambda m: m.replace("[labels]", "[labels"), "invalid TOML"),
        (lambda m: m.replace('name = "stick"\n', ""), "lacks the key 'name'"),
    ],
)
def test_bad_rig_files_are_refused(tmp_path, edit, match):
    rig_file = tmp_path / "bad.toml"
    rig_file.write_text(edit(MAP))
    with pytest.raises(SkeletonMapError, match=match):
        load_rig(rig_file)


def test_detection_takes_the_rig_that_explains_most_of_the_skeleton():
    rigs = {rig.name: rig for rig in bundled_rigs()}

    def skeleton(name):  # every joint of the rig, and the End Sites its map reads
        return rigs[name].joints + tuple(n for n in rigs[name].nodes if n.endswith("/end"))

    daz = skeleton("daz_cmu")
    assert detect_rig(daz + ("extra",)).name == "daz_cmu"
    # a skeleton both maps fit: the one whose joints make up more of it wins, either way
    cc = rigs["cc_base"].nodes
    assert detect_rig(daz + cc).name == "daz_cmu"  # 43 daz joints, 15 CC ones
    assert detect_rig(skeleton("cc_base") + rigs["daz_cmu"].nodes).name == "cc_base"
    # Biped names fit both the 3dsMax release and Perfume: Perfume's Chest3/Chest4 decide
    assert detect_rig(skeleton("perfume")).name == "perfume"
    assert detect_rig(skeleton("cgspeed_max")).name == "cgspeed_max"
    # LaFAN1 is Mixamo's names less fingers, with LeftToe for LeftToeBase
    assert detect_rig(skeleton("lafan1")).name == "lafan1"
    assert detect_rig(skeleton("mixamo")).name == "mixamo"
    # prefixes are ignored
    assert detect_rig(tuple("mixamorig7:" + n for n in skeleton("mixamo"))).name == "mixamo"


# --- body-centred frame -------------------------------------------------------------------


def random_points(frames=50, seed=0):
    rng = np.random.default_rng(seed)
    points = {label: rng.normal(scale=0.3, size=(frames, 3)) for label in LABELS}
    points["CHIP"] = (points["LHIP"] + points["RHIP"]) / 2
    return points


def yaw(points, angle, shift):
    c, s = np.cos(angle), np.sin(angle)
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return {k: v @ turn.T + shift for k, v in points.items()}


def test_body_frame_axes():
    points = random_points()
    origin, rotation = body_frame(points)
    np.testing.assert_array_equal(origin, points["CHIP"])
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0)
    np.testing.assert_allclose(rotation[:, :, 2], np.broadcast_to([0, 0, 1], (50, 3)))
    body = to_body_frame(points)
    np.testing.assert_allclose(body["CHIP"], 0, atol=1e-15)
    hips = body["LHIP"] - body["RHIP"]
    np.testing.assert_allclose(hips[:, 0], 0, atol=1e-12)  # hip line has no forward part
    assert (hips[:, 1] > 0).all()  # and points left
    for label in LABELS:  # heights above CHIP survive unchanged: z is the world's up
        np.testing.assert_allclose(body[label][:, 2], points[label][:, 2] - points["CHIP"][:, 2])


def test_body_frame_ignores_where_the_dancer_stands_and_faces():
    points = random_points()
    moved = yaw(points, angle=2.1, shift=np.array([3.0, -1.0, 0.2]))
    body, body_moved = to_body_frame(points), to_body_frame(moved)
    for label in LABELS:
        np.testing.assert_allclose(body_moved[label], body[label], atol=1e-12)


def test_a_leaning_torso_stays_leaning():
    # Upright dancer facing +y (left is -x), then the same pose tilted 30 deg forward.
    upright = {
        "CHIP": np.zeros((1, 3)),
        "LHIP": np.array([[-0.1, 0, 0]]),
        "RHIP": np.array([[0.1, 0, 0]]),
        "CSH": np.array([[0, 0, 0.5]]),
    }
    tilt = np.radians(30)
    leaning = dict(upright, CSH=np.array([[0, 0.5 * np.sin(tilt), 0.5 * np.cos(tilt)]]))
    np.testing.assert_allclose(to_body_frame(upright)["CSH"], [[0, 0, 0.5]], atol=1e-15)
    np.testing.assert_allclose(
        to_body_frame(leaning)["CSH"], [[0.5 * np.sin(tilt), 0, 0.5 * np.cos(tilt)]], atol=1e-15
    )


def test_a_vertical_hip_line_has_no_heading():
    points = random_points(frames=3)
    points["LHIP"][1] = points["RHIP"][1] + [0, 0, 0.2]
    with pytest.raises(SkeletonMapError, match="vertical at frame 1"):
        body_frame(points)
