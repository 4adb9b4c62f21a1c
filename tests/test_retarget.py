"""Retargeting (eqs. 6-15): round trips on NAO's own geometry and an engine's kinematics.

Measured on 20000 random in-limit configurations (seed 1), worst |extracted - given|:
arms (|ElbowRoll| > 0.1 rad) 4e-15 rad; legs with HipYawPitch = 0 and AnkleRoll = 0
1.5e-14 rad; legs with HipYawPitch anywhere in its range 3.9e-10 rad (2.1e-9 rad with both
knees within 0.01 rad of straight, where only the feet fix the legs' planes). The thresholds
below leave margin over those numbers, not slack for a wrong model.
"""

from __future__ import annotations

import numpy as np
import pytest

from dancebench import backends
from dancebench.common.errors import RetargetError
from dancebench.retarget.analytic import REQUIRED_LABELS, RETARGETED_JOINTS, nao_angles
from dancebench.robots import nao
from dancebench.robots.nao.labels import FOOT_POINT, ROBOT_LABELS, robot_points

N = 20000
ARM_JOINTS = [j for j in RETARGETED_JOINTS if "Shoulder" in j or "Elbow" in j]
LEG_JOINTS = [j for j in RETARGETED_JOINTS if j not in ARM_JOINTS]
NOT_RETARGETED = [j for j in nao.JOINT_NAMES if j not in RETARGETED_JOINTS]
AVAILABLE = [name for name, reason in backends.available().items() if reason is None]


def configurations(n=N, seed=1, *, hip_yaw_pitch=True, knee=None):
    """In-limit angles of the retargeted joints; AnkleRoll, head, wrists and hands at 0."""
    q = nao.sample_configurations(n, seed)
    for name in NOT_RETARGETED:
        q[name] = np.zeros(n)
    if not hip_yaw_pitch:
        q["LHipYawPitch"] = q["RHipYawPitch"] = np.zeros(n)
    if knee is not None:
        rng = np.random.default_rng(seed + 1)
        for side in "LR":
            q[f"{side}KneePitch"] = rng.uniform(*knee, n)
    return q


def worst_error(q, joints):
    out = nao_angles(robot_points(q))
    return max(float(np.abs(out[j] - q[j]).max()) for j in joints)


def test_arm_round_trip_is_exact_away_from_the_straight_elbow():
    q = configurations()
    keep = (np.abs(q["LElbowRoll"]) > 0.1) & (np.abs(q["RElbowRoll"]) > 0.1)
    q = {name: value[keep] for name, value in q.items()}
    assert keep.sum() > 0.9 * N
    assert worst_error(q, ARM_JOINTS) < 1e-9


def test_leg_round_trip_is_exact_with_zero_hip_yaw_pitch():
    assert worst_error(configurations(hip_yaw_pitch=False), LEG_JOINTS) < 1e-9


def test_leg_round_trip_with_hip_yaw_pitch_stays_within_the_measured_bound():
    # HipYawPitch comes from the legs' bending planes; measured worst 4e-10 rad.
    assert worst_error(configurations(), LEG_JOINTS) < 1e-8


def test_hip_yaw_pitch_is_recovered_on_straight_legs_from_the_feet():
    # No knee bend: only the ankle->ball line fixes the plane (measured worst 2.5e-9 rad).
    q = configurations(knee=(-0.01, 0.01))
    assert worst_error(q, LEG_JOINTS) < 1e-7


def test_points_are_reproduced_even_where_elbow_yaw_is_singular():
    q = configurations(5000, seed=4)
    q["LElbowRoll"][:2500] = -1e-12  # straight elbows: ElbowYaw has no effect on the points
    q["RElbowRoll"][:2500] = 1e-12
    points = robot_points(q)
    again = robot_points(nao_angles(points))
    assert max(float(np.abs(again[k] - points[k]).max()) for k in ROBOT_LABELS) < 1e-9
    assert np.all(nao_angles(points)["LElbowYaw"][:2500] == 0.0)


def test_output_has_every_joint_and_one_hip_yaw_pitch():
    rng = np.random.default_rng(5)
    human = {label: rng.normal(size=(50, 3)) for label in REQUIRED_LABELS}
    out = nao_angles(human)
    assert set(out) == set(nao.JOINT_NAMES)
    assert all(out[j].shape == (50,) and np.isfinite(out[j]).all() for j in RETARGETED_JOINTS)
    np.testing.assert_array_equal(out["LHipYawPitch"], out["RHipYawPitch"])
    for name in NOT_RETARGETED:
        np.testing.assert_array_equal(out[name], 0.0)


def test_extraction_does_not_depend_on_the_input_frame():
    # Only differences of points enter, through the body frames of eqs. 6 and 10.
    q = configurations(2000, seed=6)
    points = robot_points(q)
    rotation, _ = np.linalg.qr(np.random.default_rng(7).normal(size=(3, 3)))
    rotation *= np.sign(np.linalg.det(rotation))
    moved = {k: p @ rotation.T + [3.0, -2.0, 0.5] for k, p in points.items()}
    a, b = nao_angles(points), nao_angles(moved)
    assert max(float(np.abs(a[j] - b[j]).max()) for j in RETARGETED_JOINTS) < 1e-9


def test_sign_conventions_on_hand_made_poses():
    # Left arm hanging down: +90 deg ShoulderPitch on NAO (eq. 7 as printed gives -90).
    q = {"LShoulderPitch": np.pi / 2, "LShoulderRoll": 0.3, "LElbowRoll": -0.5}
    points = robot_points(q)
    np.testing.assert_allclose(
        points["LELB"][0, 2],
        0.1 - np.hypot(0.105, 0.015) * np.cos(0.3 + np.arctan2(0.015, 0.105)),
        atol=1e-12,
    )
    out = nao_angles(points)
    for name, value in q.items():
        assert out[name][0] == pytest.approx(value, abs=1e-12)
    # The shoulder->elbow line is 8.1 deg off the arm axis (ElbowOffsetY): with the line
    # straight along the shoulder line, ShoulderRoll is 90 - 8.1 deg, not 90 (eq. 8).
    sideways = dict(points)
    sideways["LELB"] = points["LSH"] + [0.0, 0.1, 0.0]
    sideways["LHND"] = sideways["LELB"] + [0.05, 0.0, 0.0]
    roll = nao_angles(sideways)["LShoulderRoll"][0]
    assert roll == pytest.approx(np.pi / 2 - np.arctan2(0.015, 0.105), abs=1e-12)


def test_missing_labels_and_bad_shapes_are_user_errors():
    points = robot_points({})
    with pytest.raises(RetargetError, match="missing: LFOOT"):
        nao_angles({k: v for k, v in points.items() if k != "LFOOT"})
    with pytest.raises(RetargetError, match="shape"):
        nao_angles({**points, "LELB": np.zeros((2, 3))})


def test_neutral_points_are_nao_dimensions():
    p = {k: v[0] for k, v in robot_points({}).items()}
    np.testing.assert_allclose(p["LSH"], [0.0, 0.098, 0.1])
    np.testing.assert_allclose(p["RHND"], [0.105 + 0.05595, -0.098 - 0.015, 0.1])
    np.testing.assert_allclose(p["CHIP"], [0.0, 0.0, -0.085])
    np.testing.assert_allclose(p["LANK"], [0.0, 0.05, -0.085 - 0.1 - 0.1029])
    np.testing.assert_allclose(p["LFOOT"], p["LANK"] + FOOT_POINT)


@pytest.fixture(scope="module", params=AVAILABLE)
def engine(request):
    instance = backends.make(request.param)
    yield instance
    instance.close()


def test_robot_points_match_an_engine(engine):
    q = nao.sample_configurations(40, seed=8)
    ours = robot_points(q)
    frame_of = {"HEAD": "HeadPitch", "LSH": "LShoulderPitch", "RSH": "RShoulderPitch",
                "LELB": "LElbowYaw", "RELB": "RElbowYaw", "LHND": "LWristYaw",
                "RHND": "RWristYaw", "LHIP": "LHipYawPitch", "RHIP": "RHipYawPitch",
                "LKNEE": "LKneePitch", "RKNEE": "RKneePitch", "LANK": "LAnklePitch",
                "RANK": "RAnklePitch"}  # fmt: skip
    worst = 0.0
    for k in range(40):
        engine.set_joint_positions({j: v[k] for j, v in q.items()})
        frames = engine.frame_positions()
        for label, frame in frame_of.items():
            worst = max(worst, float(np.abs(frames[frame] - ours[label][k]).max()))
        for side in "LR":
            # The ball point lies in the engine's sole plane, 100 mm from the sole frame.
            sole, ankle = frames[f"{side}Sole"], frames[f"{side}AnkleRoll"]
            down = (sole - ankle) / np.linalg.norm(sole - ankle)
            offset = ours[f"{side}FOOT"][k] - sole
            worst = max(worst, abs(float(offset @ down)), abs(np.linalg.norm(offset) - 0.1))
    assert worst < 1e-5, f"{engine.name}: {worst * 1e3:.6f} mm"


def test_a_thigh_raised_behind_takes_the_solution_nearer_nao_ranges():
    # Thigh 45 deg behind and above the hip, knee straight: (HipRoll, HipPitch) = (pi, 45 deg)
    # and (0, 135 deg) both point it there; only the second clamps to a thigh behind the body.
    points = {k: v.copy() for k, v in robot_points({}).items()}
    back_up = 0.1 * np.array([-np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    points["LKNEE"] = points["LHIP"] + back_up
    points["LANK"] = points["LKNEE"] + 1.029 * back_up
    points["LFOOT"] = points["LANK"] + [0.0, 0.0, 0.1]  # ahead of the sole, seen from the foot
    out = nao_angles(points)
    assert out["LHipRoll"][0] == pytest.approx(0.0, abs=1e-12)
    assert out["LHipPitch"][0] == pytest.approx(3 * np.pi / 4)
    again = robot_points(out)  # the extracted angles still reach the thigh exactly
    np.testing.assert_allclose(again["LKNEE"], points["LKNEE"], atol=1e-12)
    np.testing.assert_allclose(again["LANK"], points["LANK"], atol=1e-12)
