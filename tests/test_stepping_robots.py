"""The stepping dance of a robot other than NAO: its numbers from its own description, the
whole-body solve on its legs (checked by the robot's forward kinematics, code the solve does
not share), the check's vertical moment against the standing solve's, its plan within its
footstep range, and G1, whose soles cannot hold the margin its height asks in single support,
standing and saying why."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.humanoid import solve as standing
from dancebench.humanoid.zmp import transition_zmp, turning_capacity
from dancebench.keyposes.support import ClassStep, MetricalSupport
from dancebench.meter.beats import meter_from_bpm
from dancebench.mocap.support import BOTH, LEFT, RIGHT
from dancebench.robots import kinematics
from dancebench.robots.labels import robot_points
from dancebench.robots.registry import robot
from dancebench.stepping import check, whole_body
from dancebench.stepping.footsteps import SOLE_GAP, relative, step_gap
from dancebench.stepping.plan import plan_steps
from dancebench.stepping.refinement import refine_stepping
from dancebench.stepping.robot import NAO_STEPPING, stepping_robot

OP3, G1 = robot("op3"), robot("g1")
RNG = np.random.default_rng(11)


def world(model, q, base, yaw):
    """Sole frames (T, 3), their rotations (T, 3, 3) and the CoM (T, 3) in the world, by the
    robot's forward kinematics (not the solve's evaluation)."""
    angles = dict(zip(model.joint_names, q.T, strict=True))
    poses = kinematics.link_poses(model, angles)
    rz = whole_body.yaw_matrices(yaw)
    out = {}
    for frame in model.fixed_frames:
        r, p = poses[frame.name]
        out[frame.name] = base + np.einsum("tij,tj->ti", rz, p)
        out[f"{frame.name}_R"] = rz @ r
    out["com"] = base + np.einsum("tij,tj->ti", rz, kinematics.com_position(model, angles))
    return out


def targets(model, n: int):
    """Reachable whole-body targets around the robot's stepping stance: the feet apart by its
    stance, one lifted, moved and turned; the CoM between them; the torso in its range."""
    r = stepping_robot(model)
    half = 0.5 * r.stance_width
    lift = RNG.uniform(0.0, 0.5 * r.swing_height[1], n)
    soles = {"LSole": np.column_stack([RNG.uniform(-0.2, 0.2, n) * r.step_x[1],
                                       half + RNG.uniform(0.0, 0.3, n) * r.scale * 0.05,
                                       lift]),
             "RSole": np.column_stack([np.zeros(n), np.full(n, -half), np.zeros(n)]),
             "LSole_yaw": RNG.uniform(-0.2, 0.2, n), "RSole_yaw": RNG.uniform(-0.1, 0.1, n)}
    com = np.column_stack([RNG.uniform(-0.01, 0.01, n) * r.scale, RNG.uniform(-0.4, 0.4, n)
                           * half])  # fmt: skip
    torso = RNG.uniform(r.torso_range[0] + 0.3 * (r.torso_range[1] - r.torso_range[0]),
                        r.torso_range[1], n)  # fmt: skip
    upper = np.tile([model.neutral.get(j, 0.0) for j in model.joint_names], (n, 1))
    arms = [k for k, j in enumerate(model.joint_names) if j not in model.leg_joints]
    upper[:, arms] += RNG.uniform(-0.3, 0.3, (n, len(arms)))
    return upper, soles, com, torso


@pytest.mark.parametrize("model", [OP3, G1], ids=["op3", "g1"])
def test_the_whole_body_solve_puts_another_robots_soles_and_com_where_asked(model):
    upper, soles, com, torso = targets(model, 60)
    found = whole_body.solve(upper, soles, com, torso, model=model)
    assert found.residual.max() < 1e-9
    got = world(model, found.q, found.base_position, found.base_yaw)
    for name in ("LSole", "RSole"):
        assert np.abs(got[name] - soles[name]).max() < 1e-9
        # flat, turned by the plan's yaw
        wanted = whole_body.yaw_matrices(soles[f"{name}_yaw"])
        assert np.abs(got[f"{name}_R"] - wanted).max() < 1e-9
    assert np.abs(got["com"][:, :2] - com).max() < 1e-9
    assert np.abs(found.base_position[:, 2] - torso).max() < 1e-12
    # no shared yaw motor ties the torso's yaw: it is the feet's mean
    assert np.abs(found.base_yaw - 0.5 * (soles["LSole_yaw"] + soles["RSole_yaw"])).max() < 1e-9
    # the upper body is kept, the legs within their limits by the solve's margin
    legs = [k for k, j in enumerate(model.joint_names) if j in model.leg_joints]
    others = [k for k in range(len(model.joint_names)) if k not in legs]
    assert np.array_equal(found.q[:, others], upper[:, others])
    limits = model.limits()
    lower = np.array([limits[model.joint_names[k]][0] for k in legs])
    upper_limit = np.array([limits[model.joint_names[k]][1] for k in legs])
    margin = whole_body.LIMIT_MARGIN - 1e-12
    assert (found.q[:, legs] >= lower + margin).all() and (found.q[:, legs] <= upper_limit
                                                           - margin).all()  # fmt: skip


def test_another_robots_solve_returns_to_the_same_angles_from_its_neutral_legs():
    """Round trip: a solution's soles and CoM, by forward kinematics, solved again from the
    neutral legs, give the same angles (the solve's branch is the bent knee's)."""
    upper, soles, com, torso = targets(OP3, 40)
    first = whole_body.solve(upper, soles, com, torso, model=OP3)
    got = world(OP3, first.q, first.base_position, first.base_yaw)
    again = whole_body.solve(upper, {"LSole": got["LSole"], "RSole": got["RSole"],
                                     "LSole_yaw": soles["LSole_yaw"],
                                     "RSole_yaw": soles["RSole_yaw"]},
                             got["com"][:, :2], first.base_position[:, 2], model=OP3)  # fmt: skip
    assert np.abs(again.q - first.q).max() < 1e-8
    knees = [k for k, j in enumerate(OP3.joint_names) if "knee" in j]
    # OP3's knees bend forward with opposite signs, as in its neutral pose
    assert np.all(np.sign(again.q[:, knees]) == np.sign([OP3.neutral[OP3.joint_names[k]]
                                                         for k in knees]))  # fmt: skip


def test_another_robots_numbers_come_from_its_own_description():
    """By the robot's forward kinematics: the stance is the neutral pose's soles apart, the
    leg the hip label to the ankle label, the torso range under straight legs NAO's (0.333 m
    less 0.28 and 0.318) scaled; the ZMP point inside the sole."""
    for model in (OP3, G1):
        r = stepping_robot(model)
        neutral = {j.name: np.full(1, model.neutral.get(j.name, 0.0)) for j in model.joints}
        poses = kinematics.link_poses(model, neutral)
        assert r.stance_width == pytest.approx(poses["LSole"][1][0, 1] - poses["RSole"][1][0, 1])
        zero = {j.name: np.zeros(1) for j in model.joints}
        points = robot_points(model, zero)
        assert r.leg_m == pytest.approx(float(np.linalg.norm(points["LHIP"] - points["LANK"])))
        straight = -float(kinematics.link_poses(model, zero)["LSole"][1][0, 2])
        for nao_h, h in zip(NAO_STEPPING.torso_range, r.torso_range, strict=True):
            nao_straight = (NAO_STEPPING.hip_below_torso + NAO_STEPPING.leg_m
                            + NAO_STEPPING.ankle_over_sole)  # 0.333 m  # fmt: skip
            assert straight - h == pytest.approx((nao_straight - nao_h) * r.scale, abs=1e-9)
        corners = np.asarray(model.sole_corners[model.fixed_frames[0].parent])[:, :2]
        point = np.array([r.zmp_forward, -r.zmp_inward])
        assert corners[:, 0].min() < point[0] < corners[:, 0].max()
        assert corners[:, 1].min() < point[1] < corners[:, 1].max()
    assert stepping_robot(robot("nao")) is NAO_STEPPING


def test_another_robots_plan_keeps_its_footstep_range_and_its_soles_apart():
    r = stepping_robot(OP3)
    steps = {(foot, c): ClassStep(0, 0, 0, 0.05, 1, (RNG.normal(0, 0.3),
                                                     side * RNG.uniform(0.0, 0.4),
                                                     RNG.normal(0, 0.5)))
             for foot, side in (("left", 1), ("right", -1)) for c in range(8)}  # fmt: skip
    meter = meter_from_bpm(100.0, 0.0, 20.0, 2)
    plan = plan_steps(meter, 20.0, MetricalSupport(np.array(
        [BOTH, LEFT, LEFT, LEFT, BOTH, RIGHT, RIGHT, RIGHT]), steps, 0.8, 0.2), r)  # fmt: skip
    assert len(plan.steps) > 10
    assert plan.start["left"][1] - plan.start["right"][1] == pytest.approx(r.stance_width)
    for step in plan.steps:
        side = 1 if step.foot == "left" else -1
        move = relative(np.asarray(step.end), np.asarray(step.support))
        assert r.step_x[0] - 1e-9 <= move[0] <= r.step_x[1] + 1e-9
        assert r.step_y[0] - 1e-9 <= side * move[1] <= r.step_y[1] + 1e-9
        assert step_gap(move, step.foot, r) >= SOLE_GAP - 1e-9
        assert r.swing_height[0] - 1e-9 <= step.height_m <= r.swing_height[1] + 1e-9
    # OP3's range, not NAO's: some step is wider than NAO's widest
    assert max(abs(s.dy_m) for s in plan.steps) > NAO_STEPPING.step_y[1] * 0.5


def test_the_checks_vertical_moment_is_the_standing_solves():
    """OP3 on both feet swings its arms through one sine transition; the vertical moment the
    floor must give about the soles' middle, as the check computes it on 100 Hz samples of
    the commanded angles, is what the standing solve's analytic transition gives at the same
    instants (other code: the blend differentiated in closed form at 1 ms)."""
    names = OP3.joint_names
    q_a = np.array([[OP3.neutral.get(j, 0.0) for j in names]])
    q_b = q_a.copy()
    for j in ("l_sho_pitch", "r_sho_pitch"):
        q_b[0, names.index(j)] = 1.2  # mirrored axes: one arm forward, the other back
    q_b[0, names.index("l_sho_roll")] += 0.5
    duration = 0.5
    times = np.arange(0.0, duration + 1e-9, 0.01)
    blend = 0.5 - 0.5 * np.cos(np.pi * times / duration)
    q = q_a + (q_b - q_a) * blend[:, None]
    base, com, acceleration, rate, _ = check._motion(times, q, OP3)
    share = check.turning_share(base, com, acceleration, rate, OP3)
    corners = base.corners[0, :, :, :2].reshape(-1, 2)
    moment = share * turning_capacity(OP3, corners)
    # the same transition in the standing solve's left-sole frame (the feet planted: the
    # check's world is that frame moved), about the same point
    poses = kinematics.link_poses(OP3, dict(zip(names, q[:1].T, strict=True)))
    left_sole = base.position[0] + base.rotation[0] @ poses["LSole"][1][0]
    pivot = corners.mean(axis=0) - left_sole[:2]
    samples = times[5:-5] / duration
    _, turning = transition_zmp(OP3, lambda x: dict(zip(names, x.T, strict=True)), q_a, q_b,
                                np.array([duration]), samples, pivot=pivot)  # fmt: skip
    assert np.abs(turning[0]).max() > 0.05  # the arms turn the body: a moment to hold
    assert np.abs(moment[5:-5] - np.abs(turning[0])).max() < 0.03 * np.abs(turning).max()


def test_g1_stands_saying_that_one_sole_cannot_hold_the_margin_its_height_asks():
    r = stepping_robot(G1)
    asked, held = check.zmp_margin(r), check.single_support_reach(r)
    assert asked == pytest.approx(standing.zmp_margin_target(G1))
    assert held == pytest.approx(0.5 * np.ptp(np.asarray(
        G1.sole_corners[G1.fixed_frames[0].parent])[:, 1]))  # fmt: skip
    assert asked > held
    stood = []
    refinement = refine_stepping({}, None, None, None, 0.0, robot=r,
                                 standing=lambda: stood.append(1) or "standing dance")
    assert refinement.dance is None and refinement.fallbacks == ("standing",)
    assert refinement.standing == "standing dance" and stood == [1]
    assert refinement.first_failures() == [refinement.unreachable]
    assert "41 mm" in refinement.unreachable and "30 mm" in refinement.unreachable
    # OP3's soles hold its margin: it steps
    op3 = stepping_robot(OP3)
    assert check.zmp_margin(op3) < check.single_support_reach(op3)
    assert check.zmp_margin(NAO_STEPPING) == check.MARGIN


def test_the_vertical_moment_by_hand():
    """One 0.2 x 0.1 m sole on the floor, centred at the origin; the CoM 0.05 m to its left
    accelerating forward at 1 m/s^2, the angular momentum about the vertical growing at
    0.02 m N m: the floor must give 0.02 m - 0.05 m (1) = -0.03 m [N m] for a robot of mass
    m, against mu m g times the corners' mean distance from the middle."""
    sole = np.array([[-0.1, -0.05, 0.0], [0.1, -0.05, 0.0], [0.1, 0.05, 0.0], [-0.1, 0.05, 0.0]])
    corners = np.stack([sole, sole + [0.0, 1.0, 0.5]])[None]  # the other sole up in the air
    base = check.FloatingBase(np.eye(3)[None], np.zeros((1, 3)), np.array([[True, False]]),
                              corners)  # fmt: skip
    mass = OP3.total_mass
    share = check.turning_share(base, np.array([[0.0, 0.05, 0.3]]), np.array([[1.0, 0.0, 0.0]]),
                                np.array([[0.0, 0.0, 0.02 * mass]]), OP3)  # fmt: skip
    reach = float(np.hypot(0.1, 0.05))
    from dancebench.backends.fairness import FRICTION

    assert share[0] == pytest.approx(0.03 / (FRICTION * 9.81 * reach), rel=1e-3)
    airborne = check.FloatingBase(base.rotation, base.position, np.array([[False, False]]),
                                  corners)  # fmt: skip
    assert np.isnan(check.turning_share(airborne, np.zeros((1, 3)), np.zeros((1, 3)),
                                        np.zeros((1, 3)), OP3)[0])  # fmt: skip


def test_the_report_says_whether_another_robot_steps_or_stands_and_why():
    from dancebench.report.robot_words import robot_sentence

    def sentence(refinement):
        return robot_sentence({"inputs": {"robot": "op3"}, "refinement": refinement})

    assert "It steps at the beat" in sentence({"method": "stepping"})
    why = "single support: the ZMP margin asked, 41 mm, is beyond the 30 mm that one sole holds"
    stood = sentence({"method": "humanoid", "fallbacks": ["standing"],
                      "first_check_failures": [why]})  # fmt: skip
    assert stood.endswith(f"It dances standing on both feet, not stepping: {why}.")
    tried = sentence({"method": "humanoid", "fallbacks": ["narrower steps", "standing"],
                      "first_check_failures": ["a joint 40.4 % over its velocity limit"]})
    assert "no stepping dance passed its check (the first found: a joint 40.4 %" in tried
    assert "(`--dance standing`)" in sentence({"method": "humanoid"})
