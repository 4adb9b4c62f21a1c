"""The dance of a robot other than NAO (dancebench.humanoid): the transition ZMP against the
trajectory ZMP of the kinematic balance (a second implementation), joint inertias against
MuJoCo's mass matrix, and OP3's solved key-poses against every constraint they promise,
checked from the returned angles with independent code."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from dance_variants import cut
from engines import require
from standing_balance import least_foot_share

from dancebench.humanoid import solve as solving
from dancebench.humanoid.clearance import pair_distances
from dancebench.humanoid.dance import robot_dance
from dancebench.humanoid.effort import joint_inertias, max_steps
from dancebench.humanoid.zmp import half_planes, support_in_left_sole, transition_zmp
from dancebench.refine.dance import spacing_range
from dancebench.retarget.kinematic_balance import kinematic_balance, trajectory_zmp
from dancebench.robots import kinematics
from dancebench.robots.registry import robot


def _identity_angles(model):
    names = model.joint_names

    def angles(x):
        return {name: x[:, k] for k, name in enumerate(names)}

    return angles


@pytest.mark.parametrize("name", ["op3", "g1"])
def test_the_transition_zmp_is_the_kinematic_balance_s(name):
    """One sine transition, arms and waist swinging, legs squatting symmetrically (the feet
    stay flat): our stencil ZMP against ``trajectory_zmp`` (np.gradient of the multibody
    momentum) on the same blend sampled at 2 kHz, inside the transition."""
    model = robot(name)
    names = model.joint_names
    q_a = np.array([model.neutral.get(n, 0.0) for n in names])
    q_b = q_a.copy()
    rng = np.random.default_rng(4)
    for k, n in enumerate(names):
        if n not in model.leg_joints:
            q_b[k] += rng.uniform(-0.6, 0.6)
    duration = 0.15
    times = np.arange(0.0, duration + 1e-9, 5e-4)
    blend = 0.5 - 0.5 * np.cos(np.pi * times / duration)
    q = q_a + (q_b - q_a) * blend[:, None]
    angles = dict(zip(names, q.T, strict=True))
    poses = kinematics.link_poses(model, angles)
    sole = poses[model.fixed_frames[0].name][1]
    expected = trajectory_zmp(times, angles, sole, np.zeros(len(times)), model)
    s = np.array([0.25, 0.5, 0.75])
    ours = transition_zmp(model, _identity_angles(model), q_a[None], q_b[None],
                          np.array([duration]), s)[0]  # fmt: skip
    at = np.searchsorted(times, s * duration - 1e-12)
    assert np.abs(ours - expected[at]).max() < 1e-3, (ours, expected[at])
    # the arms' swing moves the ZMP well away from the CoM (or the test says nothing)
    com = kinematics.com_position(model, angles)[at, :2] - sole[at, :2]
    assert np.abs(ours - com).max() > 0.005


def test_the_support_polygon_is_both_soles_hull():
    model = robot("op3")
    poses = kinematics.link_poses(model, model.neutral)
    corners = support_in_left_sole(model, poses)
    normals, offsets = half_planes(corners)
    inside = offsets[None] - corners @ normals.T
    assert (inside >= -1e-12).all() and (np.abs(inside).min(axis=1) < 1e-12).all()
    # the middle between the feet is inside, a point beyond the outer foot is not
    middle = corners.mean(axis=0)
    assert (offsets - normals @ middle).min() > 0.02
    assert (offsets - normals @ (middle + [0.0, 0.3])).min() < 0


@pytest.mark.parametrize("name", ["op3", "g1"])
def test_joint_inertias_are_mujoco_s_mass_matrix_diagonal(name):
    """M_jj of each hinge with the root held: MuJoCo's joint-space inertia of the same
    model (mj_fullM), whose hinge diagonal is the subtree's inertia about the axis."""
    mujoco = pytest.importorskip("mujoco")
    from dancebench.backends.mujoco_ import build_spec

    model = robot(name)
    compiled = build_spec(robot=model).compile()
    data = mujoco.MjData(compiled)
    for joint, value in model.neutral.items():
        data.qpos[compiled.jnt_qposadr[compiled.joint(joint).id]] = value
    mujoco.mj_forward(compiled, data)
    ours = joint_inertias(model)
    for joint in model.joint_names:
        dof = compiled.jnt_dofadr[compiled.joint(joint).id]
        unit, column = np.zeros(compiled.nv), np.zeros(compiled.nv)
        unit[dof] = 1.0
        mujoco.mj_mulM(compiled, data, column, unit)  # M e_dof: its diagonal entry at dof
        assert ours[joint] == pytest.approx(column[dof], rel=1e-9, abs=1e-12), joint


@pytest.mark.parametrize("name", ["op3", "g1"])
def test_the_zmp_margin_is_six_hundredths_of_the_com_height_an_engine_stands_at(name):
    """The margin the solve asks (:func:`zmp_margin_target`) from MuJoCo's own CoM of the
    robot standing still on its floor in the neutral pose (it sinks ~0.5 mm into the soft
    contact: 0.03 mm of margin)."""
    from dancebench import backends

    require("mujoco")
    model = robot(name)
    with backends.make("mujoco", robot=model) as engine:
        engine.reset(model.neutral)
        engine.step(300)
        height = float(engine.state().com[2])
    assert solving.zmp_margin_target(model) == pytest.approx(0.06 * height, abs=1e-4)


def _problem_near_its_hinges(name: str):
    """A key-pose problem of four poses whose transitions bring the ZMP near the margin,
    the feet's share and the turning limit (arms and waist swung hard, 0.12 s apart)."""
    model = robot(name)
    names = [j.name for j in model.joints if j.name not in model.mimic]
    neutral = np.array([model.neutral.get(n, 0.0) for n in names])
    rng = np.random.default_rng(11)
    free = np.array([n not in model.leg_joints for n in names])
    x = neutral + free * rng.uniform(-0.7, 0.7, (4, len(names)))
    from dancebench.robots.labels import robot_points

    target = robot_points(model, {k: np.repeat(v, 4) for k, v in model.neutral.items()})
    problem = solving._Problem(model, target, np.full(4, 0.12), (), np.zeros(0), 1.0)
    return problem, x


@pytest.mark.parametrize("name", ["op3", "g1"])
def test_the_zmp_jacobian_is_the_residuals_finite_difference(name):
    """The solve differentiates the transitions' ZMP residuals at their near samples only:
    against brute-force forward differences of every residual in every variable."""
    problem, x = _problem_near_its_hinges(name)
    ours = problem._zmp_jacobian(x)  # (n, R, 2m)
    m, h = problem.m, 1e-6
    base = problem.zmp_residuals(x, np.roll(x, -1, axis=0), problem.spacing)
    assert (base > 0).any()  # some hinge is active, or this compares zeros
    for k in range(problem.n):
        nxt = (k + 1) % problem.n
        for j in range(2 * m):
            xa, xb = x[k:k + 1].copy(), x[nxt:nxt + 1].copy()
            (xa if j < m else xb)[0, j % m] += h
            column = (problem.zmp_residuals(xa, xb, problem.spacing[k:k + 1])[0]
                      - base[k]) / h  # fmt: skip
            assert np.allclose(ours[k, :, j], column, atol=1e-6), (k, j)


@pytest.fixture(scope="module")
def op3_dance(tmp_path_factory):
    from dancebench.keyposes.support import metrical_support
    from dancebench.keyposes.synthesis import segment_lengths
    from dancebench.keyposes.tga import build_tga
    from dancebench.meter.beats import metrical_classes
    from dancebench.meter.tempo import estimate_meter
    from dancebench.mocap.body_model import body_points, to_body_frame
    from dancebench.mocap.load import load_motion
    from dancebench.mocap.support import human_support

    clip = cut(robot_clip(), 8.0, tmp_path_factory.mktemp("clip") / "salsa_8s.bvh")
    motion = load_motion(clip, trim_frames="auto")
    world = body_points(motion)
    body = to_body_frame(world)
    meter = estimate_meter(motion, beats_per_bar=2)
    classes, n = metrical_classes(meter, motion.times)
    tga = build_tga(body, classes, n, variability=1.0)
    human = human_support(world, motion.times, motion.body_height_m)
    tga = replace(tga, support=metrical_support(human, world, meter, classes, n))
    duration = float(motion.times[-1])
    model = robot("op3")
    keyposes, solved, trajectory = robot_dance(model, tga, segment_lengths(body), meter,
                                               duration, seed=1)  # fmt: skip
    return model, keyposes, solved, trajectory, spacing_range(meter, duration)[:, 0]


def robot_clip():
    from dancebench.data import bundled_clip

    return bundled_clip("cmu_60_05_salsa_lead.bvh")


def test_op3_key_poses_stand_flat_where_the_feet_stand(op3_dance):
    model, _, solved, _, _ = op3_dance
    n = len(solved.eq16_mm["total"])
    corners = kinematics.sole_corners(model, solved.angles)
    neutral = kinematics.sole_corners(model, {k: np.full(n, v) for k, v in model.neutral.items()})
    left, right = (f.name for f in model.fixed_frames)
    # every sole corner at the same height (flat, level), the right foot where the neutral
    # pose has it from the left one
    for k in range(n):
        heights = np.concatenate([corners[left][k, :, 2], corners[right][k, :, 2]])
        assert np.ptp(heights) < 1e-9
        np.testing.assert_allclose(corners[right][k] - corners[left][k],
                                   neutral[right][k] - neutral[left][k], atol=1e-9)  # fmt: skip
    assert solved.feet_error_m < 1e-9


def test_op3_key_poses_keep_their_limits_speeds_efforts_and_clearance(op3_dance):
    model, _, solved, trajectory, spacing = op3_dance
    names = [n for n in model.joint_names if n not in model.mimic]
    x = np.stack([solved.angles[n] for n in names], axis=1)
    limits = model.limits()
    lower = np.array([limits[n][0] for n in names])
    upper = np.array([limits[n][1] for n in names])
    assert ((x >= lower + solving.LIMIT_INSET - 1e-9) & (x <= upper - solving.LIMIT_INSET + 1e-9)
            | np.isclose(x, [model.neutral.get(n, 0.0) for n in names])).all()  # fmt: skip
    # the step from each key-pose to the next (the bar repeats) within the speed and effort
    speed = np.array([limits[n][2] for n in names])
    allowed = np.minimum(2 * spacing[:, None] * speed * solving.VELOCITY_MARGIN / np.pi,
                         max_steps(model, names, spacing))  # fmt: skip
    step = np.abs(np.roll(x, -1, axis=0) - x)
    assert (step <= allowed + 1e-4).all()
    assert trajectory.velocity_violations == ()
    # clear of self-collision, by the exact distances
    distances = pair_distances(model, solved.angles)
    assert distances.min() > solving.CLEARANCE - 0.002
    assert solved.clearance_min_m == pytest.approx(distances.min())


def test_op3_dance_keeps_its_zmp_inside_the_feet_and_beats_the_neutral_pose(op3_dance):
    model, _, solved, trajectory, _ = op3_dance
    q = np.stack([trajectory.angles[n] for n in model.joint_names], axis=1)
    balance = kinematic_balance(trajectory.times, q, model)
    assert balance["zmp_outside_fraction"] == 0.0
    assert balance["zmp_margin_min_mm"] > 10.0
    assert solved.zmp_margin_m > solving.zmp_margin_target(model) - 0.001
    assert solved.foot_share > solving.FOOT_SHARE - 0.01
    angles = {n: trajectory.angles[n] for n in model.joint_names}
    assert least_foot_share(trajectory.times, angles, model) > solving.FOOT_SHARE - 0.03
    assert (solved.eq16_mm["total"] < solved.neutral_eq16_mm["total"]).all()


def test_the_paper_dance_is_refused_for_another_robot(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "dancebench", "run", "--robot", "op3",
                           "--dance", "paper", "--out", str(out)], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1
    assert "eqs. 6-15" in done.stderr and "op3" in done.stderr
    assert not out.exists()
