"""Rig maps on the rigs people's own motion capture comes on, and the automatic mapper.

Mixamo, LaFAN1, Bandai-Namco and Perfume files may not be redistributed, so their maps are
tested on the bundled cgspeed clip (CMU 05_20) rewritten onto their naming and conventions
(tests/bvh_variants.py): same motion, so the body model's points must come out the same.
"""

import re
from dataclasses import replace
from functools import cache
from pathlib import Path

import bvh_variants as bv
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dancebench.common.errors import SkeletonMapError
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.labels import LABELS
from dancebench.mocap.load import load_motion

DATA = Path(__file__).parent / "data"
CGSPEED = DATA / "cmu_cgspeed_05_20_modern_dance.bvh"
FRAMES = 1096  # the whole clip: a shortened one starts too slowly for the ramp rule


@cache
def base():
    return bv.read(CGSPEED)


@cache
def reference(**scale):
    motion = load_motion(CGSPEED, trim_frames=1, **scale)
    return {k: v[: FRAMES - 1] for k, v in to_body_frame(body_points(motion)).items()}


def load(clip, tmp_path, name="variant.bvh", mixed=False, **scale):
    """The variant, scaled like the reference (CMU's ASF unit unless told)."""
    return load_motion(bv.write(clip, tmp_path / name, mixed), trim_frames="auto",
                       **(scale or {"unit": "asf"}))  # fmt: skip


@cache
def reference_joint(name, **scale):
    """An original joint's positions in the reference's body frame."""
    from dancebench.mocap.body_model import body_frame

    motion = load_motion(CGSPEED, trim_frames=1, **scale)
    origin, rotation = body_frame(body_points(motion))
    return np.einsum("fab,fa->fb", rotation, motion.joint(name) - origin)[: FRAMES - 1]


def assert_same_points(motion, labels=LABELS, atol=2e-5, **scale):
    ref = reference(**(scale or {"unit": "asf"}))
    points = to_body_frame(body_points(motion))
    assert motion.n_frames == FRAMES - 1
    for label in labels:
        np.testing.assert_allclose(points[label], ref[label], atol=atol, err_msg=label)


MIXAMO = {"LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2",
          "LeftFingerBase": "LeftHandMiddle1", "LeftHandIndex1": "LeftHandIndex1",
          "LThumb": "LeftHandThumb1", "RightFingerBase": "RightHandMiddle1",
          "RThumb": "RightHandThumb1", "LHipJoint": "LeftHipHelper",
          "RHipJoint": "RightHipHelper", "Neck1": "NeckHelper"}  # fmt: skip


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig7:", "Beta:"])
def test_mixamo_any_prefix_absolute_root_and_twice_the_size(tmp_path, prefix):
    clip = bv.rename(bv.end_site_to_joint(base(), "Head", "HeadTop_End"), MIXAMO, prefix)
    # Mixamo: the root OFFSET holds a rest height while the channels are absolute
    clip = bv.scaled(bv.root_offset(clip, prefix + "Hips", [0.0, 17.0, 0.0]), 2.0)
    motion = load(clip, tmp_path, mixed=True, height_m=1.7)
    assert motion.rig.name == "mixamo"
    assert motion.root_translation == "absolute"
    assert motion.trimmed_frames == 1  # cgspeed's T-pose in frame 0
    assert_same_points(motion, height_m=1.7)
    # The unit is read from the body's size. In centimetres (one ASF unit is 5.644 cm) the
    # dancer is read as centimetres; twice that size is no adult in any unit: normalised.
    in_cm = load_motion(bv.write(bv.scaled(clip, 5.6444 / 2), tmp_path / "cm.bvh"))
    assert in_cm.unit == "cm"
    assert in_cm.body_height_m == pytest.approx(load_motion(CGSPEED).body_height_m, rel=1e-4)
    giant = load_motion(bv.write(bv.scaled(clip, 5.6444), tmp_path / "giant.bvh"))
    assert giant.unit == "height" and giant.body_height_m == pytest.approx(1.70)


LAFAN1 = {"LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2",
          "LeftToeBase": "LeftToe", "RightToeBase": "RightToe"}  # fmt: skip


def test_lafan1_six_channels_everywhere(tmp_path):
    clip = bv.rename(base(), LAFAN1)
    # bones along the parent joint's local X at rest, six channels on every joint, and the
    # root's OFFSET where the dancer starts (the channels absolute, as Ubisoft's reader has it)
    clip = bv.six_channels(bv.rebased(clip, bv.bones_along_x(clip)))
    clip = bv.root_offset(clip, "Hips", clip.motion[1, :3])
    motion = load(clip, tmp_path)
    assert motion.rig.name == "lafan1"
    # adding the restated OFFSETs would double every bone; the root's channels move
    assert "LeftLeg" in motion.restated_offsets and "Hips" not in motion.restated_offsets
    assert motion.root_translation == "absolute"
    assert_same_points(motion, [label for label in LABELS if label != "HEAD"])
    head = to_body_frame(body_points(motion))["HEAD"]  # LaFAN1's HEAD is the head joint
    np.testing.assert_allclose(head, reference_joint("Head", unit="asf"), atol=2e-5)


BANDAI = {"LowerBack": "Waist", "Spine1": "Chest", "LeftShoulder": "Shoulder_L",
          "LeftArm": "UpperArm_L", "LeftForeArm": "LowerArm_L", "LeftHand": "Hand_L",
          "RightShoulder": "Shoulder_R", "RightArm": "UpperArm_R", "RightForeArm": "LowerArm_R",
          "RightHand": "Hand_R", "LeftUpLeg": "UpperLeg_L", "LeftLeg": "LowerLeg_L",
          "LeftFoot": "Foot_L", "LeftToeBase": "Toes_L", "RightUpLeg": "UpperLeg_R",
          "RightLeg": "LowerLeg_R", "RightFoot": "Foot_R", "RightToeBase": "Toes_R"}  # fmt: skip


def test_bandai_namco_zero_root_six_channels_and_bones_along_x(tmp_path):
    clip = bv.add_root(bv.rename(base(), BANDAI))
    # the zero pose is degenerate: every bone along its parent joint's local X
    clip = bv.six_channels(bv.rebased(clip, bv.bones_along_x(clip)))
    shin = np.linalg.norm(base().offsets[base().names.index("LeftFoot")])
    np.testing.assert_allclose(clip.offsets[clip.names.index("Foot_L")], [shin, 0, 0], atol=1e-6)
    clip = bv.root_offset(clip, "Hips", [-2.0, 16.0, 5.0])
    motion = load(clip, tmp_path)
    assert motion.rig.name == "bandai_namco"
    assert motion.root_translation == "absolute"
    assert motion.joint_names[0] == "joint_Root"
    assert_same_points(motion, [label for label in LABELS if label != "HEAD"])
    head = to_body_frame(body_points(motion))["HEAD"]
    np.testing.assert_allclose(head, reference_joint("Head", unit="asf"), atol=2e-5)


PERFUME = {"LowerBack": "Chest", "Spine": "Chest2", "Spine1": "Chest3", "Neck": "Chest4",
           "Neck1": "Neck", "LeftShoulder": "LeftCollar", "LeftArm": "LeftShoulder",
           "LeftForeArm": "LeftElbow", "LeftHand": "LeftWrist", "RightShoulder": "RightCollar",
           "RightArm": "RightShoulder", "RightForeArm": "RightElbow", "RightHand": "RightWrist",
           "LeftUpLeg": "LeftHip", "LeftLeg": "LeftKnee", "LeftFoot": "LeftAnkle",
           "LeftToeBase": "LeftToe", "RightUpLeg": "RightHip", "RightLeg": "RightKnee",
           "RightFoot": "RightAnkle", "RightToeBase": "RightToe", "LHipJoint": "LeftHipHelper",
           "RHipJoint": "RightHipHelper", "LThumb": "LeftThumbHelper",
           "RThumb": "RightThumbHelper"}  # fmt: skip


def test_perfume_reference_frame_zero_pose_mixed_newlines(tmp_path):
    clip = bv.zero_pose_first_frame(bv.rename(base(), PERFUME))
    motion = load(clip, tmp_path, mixed=True)
    assert motion.rig.name == "perfume"  # not cgspeed_max, whose Biped names it shares
    assert motion.trimmed_frames == 1
    assert_same_points(motion)


MAX = {"LowerBack": "lowerback", "Spine": "Chest", "Spine1": "Chest2", "Neck": "lowerneck",
       "Neck1": "Neck", "LeftShoulder": "LeftCollar", "LeftArm": "LeftShoulder",
       "LeftForeArm": "LeftElbow", "LeftHand": "LeftWrist", "LeftFingerBase": "lhand",
       "LeftHandIndex1": "LFingers", "RightShoulder": "RightCollar", "RightArm": "RightShoulder",
       "RightForeArm": "RightElbow", "RightHand": "RightWrist", "RightFingerBase": "rhand",
       "RightHandIndex1": "RFingers", "LeftUpLeg": "LeftHip", "LeftLeg": "LeftKnee",
       "LeftFoot": "LeftAnkle", "LeftToeBase": "LeftToe", "RightUpLeg": "RightHip",
       "RightLeg": "RightKnee", "RightFoot": "RightAnkle", "RightToeBase": "RightToe"}  # fmt: skip


def test_cgspeed_3dsmax_names(tmp_path):
    motion = load(bv.rename(base(), MAX), tmp_path, mixed=True)
    assert motion.rig.name == "cgspeed_max"
    assert_same_points(motion)
    assert load_motion(tmp_path / "variant.bvh").unit == "asf"


# The 3dsMax release points the arm bones down the joints' -Y at rest (LeftElbow's OFFSET is
# "0 -4.983000 -0.000000" in a released 94_01-style header) where the Motionbuilder release
# points them along +-X: each arm joint's frame is turned 90 deg about Z, and conjugating
# Z Y X rotations by that turn gives the Z X Y order those joints have in the release.
MAX_ARM_TURNS = {
    **{j: Rotation.from_euler("z", 90, degrees=True).as_matrix()
       for j in ("LeftShoulder", "LeftElbow", "LeftWrist", "lhand", "LFingers", "LThumb")},
    **{j: Rotation.from_euler("z", -90, degrees=True).as_matrix()
       for j in ("RightShoulder", "RightElbow", "RightWrist", "rhand", "RFingers", "RThumb")},
}  # fmt: skip


def test_cgspeed_3dsmax_arms_hang_at_rest_in_another_rotation_order(tmp_path):
    clip = bv.rebased(bv.rename(base(), MAX), MAX_ARM_TURNS, dict.fromkeys(MAX_ARM_TURNS, "ZXY"))
    clip = replace(clip, motion=clip.motion[1:])  # the 3dsMax release has no T-pose frame
    # the release's layout: arm bones down -Y, the thumb tip down and forward, Z X Y arms
    at = clip.names.index
    np.testing.assert_allclose(clip.offsets[at("LeftElbow")], [0, -5.41917, 0], atol=1e-5)
    np.testing.assert_allclose(clip.offsets[at("RightWrist")], [0, -2.48060, 0], atol=1e-5)
    np.testing.assert_allclose(clip.offsets[at("LThumb/end")], [0, -0.59549, 0.59549], atol=1e-5)
    assert clip.channels[at("LeftElbow")] == ("Zrotation", "Xrotation", "Yrotation")
    assert clip.channels[at("LeftCollar")] == ("Zrotation", "Yrotation", "Xrotation")
    # and its typography: a space ending every line, the arm joints' OFFSET and CHANNELS lines
    # not indented, integer zeros ("OFFSET 0 -4.983000 -0.000000")
    text = re.sub(r"(\r?\n)", r" \1", bv.text(clip, mixed_newlines=True))
    text = re.sub(r"^\s+(OFFSET 0)\.000000( -)|^\s+(CHANNELS 3 Zrotation Xrotation)",
                  lambda m: "".join(g for g in m.groups() if g), text, flags=re.M)  # fmt: skip
    assert "\nOFFSET 0 -5.419170 " in text.replace("\r", "")
    (tmp_path / "max.bvh").write_bytes(text.encode())
    motion = load_motion(tmp_path / "max.bvh", trim_frames="auto", unit="asf")
    assert motion.rig.name == "cgspeed_max"
    assert motion.trimmed_frames == 0  # its first frame is the dance: nothing to drop
    assert_same_points(motion)


# --- the automatic mapper ---------------------------------------------------------------

RIGIFY = {"Hips": "pelvis", "LHipJoint": "hip_socket.L", "LeftUpLeg": "thigh.L",
          "LeftLeg": "shin.L", "LeftFoot": "foot.L", "LeftToeBase": "toe.L",
          "RHipJoint": "hip_socket.R", "RightUpLeg": "thigh.R", "RightLeg": "shin.R",
          "RightFoot": "foot.R", "RightToeBase": "toe.R", "LowerBack": "spine",
          "Spine": "spine.001", "Spine1": "chest", "Neck": "neck_base", "Neck1": "neck",
          "Head": "head", "LeftShoulder": "shoulder.L", "LeftArm": "upper_arm.L",
          "LeftForeArm": "forearm.L", "LeftHand": "hand.L", "LeftFingerBase": "palm.L",
          "LeftHandIndex1": "f_index.L", "LThumb": "thumb.L", "RightShoulder": "shoulder.R",
          "RightArm": "upper_arm.R", "RightForeArm": "forearm.R", "RightHand": "hand.R",
          "RightFingerBase": "palm.R", "RightHandIndex1": "f_index.R",
          "RThumb": "thumb.R"}  # fmt: skip


def test_the_automatic_mapper_places_every_label_of_an_unknown_rig(tmp_path):
    motion = load(bv.rename(base(), RIGIFY), tmp_path)
    assert motion.rig.name == "auto" and motion.rig.confidence >= 0.8
    labels = motion.rig.labels
    # Rigify's shoulder is the clavicle; the upper arm is the shoulder joint
    assert labels["LSH"] == "upper_arm.L" and labels["RHIP"] == "thigh.R"
    assert labels["HEAD"] == "mid(head, end(head))" and labels["LFOOT"] == "toe.L"
    assert_same_points(motion, [label for label in LABELS if label != "MSP"])
    # MSP: the spine joint nearest halfway, which is the map file's choice too
    assert labels["MSP"] == "spine.001"


def test_the_automatic_mapper_agrees_with_the_map_files_on_the_bundled_rigs():
    for path, differ in ((CGSPEED, {"MSP"}), (DATA / "cmu_daz_05_20_modern_dance.bvh", {"MSP"})):
        mapped, auto = load_motion(path, height_m=1.7), load_motion(path, height_m=1.7, rig="auto")
        for label in set(LABELS) - differ:
            np.testing.assert_allclose(body_points(auto)[label], body_points(mapped)[label],
                                       atol=1e-9, err_msg=f"{path.name} {label}")  # fmt: skip


def test_the_automatic_mapper_refuses_naming_what_it_could_not_place(tmp_path):
    # arms without elbow or wrist names, and no side on them: nothing to go by
    hidden = dict(RIGIFY, LeftForeArm="bone_7", RightForeArm="bone_8", LeftHand="bone_9",
                  RightHand="bone_10")  # fmt: skip
    path = bv.write(bv.rename(base(), hidden), tmp_path / "variant.bvh")
    with pytest.raises(SkeletonMapError) as caught:
        load_motion(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: skeleton matches no rig map (")
    assert "mixamo lacks" in message and "confidence 0.56 < 0.8" in message
    assert message.endswith("could not place CSH, LSH, RSH, LELB, RELB, LHND, RHND, MSP; "
                            "give --rig FILE.toml")  # fmt: skip
    # one piece of advice, and not to edit the installed package's own maps
    assert message.count("--rig FILE.toml") == 1 and "add a map file" not in message


def test_a_left_right_swap_is_caught_by_the_sanity_checks(tmp_path):
    # left knee names on the right leg's knee only: segment order breaks, confidence drops
    swapped = dict(RIGIFY, LeftLeg="shin.R", RightLeg="shin.L")
    with pytest.raises(SkeletonMapError, match=r"confidence 0\.\d+ < 0.8\): failed checks: "
                       r"shoulders on the hips' sides"):  # fmt: skip
        load_motion(bv.write(bv.rename(base(), swapped), tmp_path / "swapped.bvh"))


@pytest.mark.parametrize(("degrees", "axis"), [(90.0, "+Z"), (-90.0, "-Z"), (180.0, "-Y")])
def test_the_up_axis_is_found_from_head_and_feet(tmp_path, degrees, axis):
    motion = load(bv.turned(base(), degrees), tmp_path)
    assert motion.up_axis == axis and motion.rig.name == "cgspeed_mb"
    assert_same_points(motion)
    # on the floor and upright whatever the file's axes
    points = body_points(motion)
    assert np.median(points["HEAD"][:, 2]) > np.median(points["CHIP"][:, 2]) + 0.3


HUMANIK = {name: "Character1_" + name for name in
           ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
            "RightFoot", "RightToeBase", "Spine", "Spine1", "Neck", "Head", "LeftShoulder",
            "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm",
            "RightHand")}  # fmt: skip
SMPL = {"Hips": "pelvis", "LHipJoint": "l_hip_socket", "LeftUpLeg": "left_hip",
        "LeftLeg": "left_knee", "LeftFoot": "left_ankle", "LeftToeBase": "left_foot",
        "RHipJoint": "r_hip_socket", "RightUpLeg": "right_hip", "RightLeg": "right_knee",
        "RightFoot": "right_ankle", "RightToeBase": "right_foot", "LowerBack": "spine1",
        "Spine": "spine2", "Spine1": "spine3", "Neck": "neck", "Neck1": "neck2", "Head": "head",
        "LeftShoulder": "left_collar", "LeftArm": "left_shoulder", "LeftForeArm": "left_elbow",
        "LeftHand": "left_wrist", "RightShoulder": "right_collar", "RightArm": "right_shoulder",
        "RightForeArm": "right_elbow", "RightHand": "right_wrist"}  # fmt: skip


# OptiTrack Motive: Hip Ab Chest Neck Head, LShoulder (clavicle) LUArm LFArm LHand, LThigh
# LShin LFoot LToe, behind the skeleton asset's name; the side letter is glued to U/F.
MOTIVE = {"Hips": "Skeleton_Hip", "LowerBack": "Skeleton_Ab", "Spine": "Skeleton_Ab2",
          "Spine1": "Skeleton_Chest", "Neck1": "Skeleton_Neck", "Head": "Skeleton_Head"} | {
    mb.format(side=side): motive.format(s=side[0])
    for side in ("Left", "Right")
    for mb, motive in (("{side}UpLeg", "Skeleton_{s}Thigh"), ("{side}Leg", "Skeleton_{s}Shin"),
                       ("{side}Foot", "Skeleton_{s}Foot"), ("{side}ToeBase", "Skeleton_{s}Toe"),
                       ("{side}Shoulder", "Skeleton_{s}Shoulder"),
                       ("{side}Arm", "Skeleton_{s}UArm"), ("{side}ForeArm", "Skeleton_{s}FArm"),
                       ("{side}Hand", "Skeleton_{s}Hand"))
}  # fmt: skip


@pytest.mark.parametrize("names", [HUMANIK, SMPL, MOTIVE], ids=["HumanIK", "SMPL", "Motive"])
def test_the_automatic_mapper_on_other_common_namings(tmp_path, names):
    motion = load(bv.rename(base(), names), tmp_path)
    assert motion.rig.name == "auto"
    # SMPL's left_foot is the toe joint below left_ankle
    assert motion.rig.labels["LFOOT"] == names["LeftToeBase"]
    assert_same_points(motion, [label for label in LABELS if label != "MSP"])


def test_detect_rig_alone_says_how_to_give_a_map():
    """The Python API's own refusal (no automatic mapper behind it) ends with the advice."""
    from dancebench.mocap.rigs import NO_MAP_ADVICE, detect_rig

    with pytest.raises(SkeletonMapError) as caught:
        detect_rig(["j0", "j1", "j2"], "clip.bvh")
    message = str(caught.value)
    assert message.startswith("clip.bvh: skeleton matches no rig map (")
    assert message.endswith(NO_MAP_ADVICE) and "--rig FILE.toml" in NO_MAP_ADVICE
