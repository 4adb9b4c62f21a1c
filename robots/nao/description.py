"""NAO H25 V5 as data: kinematic tree, limits, inertials and our own collision primitives.

This module is the single source of truth for the robot. The URDF that PyBullet and DART load,
the MuJoCo model and the numpy forward kinematics in :mod:`dancebench.robots.nao.kinematics` are all
generated from these tables.

Frames: every link frame is its parent joint's frame (URDF convention). The root link is
``torso``; with all joints at zero the torso frame has x forward, y to the robot's left, z up.
Lengths in metres, angles in radians, masses in kilograms, inertias in kg m^2 about the centre
of mass, in the link frame.

Where the figures come from
---------------------------
- Joint names, parent/child links, origins, axes and position/velocity/effort limits, link
  masses, centres of mass and inertia tensors: the vendor-derived URDF ``nao.urdf`` (robot
  "NaoH25V50") in the ``qibullet`` 1.4.6 wheel (Apache-2.0), file
  ``qibullet/robot_data/nao.urdf``. Copied as numbers; ``tests/test_robot_model.py`` checks
  them against that file at test time.
- The link lengths agree with Aldebaran's published NAO H25 V5 link table
  (NeckOffsetZ 126.5 mm, ShoulderOffsetY 98, ShoulderOffsetZ 100, UpperArmLength 105,
  ElbowOffsetY 15, LowerArmLength 55.95, HandOffsetX 57.75, HipOffsetY 50, HipOffsetZ 85,
  ThighLength 100, TibiaLength 102.9, FootHeight 45.11). FootHeight: the URDF's 45.11 mm is
  used; Aldebaran's V3.3+ page says 45.19 mm.
- Dropped from the vendor file: the 16 finger joints (all mimic LHand/RHand, 2 mg links; total
  0.032 g), the 0-kg sensor frames and the massless ``base_link``. Total mass 5.305354 kg
  against the vendor's 5.305402 kg.
- Collision geometry: our own capsules (trunk and limbs), one sphere (the head) and two boxes
  (the feet), sized to the links' documented lengths (the vendor meshes are under a licence
  that forbids copying or adapting them); NAOqi's own self-collision avoidance models the
  shells with spheres and capsules too. Every engine gets the same solids as native
  primitives: PyBullet's URDF capsule and MuJoCo's capsule geom; DART, whose URDF parser has
  no capsule and whose FCL detector no CapsuleShape, gets the same solid as a cylinder with a
  sphere at each end. No bare cylinders: the engines disagree on cylinder contacts (on 300
  random poses, 2 had different colliding pairs and depths differed by up to 30 mm). The
  zero-offset intermediate links (Neck, Pelvis, Hip, Shoulder, Elbow, AnklePitch, gripper)
  carry no geometry so that no false grandparent contacts appear. Each foot is a box whose
  bottom face is the sole plane (z = -FootHeight in the ankle frame), the sole outline
  of the ROS nao_apps footstep planner's clipping (x -47...+110 mm, y -38...+50 mm).
"""

from __future__ import annotations

from dancebench.robots.model import FixedFrame, Inertial, Joint, Provenance, RobotModel, Shape

ROOT_LINK = "torso"

# The hip yaw-pitch joints are one motor on the real robot: RHipYawPitch copies LHipYawPitch.
MIMIC = {"RHipYawPitch": "LHipYawPitch"}

FOOT_HEIGHT = 0.04511  # [m] ankle joint to sole, from the vendor URDF (see module docstring)

JOINTS = (
    Joint(
        "HeadYaw",
        parent="torso",
        child="Neck",
        origin=(0.0, 0.0, 0.1265),
        axis=(0.0, 0.0, 1.0),
        lower=-2.08567,
        upper=2.08567,
        velocity=8.26797,
        effort=1.547,
    ),
    Joint(
        "HeadPitch",
        parent="Neck",
        child="Head",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 1.0, 0.0),
        lower=-0.671952,
        upper=0.514872,
        velocity=7.19407,
        effort=1.532,
    ),
    Joint(
        "LShoulderPitch",
        parent="torso",
        child="LShoulder",
        origin=(0.0, 0.098, 0.1),
        axis=(0.0, 1.0, 0.0),
        lower=-2.08567,
        upper=2.08567,
        velocity=8.26797,
        effort=1.329,
    ),
    Joint(
        "LShoulderRoll",
        parent="LShoulder",
        child="LBicep",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 0.0, 1.0),
        lower=-0.314159,
        upper=1.32645,
        velocity=7.19407,
        effort=1.7835,
    ),
    Joint(
        "LElbowYaw",
        parent="LBicep",
        child="LElbow",
        origin=(0.105, 0.015, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-2.08567,
        upper=2.08567,
        velocity=8.26797,
        effort=1.547,
    ),
    Joint(
        "LElbowRoll",
        parent="LElbow",
        child="LForeArm",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 0.0, 1.0),
        lower=-1.54462,
        upper=-0.0349066,
        velocity=7.19407,
        effort=1.532,
    ),
    Joint(
        "LWristYaw",
        parent="LForeArm",
        child="l_wrist",
        origin=(0.05595, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-1.82387,
        upper=1.82387,
        velocity=24.6229,
        effort=0.4075,
    ),
    Joint(
        "LHand",
        parent="l_wrist",
        child="l_gripper",
        origin=(0.05775, 0.0, -0.01231),
        axis=(1.0, 0.0, 0.0),
        lower=0.0,
        upper=1.0,
        velocity=8.33,
        effort=0.292,
    ),
    Joint(
        "RShoulderPitch",
        parent="torso",
        child="RShoulder",
        origin=(0.0, -0.098, 0.1),
        axis=(0.0, 1.0, 0.0),
        lower=-2.08567,
        upper=2.08567,
        velocity=8.26797,
        effort=1.329,
    ),
    Joint(
        "RShoulderRoll",
        parent="RShoulder",
        child="RBicep",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 0.0, 1.0),
        lower=-1.32645,
        upper=0.314159,
        velocity=7.19407,
        effort=1.783,
    ),
    Joint(
        "RElbowYaw",
        parent="RBicep",
        child="RElbow",
        origin=(0.105, -0.015, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-2.08567,
        upper=2.08567,
        velocity=8.26797,
        effort=1.547,
    ),
    Joint(
        "RElbowRoll",
        parent="RElbow",
        child="RForeArm",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 0.0, 1.0),
        lower=0.0349066,
        upper=1.54462,
        velocity=7.19407,
        effort=1.532,
    ),
    Joint(
        "RWristYaw",
        parent="RForeArm",
        child="r_wrist",
        origin=(0.05595, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-1.82387,
        upper=1.82387,
        velocity=24.6229,
        effort=0.4075,
    ),
    Joint(
        "RHand",
        parent="r_wrist",
        child="r_gripper",
        origin=(0.05775, 0.0, -0.01213),
        axis=(1.0, 0.0, 0.0),
        lower=0.0,
        upper=1.0,
        velocity=8.33,
        effort=0.292,
    ),
    Joint(
        "LHipYawPitch",
        parent="torso",
        child="LPelvis",
        origin=(0.0, 0.05, -0.085),
        axis=(0.0, 0.707106, -0.707106),
        lower=-1.14529,
        upper=0.740718,
        velocity=4.16174,
        effort=3.348,
    ),
    Joint(
        "LHipRoll",
        parent="LPelvis",
        child="LHip",
        origin=(0.0, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-0.379435,
        upper=0.79046,
        velocity=4.16174,
        effort=3.348,
    ),
    Joint(
        "LHipPitch",
        parent="LHip",
        child="LThigh",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 1.0, 0.0),
        lower=-1.53589,
        upper=0.48398,
        velocity=6.40239,
        effort=3.023,
    ),
    Joint(
        "LKneePitch",
        parent="LThigh",
        child="LTibia",
        origin=(0.0, 0.0, -0.1),
        axis=(0.0, 1.0, 0.0),
        lower=-0.0923279,
        upper=2.11255,
        velocity=6.40239,
        effort=3.023,
    ),
    Joint(
        "LAnklePitch",
        parent="LTibia",
        child="LAnklePitch",
        origin=(0.0, 0.0, -0.1029),
        axis=(0.0, 1.0, 0.0),
        lower=-1.18944,
        upper=0.922581,
        velocity=6.40239,
        effort=3.023,
    ),
    Joint(
        "LAnkleRoll",
        parent="LAnklePitch",
        child="l_ankle",
        origin=(0.0, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-0.397761,
        upper=0.768992,
        velocity=4.16174,
        effort=3.348,
    ),
    Joint(
        "RHipYawPitch",
        parent="torso",
        child="RPelvis",
        origin=(0.0, -0.05, -0.085),
        axis=(0.0, 0.707106, 0.707106),
        lower=-1.14529,
        upper=0.740718,
        velocity=4.16174,
        effort=3.348,
    ),
    Joint(
        "RHipRoll",
        parent="RPelvis",
        child="RHip",
        origin=(0.0, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-0.79046,
        upper=0.379435,
        velocity=4.16174,
        effort=3.348,
    ),
    Joint(
        "RHipPitch",
        parent="RHip",
        child="RThigh",
        origin=(0.0, 0.0, 0.0),
        axis=(0.0, 1.0, 0.0),
        lower=-1.53589,
        upper=0.48398,
        velocity=6.40239,
        effort=3.0226,
    ),
    Joint(
        "RKneePitch",
        parent="RThigh",
        child="RTibia",
        origin=(0.0, 0.0, -0.1),
        axis=(0.0, 1.0, 0.0),
        lower=-0.0923279,
        upper=2.11255,
        velocity=6.40239,
        effort=3.0226,
    ),
    Joint(
        "RAnklePitch",
        parent="RTibia",
        child="RAnklePitch",
        origin=(0.0, 0.0, -0.1029),
        axis=(0.0, 1.0, 0.0),
        lower=-1.1863,
        upper=0.932006,
        velocity=6.40239,
        effort=3.0226,
    ),
    Joint(
        "RAnkleRoll",
        parent="RAnklePitch",
        child="r_ankle",
        origin=(0.0, 0.0, 0.0),
        axis=(1.0, 0.0, 0.0),
        lower=-0.768992,
        upper=0.397761,
        velocity=4.16174,
        effort=3.348,
    ),
)

INERTIALS = {
    "torso": Inertial(
        1.04956,
        (-0.00413, 0.0, 0.04342),
        (0.00308361, 1.43116e-05, -3.30211e-05, 0.0028835, -2.70793e-05, 0.0015924),
    ),
    "Neck": Inertial(
        0.07842,
        (-1e-05, 0.0, -0.02742),
        (1.60324e-05, 1.57e-09, 3.16276e-09, 1.70394e-05, -5.295e-08, 5.53372e-06),
    ),
    "Head": Inertial(
        0.60533,
        (-0.00112, 0.0, 0.05258),
        (0.000957766, 8.78814e-06, 5.33702e-06, 0.000816836, -2.99579e-05, 0.000984976),
    ),
    "LShoulder": Inertial(
        0.09304,
        (-0.00165, -0.02663, 0.00014),
        (1.83025e-05, 2.06011e-06, 1.88776e-09, 1.39005e-05, -3.66592e-07, 2.01862e-05),
    ),
    "LBicep": Inertial(
        0.15777,
        (0.02455, 0.00563, 0.0033),
        (8.7181e-05, -2.53381e-05, -1.4213e-05, 0.000274712, 4.71439e-07, 0.000241812),
    ),
    "LElbow": Inertial(
        0.06483,
        (-0.02744, 0.0, -0.00014),
        (5.59588e-06, 4.21e-09, 2.92241e-07, 2.66179e-05, -1.84e-09, 2.76294e-05),
    ),
    "LForeArm": Inertial(
        0.07761,
        (0.02556, 0.00281, 0.00076),
        (2.46746e-05, 3.23152e-06, 1.58221e-06, 3.83837e-05, 1.39194e-07, 3.59708e-05),
    ),
    "l_wrist": Inertial(
        0.18533,
        (0.03434, -0.00088, 0.00308),
        (6.86477e-05, 1.15465e-07, -2.87254e-06, 0.000135756, 2.67539e-06, 0.000133228),
    ),
    "l_gripper": Inertial(2e-06, (0.0, 0.0, 0.0), (1.1e-09, 0, 0, 1.1e-09, 0, 1.1e-09)),
    "RShoulder": Inertial(
        0.09304,
        (-0.00165, 0.02663, 0.00014),
        (1.83025e-05, -2.06011e-06, 1.88776e-09, 1.39005e-05, 3.66592e-07, 2.01862e-05),
    ),
    "RBicep": Inertial(
        0.15777,
        (0.02455, -0.00563, 0.0033),
        (0.000103401, 5.48849e-05, -1.32643e-05, 0.00027077, 9.16707e-06, 0.000254529),
    ),
    "RElbow": Inertial(
        0.06483,
        (-0.02744, 0.0, -0.00014),
        (5.59588e-06, 4.21e-09, 2.92241e-07, 2.66179e-05, -1.84e-09, 2.76294e-05),
    ),
    "RForeArm": Inertial(
        0.07761,
        (0.02556, -0.00281, 0.00076),
        (2.47331e-05, -3.2418e-06, 9.06451e-07, 3.84719e-05, -1.38804e-07, 3.59319e-05),
    ),
    "r_wrist": Inertial(
        0.18533,
        (0.03434, 0.00088, 0.00308),
        (6.86477e-05, 1.13165e-05, -2.87254e-06, 0.000135756, 3.68003e-06, 0.000133228),
    ),
    "r_gripper": Inertial(2e-06, (0.0, 0.0, 0.0), (1.1e-09, 0, 0, 1.1e-09, 0, 1.1e-09)),
    "LPelvis": Inertial(
        0.06981,
        (-0.00781, -0.01114, 0.02661),
        (2.3407e-05, 1.07922e-06, -1.76003e-06, 4.76355e-05, 2.76058e-06, 4.97021e-05),
    ),
    "LHip": Inertial(
        0.14053,
        (-0.01549, 0.00029, -0.00515),
        (2.38445e-05, -6.53605e-07, 7.12893e-06, 6.08246e-05, -2.14072e-07, 5.43691e-05),
    ),
    "LThigh": Inertial(
        0.38968,
        (0.00138, 0.00221, -0.05373),
        (0.000509844, 2.11296e-06, 5.64129e-05, 0.000465358, -7.91029e-06, 0.000301098),
    ),
    "LTibia": Inertial(
        0.30142,
        (0.00453, 0.00225, -0.04936),
        (0.000446171, 3.70584e-06, -3.09008e-05, 0.000388084, 6.01953e-06, 0.000185516),
    ),
    "LAnklePitch": Inertial(
        0.13416,
        (0.00045, 0.00029, 0.00685),
        (3.22034e-05, -8.83212e-09, 4.27549e-06, 6.7943e-05, 2.84849e-07, 5.48269e-05),
    ),
    "l_ankle": Inertial(
        0.17184,
        (0.02542, 0.0033, -0.03239),
        (8.72911e-05, 8.71925e-06, -2.10563e-06, 0.000353024, 3.73459e-07, 0.000412846),
    ),
    "RPelvis": Inertial(
        0.06981,
        (-0.00781, 0.01114, 0.02661),
        (3.18766e-05, -1.07152e-06, -1.77295e-06, 5.18361e-05, -7.00664e-06, 5.39657e-05),
    ),
    "RHip": Inertial(
        0.14053,
        (-0.01549, -0.00029, -0.00515),
        (2.38475e-05, 6.12085e-07, 7.10235e-06, 6.0824e-05, 2.12392e-07, 5.43727e-05),
    ),
    "RThigh": Inertial(
        0.38968,
        (0.00138, -0.00221, -0.05373),
        (0.000510607, -2.02799e-06, 5.69893e-05, 0.0004665, 7.09563e-06, 0.000301333),
    ),
    "RTibia": Inertial(
        0.30142,
        (0.00453, -0.00225, -0.04936),
        (0.000446921, -3.96872e-06, -3.94009e-05, 0.000387711, -5.00034e-06, 0.000183741),
    ),
    "RAnklePitch": Inertial(
        0.13416,
        (0.00045, -0.00029, 0.00685),
        (3.22017e-05, 4.68321e-08, 4.28821e-06, 6.79885e-05, -2.71089e-07, 5.48747e-05),
    ),
    "r_ankle": Inertial(
        0.17184,
        (0.02542, -0.0033, -0.03239),
        (8.71513e-05, -8.53992e-06, -2.35184e-06, 0.000352156, -4.81708e-07, 0.000412125),
    ),
}

# Sole frames, as the vendor's LLeg/RLeg effector frames (``l_sole``/``r_sole``).
FIXED_FRAMES = (
    FixedFrame("LSole", "l_ankle", (0.0, 0.0, -FOOT_HEIGHT)),
    FixedFrame("RSole", "r_ankle", (0.0, 0.0, -FOOT_HEIGHT)),
)

# Foot box: the sole outline of NAO's foot around the ankle, x -47...+110 mm, y -38...+50 mm
# for the left foot (inner side negative; mirrored for the right), so the soles stand 24 mm
# apart in the neutral pose (HipOffsetY 50 mm each side); 20 mm thick, its bottom face exactly
# on the sole plane. A box, not a rounded shape: four flat corners stand still on the floor in
# all three engines, where a rounded sole rocks (and the support polygon is the box's face).
_FOOT_BACK, _FOOT_FRONT, _FOOT_INNER, _FOOT_OUTER, _FOOT_THICK = 0.047, 0.110, 0.038, 0.050, 0.020


def _foot(side: float) -> Shape:
    """The foot box of the left (``side`` = +1) or right (-1) ankle-roll link."""
    return Shape(
        "box",
        (_FOOT_BACK + _FOOT_FRONT, _FOOT_INNER + _FOOT_OUTER, _FOOT_THICK),
        ((_FOOT_FRONT - _FOOT_BACK) / 2, side * (_FOOT_OUTER - _FOOT_INNER) / 2,
         -FOOT_HEIGHT + _FOOT_THICK / 2),
    )  # fmt: skip


#: Corners of each sole (its foot box's bottom face) in its ankle-roll link frame [m]: the
#: support polygon of a foot flat on the floor. ``SOLE_CORNERS`` is the left foot's.
SOLE_CORNERS_OF = {
    link: tuple((x, side * y, -FOOT_HEIGHT) for x in (-_FOOT_BACK, _FOOT_FRONT)
                for y in (-_FOOT_INNER, _FOOT_OUTER))  # fmt: skip
    for link, side in (("l_ankle", 1.0), ("r_ankle", -1.0))
}
SOLE_CORNERS = SOLE_CORNERS_OF["l_ankle"]

# Our own primitives (see module docstring), rounded like NAO's shells: capsules along the
# limbs and the trunk, a sphere for the head, boxes only for the feet. Sizes from NAO's
# documented link lengths (module docstring; robots/nao/README.md): each limb capsule spans its
# segment short of the joints (so neighbours do not meet at the joint) with a radius of half
# the limb's documented width. Arms and legs are mirrored in y.
GEOMETRY: dict[str, tuple[Shape, ...]] = {
    # trunk: 100 mm across, from 47.5 mm under to 117.5 mm over the torso origin
    "torso": (Shape("capsule", (0.050, 0.065), (-0.005, 0.0, 0.035), "z"),),
    "Head": (Shape("sphere", (0.060,), (0.0, 0.0, 0.058)),),
    # UpperArmLength 105 mm: 48 mm thick, from the shoulder to 6 mm short of the elbow
    "LBicep": (Shape("capsule", (0.024, 0.051), (0.0495, 0.008, 0.0), "x"),),
    "RBicep": (Shape("capsule", (0.024, 0.051), (0.0495, -0.008, 0.0), "x"),),
    # LowerArmLength 55.95 mm: 44 mm thick
    "LForeArm": (Shape("capsule", (0.022, 0.011), (0.028, 0.0, 0.0), "x"),),
    "RForeArm": (Shape("capsule", (0.022, 0.011), (0.028, 0.0, 0.0), "x"),),
    # HandOffsetX 57.75 mm plus the fingers: 40 mm thick, 78 mm long
    "l_wrist": (Shape("capsule", (0.020, 0.038), (0.039, 0.0, -0.004), "x"),),
    "r_wrist": (Shape("capsule", (0.020, 0.038), (0.039, 0.0, -0.004), "x"),),
    # ThighLength 100 mm: 56 mm thick, 7 mm clear of hip and knee
    "LThigh": (Shape("capsule", (0.028, 0.030), (0.0, 0.0, -0.050), "z"),),
    "RThigh": (Shape("capsule", (0.028, 0.030), (0.0, 0.0, -0.050), "z"),),
    # TibiaLength 102.9 mm: 52 mm thick
    "LTibia": (Shape("capsule", (0.026, 0.034), (0.0, 0.0, -0.050), "z"),),
    "RTibia": (Shape("capsule", (0.026, 0.034), (0.0, 0.0, -0.050), "z"),),
    "l_ankle": (_foot(1.0),),
    "r_ankle": (_foot(-1.0),),
}


#: NAO as one :class:`~dancebench.robots.model.RobotModel` (the tables above).
MODEL = RobotModel(
    name="nao",
    title="NAO H25 V5",
    urdf_name="nao_h25_v5_dancebench",
    root_link=ROOT_LINK,
    joints=JOINTS,
    inertials=INERTIALS,
    geometry=GEOMETRY,
    fixed_frames=FIXED_FRAMES,
    feet=("l_ankle", "r_ankle"),
    sole_corners=SOLE_CORNERS_OF,
    provenance=Provenance(
        licence="Apache-2.0",
        package="qibullet",
        version="1.4.6",
        file="qibullet/robot_data/nao.urdf",
        sha256="c0c1c7d5463af1fdc8e32ce34bdb5d232e64b0bfd4a64f63db140f8fa8bfa3b1",
    ),
    mimic=MIMIC,
    # the body-model labels (robots/nao/labels.py): joint frames, and the foot point 100 mm
    # ahead of the ankle on the sole
    labels={
        "HEAD": ("Head", (0.0, 0.0, 0.0)),
        **{f"{s}SH": (f"{s}Shoulder", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}ELB": (f"{s}Elbow", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}HND": (f"{s.lower()}_wrist", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}HIP": (f"{s}Pelvis", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}KNEE": (f"{s}Tibia", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}ANK": (f"{s}AnklePitch", (0.0, 0.0, 0.0)) for s in "LR"},
        **{f"{s}FOOT": (f"{s.lower()}_ankle", (0.100, 0.0, -FOOT_HEIGHT)) for s in "LR"},
    },
)
