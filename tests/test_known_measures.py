"""Known-answer measures: every measure of dancebench.measures.recording and
dancebench.common.balance on a hand-made case whose answer is worked out by hand (in the
comments), and eqs. 3-5 on a key-pose where eq. 4 cannot hold. No engine is involved: a wrong
denominator, sign, side or axis must move a number away from the hand answer."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dancebench.common import balance
from dancebench.keyposes.adapt import adapt_to_nao
from dancebench.keyposes.synthesis import PARENT
from dancebench.keyposes.tga import TGA
from dancebench.measures.recording import (
    collision_measures,
    dynamic_balance,
    feet_in_contact,
    limit_measures,
    pose_measures,
    smoothing_window,
)
from dancebench.retarget.limits import clamp_to_limits
from dancebench.robots import nao
from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.description import SOLE_CORNERS
from dancebench.robots.nao.kinematics import frame_positions, sole_corners
from dancebench.robots.nao.labels import robot_points

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


# -- self-collision --------------------------------------------------------------------------------
def test_collision_fraction_is_frames_in_collision_over_frames():
    # 8 frames; frames 1 and 2 have two pairs each, frame 5 one: 3 frames in collision
    # (5 pair-frames), so 3 / 8 = 0.375 (not 5 / 8, nor 3 / 5).
    hit = [("LForeArm", "torso", 0.004), ("l_wrist", "torso", 0.010)]
    collisions = [(), tuple(hit), tuple(hit), (), (), (("LThigh", "RThigh", 0.002),), (), ()]
    times = np.arange(8) * 0.01
    out = collision_measures(times, collisions)
    assert out["frames"] == 3
    assert out["fraction"] == 0.375
    assert out["first_s"] == 0.01
    assert out["pairs"] == {"LForeArm|torso": 2, "LThigh|RThigh": 1, "l_wrist|torso": 2}
    assert out["max_depth_mm"] == 10.0


def test_no_collision_and_no_frames():
    assert collision_measures(np.arange(3.0), [(), (), ()])["fraction"] == 0.0
    assert collision_measures(np.zeros(0), [])["frames"] == 0


# -- joint limits ----------------------------------------------------------------------------------
def test_limit_measures_count_frames_and_the_worst_overshoot():
    limits = nao.limits()
    times = np.arange(6) * 0.01
    inside = clamp_to_limits({name: np.zeros(1) for name in JOINT_NAMES})  # elbows off 0
    q = np.tile([float(inside[name][0]) for name in JOINT_NAMES], (6, 1))
    j = JOINT_NAMES.index("HeadPitch")
    upper = limits["HeadPitch"][1]
    q[:, j] = upper - 0.1
    q[2, j], q[3, j] = upper + 0.03, upper + 0.1  # frames 2 and 3 over, by 30 and 100 mrad
    dq = np.zeros((6, 26))
    speed = limits["HeadYaw"][2]
    dq[4, JOINT_NAMES.index("HeadYaw")] = -(speed + 0.5)  # frame 4 too fast by 0.5 rad/s
    out = limit_measures(times, q, dq)
    assert out["position_frames"] == 2 and out["position_joints"] == ["HeadPitch"]
    assert out["position_worst_joint"] == "HeadPitch"
    assert out["position_worst_rad"] == pytest.approx(0.1)
    assert out["velocity_frames"] == 1 and out["velocity_worst_joint"] == "HeadYaw"
    assert out["velocity_worst_rad_s"] == pytest.approx(0.5)
    # a tolerance of 50 mrad forgives the 30 mrad overshoot, not the 100 mrad one
    assert limit_measures(times, q, dq, tolerance=0.05)["position_frames"] == 1
    # without engine velocities: finite differences. HeadPitch jumps 0.13 rad in 10 ms
    # (13 rad/s) between frames 1-2 and back down 0.2 rad between 3-4: 2 intervals over
    # HeadPitch's limit; HeadYaw does not move.
    fd = limit_measures(times, q)
    assert fd["velocity_frames"] == 2 and fd["velocity_worst_joint"] == "HeadPitch"
    assert fd["velocity_worst_rad_s"] == pytest.approx(0.2 / 0.01 - limits["HeadPitch"][2])


# -- pose ------------------------------------------------------------------------------------------
def test_pose_measures_are_zero_for_a_perfect_replay_and_the_frame_offset_otherwise():
    q = np.zeros((4, 26))
    q[:, JOINT_NAMES.index("LShoulderPitch")] = [0.0, 0.5, 1.0, 1.5]
    exact = pose_measures(q, q)
    assert exact["eq16_mean_mm"] == {"arms": 0.0, "legs": 0.0, "total": 0.0}
    assert exact["joint_position_error_mean_mm"] == 0.0
    # engine frames 3 mm off along x in frames 0-1 and 7 mm in frames 2-3: mean 5, max 7
    expected = frame_positions(dict(zip(JOINT_NAMES, q.T, strict=True)))
    frames = np.stack([expected[name] for name in nao.FRAME_NAMES], axis=1)
    frames[:2, :, 0] += 0.003
    frames[2:, :, 0] += 0.007
    shifted = pose_measures(q, q, frames)
    assert shifted["joint_position_error_mean_mm"] == pytest.approx(5.0)
    assert shifted["joint_position_error_max_mm"] == pytest.approx(7.0)


def test_eq16_of_a_hand_moved_arm():
    # Reached: LShoulderPitch 0 instead of pi/2 (arm forward instead of down). The left
    # elbow and hand move; eq. 16 of the arms group is the sum of their point distances
    # over the arm points, which robot_points gives at both poses.
    target, reached = np.zeros((1, 26)), np.zeros((1, 26))
    target[0, JOINT_NAMES.index("LShoulderPitch")] = np.pi / 2
    out = pose_measures(target, reached)
    t = robot_points(dict(zip(JOINT_NAMES, target.T, strict=True)))
    r = robot_points(dict(zip(JOINT_NAMES, reached.T, strict=True)))
    moved = {k for k in t if np.linalg.norm(t[k] - r[k]) > 1e-12}
    assert moved == {"LELB", "LHND"}
    # the elbow swings on a 105 mm upper arm (ElbowOffsetY 15 mm on the axis does not move)
    # through 90 deg: chord 105 sqrt(2) = 148.5 mm
    assert np.linalg.norm(t["LELB"] - r["LELB"]) * 1e3 == pytest.approx(105 * np.sqrt(2), abs=0.1)
    assert out["eq16_mean_mm"]["legs"] == 0.0 and out["eq16_mean_mm"]["arms"] > 148


# -- balance geometry (dancebench.common.balance) ------------------------------------------------
def test_convex_hull_of_a_square_with_inner_points_is_its_corners_counter_clockwise():
    points = np.vstack([SQUARE[[2, 0, 3, 1]], [[0.5, 0.5], [0.2, 0.7], [1.0, 0.5]]])
    hull = balance.convex_hull(points)
    assert {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(1.0)  # positive: counter-clockwise


@pytest.mark.parametrize(
    "point, margin",
    [((0.5, 0.5), 0.5), ((0.1, 0.5), 0.1), ((0.5, 0.95), 0.05), ((2.0, 0.5), -1.0),
     ((-0.3, -0.4), -0.5), ((0.5, -0.2), -0.2)],
)  # fmt: skip
def test_margins_are_signed_distances_to_the_square(point, margin):
    assert balance.signed_margin(np.array(point), SQUARE) == pytest.approx(margin)
    assert balance.margins(np.array([point]), [SQUARE])[0] == pytest.approx(margin)


def test_margins_without_a_polygon_or_a_point():
    assert balance.margins(np.array([[0.5, 0.5]]), [np.empty((0, 2))])[0] == -np.inf
    assert balance.margins(np.array([[np.nan, 0.5]]), [SQUARE])[0] == -np.inf
    # a triangle and a square in one call (padding must not change either answer)
    triangle = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    # (1.2, 0.5) is nearest the hypotenuse x + y = 2: (2 - 1.7) / sqrt(2)
    both = balance.margins(np.array([[1.2, 0.5], [0.5, 0.5]]), [triangle, SQUARE])
    np.testing.assert_allclose(both, [0.3 / np.sqrt(2.0), 0.5])


def test_support_polygon_is_the_hull_of_the_feet_in_contact():
    left = np.array([[x, y, 0.0] for x in (0.0, 1.0) for y in (1.0, 2.0)])
    right = left - [0.0, 3.0, 0.0]
    corners = np.stack([np.stack([left, right])] * 3)  # (3 frames, 2 feet, 4, 3)
    contact = np.array([[True, True], [True, False], [False, False]])
    both, one, none = balance.support_polygons(corners, contact)
    area = 0.5 * abs(np.sum(both[:, 0] * np.roll(both[:, 1], -1)
                            - np.roll(both[:, 0], -1) * both[:, 1]))  # fmt: skip
    assert area == pytest.approx(1.0 * 4.0)  # x 0..1, y -2..2
    assert {tuple(p) for p in one} == {tuple(p[:2]) for p in left}
    assert len(none) == 0


def test_centre_of_pressure_is_the_force_weighted_mean():
    points = np.array([[0.0, 0.0, 0.0], [4.0, 2.0, 0.0]])
    np.testing.assert_allclose(balance.centre_of_pressure(points, np.array([1.0, 3.0])),
                               [3.0, 1.5, 0.0])  # fmt: skip
    assert np.isnan(balance.centre_of_pressure(points, np.zeros(2))).all()


def test_smooth_is_a_centred_mean_that_skips_missing_samples():
    values = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 6.0, np.nan, 0.0])
    out = balance.smooth(values, 3)
    np.testing.assert_allclose(out, [0.0, 1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 0.0])


def test_cart_table_zmp_of_a_uniformly_accelerating_com():
    # c_x = a t^2 / 2 at height h: ZMP = c_x - h a / g (interior samples: exact differences)
    t = np.arange(0.0, 1.0, 0.01)
    a, h = 2.0, 0.3
    com = np.stack([0.5 * a * t**2, np.full_like(t, 0.1), np.full_like(t, h)], axis=1)
    zmp = balance.cart_table_zmp(com, t, 0.0)
    np.testing.assert_allclose(zmp[2:-2, 0], com[2:-2, 0] - h * a / balance.GRAVITY, atol=1e-9)
    np.testing.assert_allclose(zmp[:, 1], 0.1)


def rotation_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rotation_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_torso_tilt_and_the_fall():
    tilts = np.radians([0.0, 10.0, 49.0, 51.0, 80.0])
    rotations = np.stack([rotation_x(a) @ rotation_y(0.0) for a in tilts])
    np.testing.assert_allclose(balance.torso_tilt(rotations), tilts, atol=1e-12)
    # a pure yaw is no tilt
    yaw = np.array([[[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]])
    assert balance.torso_tilt(yaw)[0] == 0.0
    assert balance.fall_index(rotations, np.full(5, 0.3), 0.3) == 3  # first beyond 50 deg
    upright = np.stack([np.eye(3)] * 5)
    heights = np.array([0.30, 0.25, 0.19, 0.17, 0.1])  # 60 % of 0.3 m = 0.18 m
    assert balance.fall_index(upright, heights, 0.3) == 3
    assert balance.fall_index(upright, np.full(5, 0.3), 0.3) is None


def test_foot_slip_is_the_largest_travel_within_one_contact_phase():
    # left foot: 3 mm along x in its first contact phase, lifted, then 4 mm along y after
    # landing 50 mm away (the 50 mm are a step, not slip); right foot never moves.
    centres = np.zeros((7, 2, 3))
    centres[:, 0, 0] = [0.0, 0.002, 0.003, 0.030, 0.050, 0.050, 0.050]
    centres[:, 0, 1] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.002, 0.004]
    contact = np.ones((7, 2), dtype=bool)
    contact[3, 0] = False
    np.testing.assert_allclose(balance.foot_slip(centres, contact), [0.004, 0.0])


# -- measures of a hand-made dynamic recording ------------------------------------------------
def test_smoothing_window_and_feet_in_contact():
    assert smoothing_window(np.arange(0.0, 1.0, 0.01)) == 3  # 30 ms at 10 ms
    assert smoothing_window(np.arange(0.0, 1.0, 0.001)) == 30
    weight = nao.total_mass() * balance.GRAVITY
    force = np.array([[weight, 0.0], [weight, 0.0], [weight, 0.01 * weight]])
    corners = np.full((3, 2, 4, 3), 0.05)  # both soles 50 mm up...
    corners[2, 1, 0, 2] = 0.001  # ...but for one corner of the right sole, at 1 mm
    contact = feet_in_contact(force, corners, 1)
    np.testing.assert_array_equal(contact, [[True, False], [True, False], [True, True]])


def standing_recording(n=200, rate=100.0):
    """NAO in the zero pose, feet flat on the floor, CoM held 10 mm ahead of the torso and
    5 mm to the left; the base slides 2 mm along x over the first half, then stays, and the
    left hip rolls out by 10 mrad meanwhile (the left sole, 248.01 mm under the hip-roll axis:
    ThighLength + TibiaLength + FootHeight, moves 248.01 sin(0.01) = 2.480 mm sideways)."""
    q = np.zeros((n, 26))
    corners = sole_corners({name: np.zeros(1) for name in JOINT_NAMES})
    height = -min(float(c[..., 2].min()) for c in corners.values())
    times = np.arange(n) / rate
    base = np.zeros((n, 3))
    base[:, 2] = height
    ramp = np.clip(times / times[n // 2], 0.0, 1.0)
    base[:, 0] = 0.002 * ramp
    q[:, JOINT_NAMES.index("LHipRoll")] = 0.01 * ramp
    com = base + [0.010, 0.005, -0.1]
    weight = nao.total_mass() * balance.GRAVITY
    return SimpleNamespace(
        times=times, q=q, q_commanded=q, base_position=base,
        base_rotation=np.stack([np.eye(3)] * n), com=com,
        foot_force=np.tile([0.4 * weight, 0.6 * weight], (n, 1)), other_force=np.zeros(n),
        cop=com * [1, 1, 0],
    )  # fmt: skip


def test_dynamic_balance_of_a_hand_made_stand():
    recording = standing_recording()
    out = dynamic_balance(recording)
    # The support polygon: both soles, x from the heel to the toe of SOLE_CORNERS, y out to
    # HipOffsetY (50 mm) + the outer half-width. The CoM sits 10 mm ahead of the base and
    # 5 mm left of it, so its margin is the nearest edge: min(x - heel, toe - x, y_out - y)
    # (the feet slide with the base: the margins do not change).
    xs = [c[0] for c in SOLE_CORNERS]
    ys = [c[1] for c in SOLE_CORNERS]
    heel, toe, outer = min(xs), max(xs), 0.050 + max(ys)
    expected = min(0.010 - heel, toe - 0.010, outer - 0.005)
    assert out["com_margin_min_mm"] == pytest.approx(expected * 1e3, abs=1e-6)
    # the smoothed CoP lags the slide's stop by a third of one frame's 20 um
    assert out["cop_margin_min_mm"] == pytest.approx(expected * 1e3, abs=0.01)
    assert out["com_outside_fraction"] == 0.0 and out["cop_outside_fraction"] == 0.0
    assert not out["fell"] and out["fall_time_s"] is None
    # left: the 2 mm slide and the 2.480 mm roll at right angles; right: the slide only
    left = np.hypot(2.0, 248.01 * np.sin(0.01))
    assert out["foot_slip_max_mm"] == {"left": pytest.approx(left, abs=1e-3),
                                       "right": pytest.approx(2.0, abs=1e-6)}  # fmt: skip
    assert out["double_support_fraction"] == 1.0
    assert out["floor_force_mean_N"] == pytest.approx(out["weight_N"])
    assert out["weight_N"] == pytest.approx(5.305354 * 9.81, rel=1e-6)
    assert out["torso_tilt_max_rad"] == 0.0


def test_the_cop_margin_minimum_is_timed_at_its_frame_before_the_fall():
    """The hand-made stand with the CoP pushed 20 mm toward the heel (its nearest edge) at
    frame 60 (0.60 s; a triangle over 0.55-0.65 s, so smoothed it still peaks there), and
    1 m out after the fall at 1.5 s: the minimum is timed at 0.60 s, not at a fallen frame."""
    recording = standing_recording()
    bump = 1.0 - np.abs(np.arange(55, 66) - 60) / 6.0  # a triangle peaking at frame 60
    recording.cop[55:66, 0] -= 0.020 * bump
    recording.cop[170:, 0] += 1.0
    recording.base_rotation[150:] = rotation_y(np.radians(60.0))
    out = dynamic_balance(recording)
    assert out["cop_margin_min_s"] == pytest.approx(0.60)
    recording.cop[:, 0] = np.nan  # no CoP at all (never loaded): no time either
    assert dynamic_balance(recording)["cop_margin_min_s"] is None


def test_dynamic_balance_stops_at_the_fall_and_counts_outside_frames():
    recording = standing_recording()
    n = len(recording.times)
    # CoM pushed 1 m ahead (outside) for the last quarter of the upright frames, then a
    # tilt of 60 deg from frame 150 on: fallen at t = 1.5 s; margins count frames 0-149.
    recording.com[100:, 0] += 1.0
    recording.base_rotation[150:] = rotation_y(np.radians(60.0))
    out = dynamic_balance(recording)
    assert out["fell"] and out["fall_time_s"] == pytest.approx(1.5)
    assert out["com_outside_fraction"] == pytest.approx(50 / 150)
    assert out["torso_tilt_max_rad"] == pytest.approx(np.radians(60.0))
    assert n == 200


def test_foot_slip_stops_at_the_fall():
    """The hand-made stand (2 mm slide and 10 mrad hip roll over frames 0-100), then a 60 deg
    tilt from frame 150 (fallen at 1.5 s) with the fallen robot dragged 0.3 m along x on both
    loaded feet: the slip is the upright frames' (left hypot(2, 248.01 sin 0.01) mm, right
    2 mm), not the fall's 0.3 m plus the tilt's swing of the soles."""
    recording = standing_recording()
    recording.base_rotation[150:] = rotation_y(np.radians(60.0))
    recording.base_position[150:, 0] += np.linspace(0.0, 0.3, 50)
    assert (recording.foot_force > 0.02 * nao.total_mass() * balance.GRAVITY).all()
    out = dynamic_balance(recording)
    assert out["fell"] and out["fall_time_s"] == pytest.approx(1.5)
    left = np.hypot(2.0, 248.01 * np.sin(0.01))
    assert out["foot_slip_max_mm"] == {"left": pytest.approx(left, abs=1e-3),
                                       "right": pytest.approx(2.0, abs=1e-6)}  # fmt: skip
    # with the plan: the left foot planned up over the slide (frames 0-109) has no slip
    # upright, though it is planned down again while the fallen robot is dragged
    from dancebench.measures.steps import StepSchedule

    support = np.full(200, 3)
    support[:110] = 2
    out = dynamic_balance(recording, StepSchedule(support, (), np.zeros(200)))
    assert out["foot_slip_max_mm"] == {"left": pytest.approx(0.0, abs=1e-9),
                                       "right": pytest.approx(2.0, abs=1e-6)}  # fmt: skip
    # down from the first frame: no upright frame, so no slip measured (n/a, not 0)
    recording.base_rotation[:] = rotation_y(np.radians(60.0))
    out = dynamic_balance(recording)
    assert out["fall_time_s"] == 0.0
    assert out["foot_slip_max_mm"] == {"left": None, "right": None}


# -- eqs. 3-5 where eq. 4 cannot hold -----------------------------------------------------------
def test_eq5_moves_the_other_sides_chain_when_eq4_cannot_hold():
    """A TGA of NAO's own neutral pose, but with the dancer's whole right leg 30 mm ahead:
    no line through CHIP puts both hips in their spheres (eq. 4 fails), so the left hip is
    placed by eq. 3, the right hip by eq. 5 (b = CHIP - l v), and the right leg's chain is
    moved by b's translation: back onto NAO's neutral right leg. The left leg stays put."""
    neutral = {k: v[0] for k, v in robot_points({}).items()}
    neutral["MSP"] = 0.5 * (neutral["CHIP"] + neutral["CSH"])
    labels = ("CHIP", *PARENT)
    lengths = {c: float(np.linalg.norm(neutral[c] - neutral[p])) for c, p in PARENT.items()}
    right_leg = ("RHIP", "RKNEE", "RANK", "RFOOT")
    centres = {k: neutral[k] + ([0.03, 0.0, 0.0] if k in right_leg else 0.0) for k in labels}
    radius = 1e-3
    tga = TGA(labels, np.array([[centres[k] for k in labels]]),
              np.array([[0.0 if k == "CHIP" else radius for k in labels]]), np.array([1]),
              1.0)  # fmt: skip
    adapted = adapt_to_nao(tga, lengths, seed=0)
    p = {k: v[0] for k, v in adapted.points.items()}
    # eq. 5: the hips on one line through CHIP, the right one opposite the left
    np.testing.assert_allclose(p["RHIP"] - p["CHIP"], -(p["LHIP"] - p["CHIP"]), atol=1e-12)
    for leg in ("LHIP", "LKNEE", "LANK", "LFOOT", "RHIP", "RKNEE", "RANK", "RFOOT"):
        # every leg joint within a few sphere radii of NAO's neutral one: the right leg's
        # 30 mm offset was taken out by the translation of eq. 5, on the right side only
        assert np.linalg.norm(p[leg] - neutral[leg]) < 4 * radius, leg
