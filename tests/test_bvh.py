"""BVH parsing and forward kinematics: hand-built files with known answers, bvhio, bad input."""

import numpy as np
import pytest

from dancebench import data
from dancebench.common.errors import MocapFormatError
from dancebench.mocap.bvh import read_bvh
from dancebench.mocap.skeleton_fk import (
    Y_UP_TO_Z_UP,
    axis_rotation,
    bvh_world_positions,
    euler_to_matrix,
    y_up_to_z_up,
)

TWO_BONE = """\
HIERARCHY
ROOT root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT upper
  {
    OFFSET 0 2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 1 0
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 0 0
0 0 0 0 0 0 90 0 0
0 0 0 90 90 0 0 0 0
"""

# Worked by hand: frame 1 turns the whole chain +90 deg about z, so +y becomes -x; frame 2
# turns only the upper bone; frame 3 applies Rz(90) @ Rx(90), which takes +y to +z (while
# Rx @ Rz would take it to -x: the channel order matters).
TWO_BONE_POSITIONS = np.array(
    [
        [[0, 0, 0], [0, 2, 0], [0, 3, 0]],
        [[1, 2, 3], [-1, 2, 3], [-2, 2, 3]],
        [[0, 0, 0], [0, 2, 0], [-1, 2, 0]],
        [[0, 0, 0], [0, 0, 2], [0, 0, 3]],
    ],
    dtype=float,
)


def write(tmp_path, text, name="clip.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_two_bone_file_gives_the_hand_computed_positions(tmp_path):
    bvh = read_bvh(write(tmp_path, TWO_BONE))
    assert bvh.names == ("root", "upper", "upper/end")
    assert bvh.parents == (-1, 0, 1)
    assert bvh.frame_time == 0.5 and bvh.frame_rate == 2.0
    np.testing.assert_allclose(bvh_world_positions(bvh), TWO_BONE_POSITIONS, atol=1e-12)


def test_channel_order_is_honoured(tmp_path):
    # Same numbers, listed X before Z: now Rx(90) @ Rz(90) takes +y to -x.
    text = TWO_BONE.replace(
        "Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "Xposition Yposition Zposition Xrotation Zrotation Yrotation",
    )
    positions = bvh_world_positions(read_bvh(write(tmp_path, text)))
    np.testing.assert_allclose(positions[3], [[0, 0, 0], [-2, 0, 0], [-3, 0, 0]], atol=1e-12)


def test_position_channels_add_to_the_offset(tmp_path):
    # The CC rig's convention: the root sits at OFFSET + channels, not at the channels alone.
    text = TWO_BONE.replace("  OFFSET 0 0 0\n  CHANNELS 6", "  OFFSET 0 5 0\n  CHANNELS 6", 1)
    positions = bvh_world_positions(read_bvh(write(tmp_path, text)))
    np.testing.assert_allclose(positions[1, 0], [1, 7, 3])
    np.testing.assert_allclose(positions[0, 2], [0, 8, 0])


def test_channels_in_any_order_and_subset(tmp_path):
    text = """\
HIERARCHY
ROOT a
{
  OFFSET 1 0 0
  CHANNELS 2 Yrotation Zposition
  JOINT b {
    OFFSET 1 0 0
    CHANNELS 1 Xrotation
    End Site { OFFSET 0 1 0 }
  }
}
MOTION
Frames: 1
Frame Time: 0.01
90 5 90
"""
    bvh = read_bvh(write(tmp_path, text))
    positions = bvh_world_positions(bvh)
    # a at (1, 0, 5); Ry(90) takes +x to -z, so b is at (1, 0, 4); its Rx(90) then Ry(90)
    # take the End Site's +y to +z and then to +x.
    np.testing.assert_allclose(positions[0], [[1, 0, 5], [1, 0, 4], [2, 0, 4]], atol=1e-12)
    assert bvh.column("a", "Zposition") == 1 and bvh.column("b", "Xrotation") == 2


def test_euler_composition_matches_matrix_products():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-np.pi, np.pi, (5, 3))
    z, x, y = (axis_rotation(axis, angles[:, k]) for k, axis in enumerate("ZXY"))
    np.testing.assert_allclose(euler_to_matrix(angles, "ZXY"), z @ x @ y, atol=1e-12)
    r = euler_to_matrix(angles, "ZXY")
    np.testing.assert_allclose(
        r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )


def test_y_up_to_z_up_is_a_rotation_not_a_mirror():
    assert np.isclose(np.linalg.det(Y_UP_TO_Z_UP), 1.0)
    points = np.random.default_rng(1).normal(size=(7, 3))
    np.testing.assert_array_equal(y_up_to_z_up(points), points @ Y_UP_TO_Z_UP.T)
    np.testing.assert_array_equal(y_up_to_z_up(np.array([0.0, 1.0, 0.0])), [0, 0, 1])


@pytest.mark.parametrize(
    ("name", "joints", "channels", "frames", "fps"),
    [
        ("cmu_60_05_salsa_lead.bvh", 43, 132, 1678, 120.0),
        ("cmu_61_05_salsa_follow.bvh", 43, 132, 1678, 120.0),
        ("cmu_05_03_modern_dance_cc.bvh", 100, 303, 216, 60.0),
        ("cmu_05_02_modern_dance_pirouette_cc.bvh", 100, 303, 562, 60.0),
    ],
)
def test_bundled_clips_parse_as_documented(name, joints, channels, frames, fps):
    bvh = read_bvh(data.DATA_DIR / name)
    real_joints = [n for n, c in zip(bvh.names, bvh.channels, strict=True) if c]
    assert len(real_joints) == joints
    assert bvh.motion.shape == (frames, channels)
    assert bvh.frame_rate == fps
    assert all(p < i for i, p in enumerate(bvh.parents))


def bvhio_world_positions(path, frames):
    """World positions of every joint (no End Sites) from bvhio, in file units and axes."""
    bvhio = pytest.importorskip("bvhio")
    root = bvhio.readAsHierarchy(str(path))
    layout = root.layout()
    result = []
    for frame in frames:
        root.loadPose(frame)
        result.append([list(joint.PositionWorld) for joint, _, _ in layout])
    return [joint.Name for joint, _, _ in layout], np.array(result)


@pytest.mark.parametrize(
    ("name", "frames"),
    [
        ("cmu_60_05_salsa_lead.bvh", [0, 5, 400, 1677]),
        ("cmu_05_03_modern_dance_cc.bvh", [0, 1, 100, 215]),
    ],
)
def test_forward_kinematics_matches_bvhio(name, frames):
    path = data.DATA_DIR / name
    bvh = read_bvh(path)
    names, reference = bvhio_world_positions(path, frames)
    ours = bvh_world_positions(bvh)[frames][:, [bvh.names.index(n) for n in names]]
    # bvhio lets root position channels replace the root OFFSET; we add them (see
    # dancebench.mocap.bvh). The CC root OFFSET is (0, 105.21, 0); the salsa root's is zero.
    ours = ours - bvh.offsets[0]
    size = np.ptp(ours[..., 1])
    # bvhio computes in float32 (glm), hence the tolerance: 1e-5 of the body's size.
    np.testing.assert_allclose(ours, reference, atol=1e-5 * size)
    assert np.abs(ours - reference).max() > 0  # a float32 result is never bit-equal


# --- malformed input: one line naming file, line and problem -------------------------------


def replace_line(text, number, new):
    lines = text.splitlines()
    lines[number - 1] = new
    return "\n".join(lines) + "\n"


def drop_lines_from(text, number):
    return "\n".join(text.splitlines()[: number - 1]) + "\n"


MALFORMED = {
    "truncated in the hierarchy": (drop_lines_from(TWO_BONE, 11), 10, "unexpected end"),
    "truncated motion": (drop_lines_from(TWO_BONE, 22), 22, "truncated file"),
    "too few values on a line": (replace_line(TWO_BONE, 20, "0 0 0 0 0 0 0 0"), 20, "expected 9"),
    "too many values on a line": (replace_line(TWO_BONE, 19, "0 " * 10), 19, "found 10"),
    "NaN": (replace_line(TWO_BONE, 21, "0 0 0 0 0 0 0 nan 0"), 21, "upper Xrotation"),
    "inf": (replace_line(TWO_BONE, 22, "0 -inf 0 0 0 0 0 0 0"), 22, "non-finite"),
    "not a number": (replace_line(TWO_BONE, 19, "0 0 0 0 zero 0 0 0 0"), 19, "not a number"),
    "missing MOTION": (drop_lines_from(TWO_BONE, 16), 15, "missing MOTION"),
    "zero frames": (replace_line(TWO_BONE, 17, "Frames: 0"), 17, "zero frames"),
    "Frame Time 0": (replace_line(TWO_BONE, 18, "Frame Time: 0"), 18, "must be > 0"),
    "Frame Time negative": (replace_line(TWO_BONE, 18, "Frame Time: -0.1"), 18, "must be > 0"),
    "more lines than frames": (TWO_BONE + "0 0 0 0 0 0 0 0 0\n", 23, "more motion lines"),
    "channel count mismatch": (
        replace_line(TWO_BONE, 9, "    CHANNELS 3 Zrotation Xrotation"),
        9,
        "declares 3",
    ),
    "unknown channel": (
        replace_line(TWO_BONE, 9, "    CHANNELS 3 Zrotation Xrotation Wrotation"),
        9,
        "unknown channel 'Wrotation'",
    ),
    "bad offset": (replace_line(TWO_BONE, 8, "    OFFSET 0 two 0"), 8, "OFFSET y"),
    "no HIERARCHY": (replace_line(TWO_BONE, 1, "HIERARCH"), 1, "HIERARCHY"),
    "unclosed joint": (replace_line(TWO_BONE, 13, ""), 16, "unexpected end of hierarchy"),
    "duplicate joint": (replace_line(TWO_BONE, 6, "  JOINT root"), 6, "duplicate joint"),
    "empty file": ("\n\n", 1, "empty file"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_raises_one_line_naming_file_and_line(tmp_path, case):
    text, line, problem = MALFORMED[case]
    path = write(tmp_path, text)
    with pytest.raises(MocapFormatError) as caught:
        read_bvh(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert problem in message
    assert "\n" not in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.bvh"]  # nothing written


def test_unreadable_files_raise_format_errors(tmp_path):
    with pytest.raises(MocapFormatError, match="missing.bvh: no such BVH file"):
        read_bvh(tmp_path / "missing.bvh")
    binary = tmp_path / "binary.bvh"
    binary.write_bytes(b"\xff\xfe\x00HIERARCHY")
    with pytest.raises(MocapFormatError, match="not a text BVH"):
        read_bvh(binary)


def test_header_frame_time_snaps_only_within_its_printed_precision(tmp_path):
    rates = {"0.008333": 120.0, "0.016667": 60.0, "0.0083": 1 / 0.0083, "0.01": 100.0}
    for text, rate in rates.items():
        bvh = read_bvh(write(tmp_path, replace_line(TWO_BONE, 18, f"Frame Time: {text}")))
        assert bvh.frame_rate == pytest.approx(rate, rel=1e-12), text


def test_joint_names_may_contain_spaces_and_braces_may_share_a_line(tmp_path):
    text = TWO_BONE.replace("JOINT upper\n  {", "JOINT upper arm {").replace(
        "End Site\n    {\n      OFFSET 0 1 0\n    }", "End Site { OFFSET 0 1 0 }"
    )
    bvh = read_bvh(write(tmp_path, text))
    assert bvh.names == ("root", "upper arm", "upper arm/end")
    np.testing.assert_allclose(bvh_world_positions(bvh), TWO_BONE_POSITIONS, atol=1e-12)


MIXED_ORDERS = """\
HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT arm
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.01
0 0 0 90 90 0 90 0 90
"""


def test_several_rotation_orders_in_one_file_and_mixed_line_endings(tmp_path):
    # As the cgspeed 3dsMax release: the body in Z Y X, the arms in Z X Y. By hand: the
    # root's Rz(90) Ry(90) takes +y to -x, so the arm joint is at (-1, 0, 0); the arm's own
    # Rz(90) Rx(0) Ry(90) takes -y to +x, which the root's turn takes to -z. Read in the root's
    # order, the arm's 90 0 90 would be Rz(90) Ry(0) Rx(90): another place.
    lines = MIXED_ORDERS.splitlines()
    mixed = "".join(line + ("\n" if k % 3 == 0 else "\r\n") for k, line in enumerate(lines))
    (tmp_path / "mixed.bvh").write_bytes(mixed.encode())
    for name, text in (("lf.bvh", MIXED_ORDERS), ("mixed.bvh", None)):
        if text is not None:
            write(tmp_path, text, name)
        positions = bvh_world_positions(read_bvh(tmp_path / name))
        np.testing.assert_allclose(positions[0], [[0, 0, 0], [-1, 0, 0], [-1, 0, -1]],
                                   atol=1e-12)  # fmt: skip
