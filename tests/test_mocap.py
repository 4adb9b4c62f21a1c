"""Loading the bundled clips: metres, z-up, a human-sized dancer, frame rate, trimming."""

import re
from functools import cache

import numpy as np
import pytest

from dancebench import data
from dancebench.common.errors import DanceBenchError, MocapFormatError, SkeletonMapError
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.load import DEFAULT_HEIGHT_M, body_height, load_motion

CLIPS = [path.name for path in data.clips()]


@cache
def loaded(name, **options):
    return load_motion(data.DATA_DIR / name, **options)


def height_of(motion):
    points = body_points(motion)
    return body_height(points["HEAD"], [points[k] for k in ("LANK", "RANK", "LFOOT", "RFOOT")])


def test_four_clips_are_bundled_and_the_default_is_the_salsa_lead():
    assert CLIPS == [
        "cmu_05_02_modern_dance_pirouette_cc.bvh",
        "cmu_05_03_modern_dance_cc.bvh",
        "cmu_60_05_salsa_lead.bvh",
        "cmu_61_05_salsa_follow.bvh",
    ]
    assert data.default_clip().name == "cmu_60_05_salsa_lead.bvh"
    assert data.default_clip().is_file()
    acknowledgement = (
        "The data used in this project was obtained from mocap.cs.cmu.edu. "
        "The database was created with funding from NSF EIA-0196217."
    )
    assert acknowledgement in " ".join((data.DATA_DIR / "LICENSE").read_text().split())


@pytest.mark.parametrize("name", CLIPS)
def test_bone_lengths_are_constant_across_frames(name):
    motion = loaded(name)
    child = np.arange(1, len(motion.parents))
    parent = np.array(motion.parents[1:])
    lengths = np.linalg.norm(motion.positions[:, child] - motion.positions[:, parent], axis=2)
    rest = lengths[0]
    assert rest.max() > 0.1  # the check below would pass vacuously on a collapsed skeleton
    # 1e-9 of each bone's length; zero-length bones (the CC rig's End Sites) get 1e-12 m
    drift = np.abs(lengths - rest).max(axis=0)
    assert np.all(drift <= 1e-9 * np.maximum(rest, 1e-3)), drift.max()


@pytest.mark.parametrize("name", CLIPS)
def test_a_human_comes_out_human_sized_standing_on_the_floor_z_up(name):
    motion = loaded(name, trim_frames="auto")
    points = body_points(motion)
    assert 1.4 <= height_of(motion) <= 2.0
    assert 1.4 <= np.percentile(points["HEAD"][:, 2], 95) / 0.936 <= 2.0
    lowest_foot = np.min([points[k][:, 2] for k in ("LANK", "RANK", "LFOOT", "RFOOT")], axis=0)
    assert -0.05 <= np.median(lowest_foot) <= 0.15  # joint centres sit a few cm above the sole
    # z is up: head above pelvis above ankles in (nearly) every frame
    chip = points["CHIP"][:, 2]
    assert np.mean(points["HEAD"][:, 2] > chip + 0.3) > 0.95
    standing_ankle = np.minimum(points["LANK"][:, 2], points["RANK"][:, 2])
    assert np.mean(chip > standing_ankle + 0.4) > 0.95


@pytest.mark.parametrize("name", CLIPS)
def test_the_left_side_is_left_and_the_toes_point_forward(name):
    # A mirrored Y-up -> z-up turn would make forward (x = y cross z, from the hip line) point
    # backwards, so the toes would trail the ankles.
    body = to_body_frame(body_points(loaded(name)))
    for side, sign in (("L", 1), ("R", -1)):
        # y is the hip line by construction; the shoulders check the map's sides agree.
        assert sign * np.median(body[side + "SH"][:, 1]) > 0.1, side + "SH"
    # The standing foot (the lower ankle) points forward; a raised one may point anywhere.
    left_stands = body["LANK"][:, 2] < body["RANK"][:, 2]
    toes = np.where(left_stands[:, None], body["LFOOT"], body["RFOOT"])
    ankle = np.where(left_stands[:, None], body["LANK"], body["RANK"])
    assert np.median(toes[:, 0] - ankle[:, 0]) > 0.05


def test_salsa_is_normalised_to_the_stated_height_and_cc_uses_centimetres():
    salsa = loaded("cmu_60_05_salsa_lead.bvh")
    assert salsa.rig.name == "daz_cmu"
    assert height_of(salsa) == pytest.approx(DEFAULT_HEIGHT_M, rel=1e-12)
    short = loaded("cmu_60_05_salsa_lead.bvh", height_m=1.5)
    assert height_of(short) == pytest.approx(1.5, rel=1e-12)
    np.testing.assert_allclose(short.positions * 1.7, salsa.positions * 1.5, atol=1e-12)
    cc = loaded("cmu_05_03_modern_dance_cc.bvh")
    assert cc.rig.name == "cc_base" and cc.metres_per_unit == 0.01
    raw_metres = loaded("cmu_05_03_modern_dance_cc.bvh", unit="m")
    np.testing.assert_allclose(raw_metres.positions, cc.positions * 100, rtol=1e-12)


def test_cc_root_offset_is_added_and_the_head_joint_stands_about_150_cm_high():
    cc = loaded("cmu_05_03_modern_dance_cc.bvh")
    assert cc.root_translation == "offset"
    head = cc.joint("CC_Base_Head")[:, 2]
    # 1.48 m once grounded (the file's floor is 9 cm under the soles); without the root
    # OFFSET the head would be ~0.57 m above the file's floor
    assert 1.42 <= np.median(head) <= 1.60


def test_frame_rate_comes_from_the_header_or_the_override():
    salsa = loaded("cmu_60_05_salsa_lead.bvh")
    assert salsa.fps == 120.0
    assert salsa.duration_s == pytest.approx(1678 / 120)
    slow = loaded("cmu_60_05_salsa_lead.bvh", fps=60.0)
    assert slow.fps == 60.0 and slow.duration_s == pytest.approx(27.97, abs=0.01)
    np.testing.assert_allclose(np.diff(slow.times), 1 / 60)
    np.testing.assert_array_equal(slow.positions, salsa.positions)


def test_auto_trim_drops_the_salsa_rest_pose_ramp_and_nothing_else():
    for name, expected in [
        ("cmu_60_05_salsa_lead.bvh", 4),
        ("cmu_61_05_salsa_follow.bvh", 4),
        ("cmu_05_03_modern_dance_cc.bvh", 0),
        ("cmu_05_02_modern_dance_pirouette_cc.bvh", 0),
    ]:
        motion = loaded(name, trim_frames="auto")
        assert motion.trimmed_frames == expected, name
    trimmed, full = loaded("cmu_60_05_salsa_lead.bvh", trim_frames="auto"), loaded(CLIPS[2])
    scale = trimmed.metres_per_unit / full.metres_per_unit
    # each is grounded on its own frames: compare them before grounding
    lift = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(trimmed.positions + trimmed.ground_shift_m * lift,
                               (full.positions[4:] + full.ground_shift_m * lift) * scale,
                               rtol=1e-12, atol=1e-12)  # fmt: skip
    # trimmed frames keep their times, so a beat file written for the whole clip still fits
    assert trimmed.times[0] == pytest.approx(4 / 120)
    assert trimmed.duration_s == full.duration_s


def test_fixed_trim_and_its_limit():
    motion = loaded("cmu_05_03_modern_dance_cc.bvh", trim_frames=10)
    assert motion.n_frames == 206 and motion.trimmed_frames == 10
    with pytest.raises(DanceBenchError, match="leaves none of 216 frames"):
        load_motion(data.DATA_DIR / "cmu_05_03_modern_dance_cc.bvh", trim_frames=216)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"fps": 0}, "fps must be a positive"),
        ({"fps": float("nan")}, "fps must be a positive"),
        ({"unit": "furlong"}, "unit 'furlong' is not one of m, cm"),
        ({"height_m": 17.0}, "height_m must be between"),
        ({"trim_frames": "some"}, "trim_frames must be"),
        ({"trim_frames": -1}, "trim_frames must be"),
    ],
)
def test_bad_options_are_refused_before_reading(tmp_path, options, match):
    with pytest.raises(DanceBenchError, match=match):
        load_motion(tmp_path / "never-read.bvh", **options)


def test_results_are_read_only():
    motion = loaded("cmu_05_03_modern_dance_cc.bvh")
    with pytest.raises(ValueError):
        motion.positions[0, 0, 0] = 1.0
    with pytest.raises(ValueError):
        motion.times[0] = 1.0


UNKNOWN_RIG = """\
HIERARCHY
ROOT Pelvis
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 60 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 20 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
0 0 0 0 0 0 0 0 0
0 0 1 0 0 0 0 0 0
"""


def test_an_unmappable_skeleton_needs_a_unit_or_fails_clearly(tmp_path):
    path = tmp_path / "unknown.bvh"
    path.write_text(UNKNOWN_RIG)
    with pytest.raises(SkeletonMapError) as caught:
        load_motion(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and "daz_cmu lacks" in message
    assert "cc_base lacks" in message and "\n" not in message
    with pytest.raises(SkeletonMapError):
        load_motion(path, height_m=1.7)  # a height needs HEAD and feet
    motion = load_motion(path, unit="cm")
    assert motion.rig is None
    np.testing.assert_allclose(motion.joint("Spine/end")[1], [0.01, 0, 1.7])  # z-up: x = file z


def test_malformed_file_errors_pass_through(tmp_path):
    path = tmp_path / "bad.bvh"
    path.write_text(UNKNOWN_RIG.replace("Frame Time: 0.1", "Frame Time: 0"))
    with pytest.raises(MocapFormatError, match="^" + re.escape(f"{path}:18: ")):
        load_motion(path, unit="cm")
