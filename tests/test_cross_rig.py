"""One take on two rigs: CMU 05_20 on cgspeed's Motionbuilder-friendly rig and on the Daz
release's skeleton A (tests/data/, frame-aligned). The body model must see one dance.

The two rigs do not put joints in the same places: the Daz release is a retarget onto the
Daz figure's proportions (at equal body height its forearm is 0.26 m, cgspeed's 0.16 m,
whose LeftHand sits at the end of CMU's short radius bone), and its eyes are HEAD where
cgspeed has the middle of the head bone. So the label trajectories are compared as the
pipeline itself makes bodies comparable: every segment resized to common lengths (eq. 2,
:func:`dancebench.keyposes.adapt.resize_segments`), and each label's constant placement
offset (its median difference) allowed for.

That allowance is a constant in the body frame, and five labels stay beyond the issue's
30 mm: HEAD 34, LELB 38, RELB 34, LHND 72, RHND 67 mm. Measured, this is the Daz skeleton,
not the reading of either file (:func:`test_the_daz_release_turns_every_joint_as_cgspeed_does`):

- Every joint the labels use turns alike in both files: the Daz joint's world orientation is
  cgspeed's times a constant, to 0.7-1.8 deg on median over frames, best at lag 0 (one frame
  either way: the forearm's 1.0 deg becomes 1.7-1.8). Read with the wrong Euler order
  (cgspeed's Z Y X as Z X Y) the forearm's deviation is 55 deg, so both files' mixed
  rotation orders are read right. No other pairing of the two files' arm joints
  (LeftFingerBase, LeftHandIndex1, LThumb, lMid1, lIndex1, lThumb1, ...) brings an elbow or
  a wrist closer; only points that are no wrist do (mid(lForeArm, lHand): 60 mm). For HEAD
  the Daz head joint (the skull base) would give 19 mm, but it is no eye level: the
  arbitrary-unit Daz file is scaled by HEAD's height, and the dancer would come out 7 % too large.
- The retarget copied the joint rotations onto bones that point elsewhere in those joint
  frames: with that constant taken out, the Daz forearm (lForeArm -> lHand, OFFSET
  22.6 0.77 7.07, 17 deg off its X axis) is 19.8 deg from CMU's radius, the upper arm
  4.5 deg. The forearms of the two files are 19.7 deg apart on median over frames, as
  predicted. A constant offset in the body frame cannot absorb an angle that turns with the
  arm. Re-pointed along cgspeed's bones in the same joint frames (lengths and every rotation
  as released), the Daz arm labels come within 22-25 mm
  (:func:`test_the_arms_excess_is_the_daz_arm_bones_own_directions`).
- HEAD: the Daz eyes sit 8 units above and 8 in front of its head joint, where cgspeed's HEAD
  is on the head bone's axis; re-pointing the eyes too leaves 29 mm, the trunk chain CSH
  hangs from (25 mm). The Daz neck also has one joint for CMU's two: it follows cgspeed's
  Neck (0.9 deg), and Neck1's turn (36 deg on median) is folded into the Daz head joint.
"""

from dataclasses import replace
from functools import cache
from pathlib import Path

import bvh_variants as bv
import numpy as np
import pytest

from dancebench.keyposes.adapt import resize_segments
from dancebench.keyposes.synthesis import PARENT, segment_lengths
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.bvh import read_bvh
from dancebench.mocap.load import load_motion
from dancebench.mocap.skeleton_fk import bvh_local_motion
from dancebench.run.pipeline import DanceInputs, MeterOptions, prepare_dance

DATA = Path(__file__).parent / "data"
CGSPEED = DATA / "cmu_cgspeed_05_20_modern_dance.bvh"
DAZ = DATA / "cmu_daz_05_20_modern_dance.bvh"
MIRROR = {"L": "R", "R": "L"}


@cache
def motions():
    return load_motion(CGSPEED, trim_frames="auto"), load_motion(DAZ, trim_frames="auto")


def common_frames(a, b):
    """Body-frame points of both motions on the frames both kept (trimmed frames differ)."""
    start = max(a.trimmed_frames, b.trimmed_frames)
    n = min(a.n_frames + a.trimmed_frames, b.n_frames + b.trimmed_frames) - start
    pa, pb = to_body_frame(body_points(a)), to_body_frame(body_points(b))
    return ({k: v[start - a.trimmed_frames:][:n] for k, v in pa.items()},
            {k: v[start - b.trimmed_frames:][:n] for k, v in pb.items()})  # fmt: skip


def placement_free_distance(pa, pb) -> dict[str, float]:
    """Per label, median over frames [m] of the distance between the two after both are
    resized to the mean segment lengths and each label's constant offset is taken out."""
    la, lb = segment_lengths(pa), segment_lengths(pb)
    mean = {k: (la[k] + lb[k]) / 2 for k in PARENT}
    zeros = {k: np.zeros(len(v)) for k, v in pa.items()}
    ra, _ = resize_segments(pa, zeros, la, mean)
    rb, _ = resize_segments(pb, zeros, lb, mean)
    out = {}
    for label in ra:
        d = ra[label] - rb[label]
        out[label] = float(np.median(np.linalg.norm(d - np.median(d, axis=0), axis=1)))
    return out


def test_the_two_files_are_read_as_their_rigs():
    cg, daz = motions()
    assert (cg.rig.name, daz.rig.name) == ("cgspeed_mb", "daz_cmu")
    assert (cg.unit, daz.unit) == ("asf", "height")
    # cgspeed's T-pose frame 0; the Daz release ramps in from its rest pose over 5 frames
    assert (cg.trimmed_frames, daz.trimmed_frames) == (1, 5)
    assert cg.fps == daz.fps == 120.0


# Measured 9-26 mm for these; the elbows 34-38, HEAD 34 and the hands 67-72 mm are beyond
# the 30 mm the issue asks for: the Daz skeleton's own bone directions (module docstring).
WITHIN_30_MM = ("CHIP", "MSP", "CSH", "LSH", "RSH", "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK",
                "RANK", "LFOOT", "RFOOT")  # fmt: skip
LOOSER = {"HEAD": 0.040, "LELB": 0.045, "RELB": 0.045, "LHND": 0.080, "RHND": 0.080}


def test_same_label_trajectories_up_to_joint_placement():
    pa, pb = common_frames(*motions())
    distance = placement_free_distance(pa, pb)
    for label in WITHIN_30_MM:
        assert distance[label] <= 0.030, (label, distance[label])
    for label, tolerance in LOOSER.items():
        assert distance[label] <= tolerance, (label, distance[label])
    # The comparison can fail: the Daz dancer with left and right swapped is another dance.
    mirrored = {(MIRROR[k[0]] + k[1:] if k[0] in MIRROR else k): v for k, v in pb.items()}
    mirrored = {k: v * [1, -1, 1] for k, v in mirrored.items()}  # and reflected back
    swapped = placement_free_distance(pa, {k: mirrored[k] for k in pb})
    assert min(swapped[k] for k in ("LKNEE", "LANK", "LELB", "LHND")) > 0.040


# The joints behind the labels, cgspeed -> Daz.
SAME_JOINT = {
    "Hips": "hip", "Spine": "abdomen", "Spine1": "chest", "Neck": "neck", "Head": "head",
    "LeftShoulder": "lCollar", "LeftArm": "lShldr", "LeftForeArm": "lForeArm", "LeftHand": "lHand",
    "RightShoulder": "rCollar", "RightArm": "rShldr", "RightForeArm": "rForeArm",
    "RightHand": "rHand", "LeftUpLeg": "lThigh", "LeftLeg": "lShin", "LeftFoot": "lFoot",
    "RightUpLeg": "rThigh", "RightLeg": "rShin", "RightFoot": "rFoot",
}  # fmt: skip
DANCE_FRAMES = np.arange(6, 1090)  # past cgspeed's T-pose and the Daz ramp, room for lags


@cache
def world_rotations(path):
    """The file and each node's world orientation per frame (file axes), by node name."""
    bvh = read_bvh(path)
    _, local = bvh_local_motion(bvh)
    world = np.empty_like(local)
    for j, parent in enumerate(bvh.parents):
        world[j] = local[j] if parent < 0 else world[parent] @ local[j]
    return bvh, dict(zip(bvh.names, world, strict=True))


def rotation_angle(r):
    """Angle [deg] of rotation matrices (..., 3, 3)."""
    return np.degrees(np.arccos(np.clip((np.trace(r, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))


def relation(cg_world, daz_world, lag=0):
    """From a cgspeed joint's frame to the Daz joint's, per dance frame: its constant part (the
    rotation nearest the mean, by SVD) and each frame's deviation from it [deg]."""
    rel = np.swapaxes(cg_world[DANCE_FRAMES], -1, -2) @ daz_world[DANCE_FRAMES + lag]
    u, _, vt = np.linalg.svd(rel.mean(axis=0))
    constant = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    return constant, rotation_angle(constant.T @ rel)


def test_the_daz_release_turns_every_joint_as_cgspeed_does():
    """Both files are read right and aligned frame for frame: every joint behind a label has
    the same world orientation in both, up to a constant (measured 0.7-1.8 deg on median,
    10-85 deg with either file's Euler order misread), and no lag fits better than none."""
    _, cg = world_rotations(CGSPEED)
    _, daz = world_rotations(DAZ)
    for a, b in SAME_JOINT.items():
        assert np.median(relation(cg[a], daz[b])[1]) < 2.5, (a, b)
    misfit = {lag: sum(np.median(relation(cg[a], daz[b], lag)[1]) for a, b in SAME_JOINT.items())
              for lag in range(-3, 4)}  # fmt: skip
    assert min(misfit, key=misfit.get) == 0, misfit


# Daz arm bone (its child joint) -> its parent joint, and the cgspeed parent and child joints
ARM_BONES = {
    "lForeArm": ("lShldr", "LeftArm", "LeftForeArm"),
    "lHand": ("lForeArm", "LeftForeArm", "LeftHand"),
    "rForeArm": ("rShldr", "RightArm", "RightForeArm"),
    "rHand": ("rForeArm", "RightForeArm", "RightHand"),
}


def test_the_arms_excess_is_the_daz_arm_bones_own_directions(tmp_path):
    """The Daz file with its four arm bones pointing, in their joints' frames, where cgspeed's
    do (each bone's length and every rotation as released): the elbows and hands come within
    30 mm (measured 22-25 mm; 34-72 as released). So what the looser bounds above allow for
    is where the Daz skeleton puts its elbows and wrists, not a misread or mismatched joint.
    """
    cg_bvh, cg = world_rotations(CGSPEED)
    _, daz = world_rotations(DAZ)
    clip = bv.read(DAZ)
    offsets = clip.offsets.copy()
    for child, (parent, cg_parent, cg_child) in ARM_BONES.items():
        constant, _ = relation(cg[cg_parent], daz[parent])
        along = cg_bvh.offsets[cg_bvh.names.index(cg_child)]
        j = clip.names.index(child)
        if child.endswith("Hand"):  # the forearm: 19.8 deg between the two in the elbow's frame
            turned = constant @ offsets[j]
            cos = along @ turned / np.linalg.norm(along) / np.linalg.norm(turned)
            assert np.degrees(np.arccos(cos)) == pytest.approx(19.8, abs=0.5)
        offsets[j] = np.linalg.norm(offsets[j]) * constant.T @ (along / np.linalg.norm(along))
    repointed = load_motion(bv.write(replace(clip, offsets=offsets), tmp_path / "daz.bvh"),
                            trim_frames="auto")  # fmt: skip
    released = placement_free_distance(*common_frames(*motions()))
    distance = placement_free_distance(*common_frames(motions()[0], repointed))
    for label in ("LELB", "RELB", "LHND", "RHND"):
        assert released[label] > 0.030 >= distance[label], (label, distance[label])
    for label in WITHIN_30_MM:  # nothing else moved
        assert distance[label] == pytest.approx(released[label], abs=0.002), label


def test_the_same_meter_is_estimated_from_both_rigs():
    """The motion tempo estimate (dancebench.meter.tempo) reads the same beat from both rigs:
    within 3 %, the issue-23 agreement of two estimates of one dance (measured: 58.8 and
    59.6 bpm; a free modern dance, whose velocity lines are broad)."""
    from dancebench.meter.tempo import estimate_meter

    cg, daz = (estimate_meter(m) for m in motions())
    assert daz.bpm == pytest.approx(cg.bpm, rel=0.03)
    beats_apart = (daz.offset_s - cg.offset_s) * cg.bpm / 60.0
    assert abs(beats_apart - round(beats_apart)) < 0.1  # the same beat phase, to 0.1 beat


@pytest.mark.parametrize("seed", [0, 1])
def test_table_1_adapted_totals_agree_at_the_estimated_meter(seed):
    """Table 1 of the paper's dance from either rig, each at its own estimated meter: mean
    adapted totals within 15 % (measured 2466 / 2766 mm at seed 0: the two estimates, 1.4 %
    apart, drift apart by a fraction of a beat over the clip, and sample other frames; on
    one grid they agree closer, below)."""
    totals = []
    for path in (CGSPEED, DAZ):
        dance = prepare_dance(DanceInputs(mocap=path, dance="paper", seed=seed))
        totals.append(np.mean([row["adapted"]["total"] for row in dance.table]))
    assert totals[1] == pytest.approx(totals[0], rel=0.15)


def test_table_1_legs_agree_under_one_meter():
    # On one fixed grid the legs agree closely too (within 10 %).
    legs = []
    for path in (CGSPEED, DAZ):
        dance = prepare_dance(DanceInputs(mocap=path, meter=MeterOptions(bpm=60.0), dance="paper"))
        legs.append(np.mean([row["adapted"]["legs"] for row in dance.table]))
    assert legs[1] == pytest.approx(legs[0], rel=0.10)
