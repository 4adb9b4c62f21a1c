"""Self-collision repair (dancebench.refine.collision_repair): its distances against MuJoCo's exact
geometry distance, its Jacobian against central differences, and its repairs against the
MuJoCo backend's own collision check."""

from __future__ import annotations

import numpy as np
import pytest
from engines import require

from dancebench.common.errors import RetargetError
from dancebench.data import clips
from dancebench.refine.collision_repair import (
    ARM_VARIABLES,
    collides,
    pair_distances,
    pair_distances_and_jacobian,
    repair_collisions,
    segment_distances,
)
from dancebench.refine.optimise import keypose_spacing
from dancebench.refine.variables import VARIABLES, variables_of
from dancebench.retarget.limits import clamp_to_limits
from dancebench.retarget.trajectory import keypose_trajectory
from dancebench.robots.nao import JOINT_NAMES, sample_configurations
from dancebench.robots.nao.collision_pairs import collision_pairs
from dancebench.run.pipeline import DanceInputs, MeterOptions, prepare_dance

LEGS = [n for n in JOINT_NAMES if "Hip" in n or "Knee" in n or "Ankle" in n]


def test_segment_distance_analytic_cases():
    p0, p1 = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    assert segment_distances(p0, p1, np.array([0.5, 1, -1.0]), np.array([0.5, 1, 1.0])) == 1.0
    assert segment_distances(p0, p1, np.array([2.0, 0, 0]), np.array([3.0, 0, 0])) == 1.0
    assert segment_distances(p0, p1, np.array([0.2, 0, 0]), np.array([0.8, 0, 0])) == 0.0


def test_distances_are_mujocos_exact_ones_when_apart_and_negative_exactly_when_overlapping():
    require("mujoco")
    import mujoco

    from dancebench.backends.mujoco_ import build_spec

    model = build_spec().compile()
    data = mujoco.MjData(model)
    pairs = collision_pairs()
    q = sample_configurations(120, seed=0)
    ours = pair_distances(q)
    reference = np.zeros_like(ours)
    scratch = np.zeros(6)
    geoms = [(model.geom(f"{a}_0").id, model.geom(f"{b}_0").id) for a, b in pairs]
    for i in range(120):
        for name in JOINT_NAMES:
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q[name][i]
        mujoco.mj_kinematics(model, data)
        for k, (ga, gb) in enumerate(geoms):
            reference[i, k] = mujoco.mj_geomDistance(model, data, ga, gb, 1.0, scratch)
    apart = reference > 0
    assert (~apart).sum() > 20  # the random poses do overlap, or this would test nothing
    np.testing.assert_allclose(ours[apart], reference[apart], atol=1e-9)
    np.testing.assert_array_equal(ours < 0, reference < 0)


def test_the_broad_phase_is_exact_where_it_matters_and_a_lower_bound_elsewhere():
    """``exact_below`` per pose: every pose whose bounding spheres come within it gets the
    exact distance (the same number as without a broad phase), the others the gap between
    the spheres, never more than the exact distance and above the threshold."""
    q = sample_configurations(400, seed=3)
    exact = pair_distances(q)
    quick = pair_distances(q, exact_below=0.04)
    assert quick.shape == exact.shape
    assert np.all(quick <= exact + 1e-12)
    same = quick == exact
    assert np.all(same | (quick > 0.04))  # a lower bound only where the spheres are apart
    assert np.all(same[exact <= 0.04])  # every distance under the threshold is exact
    assert 0.05 < same.mean() < 0.95  # both kinds occur in this sample


def test_the_hand_inside_the_torso_case_of_the_engine_notes():
    """Left arm down, elbow fully bent: every engine reports hand-torso at 54.9 mm."""
    from dancebench import backends

    pose = {"LShoulderPitch": 1.5, "LElbowRoll": -1.54462}
    angles = {n: np.atleast_1d(pose.get(n, 0.0)) for n in JOINT_NAMES}
    d = dict(zip(collision_pairs(), pair_distances(angles)[0], strict=True))
    assert d[("l_wrist", "torso")] < 0
    if "mujoco" in backends.available() and backends.available()["mujoco"] is None:
        engine = backends.make("mujoco")
        engine.set_joint_positions(pose)
        found = {(a, b) for a, b, _ in engine.self_collisions()}
        assert found == {pair for pair, value in d.items() if value < 0}


def test_jacobian_matches_central_differences_for_separated_pairs():
    x = variables_of(sample_configurations(6, seed=3))
    pairs = collision_pairs()
    distance, jac = pair_distances_and_jacobian(x, pairs, VARIABLES)
    h = 1e-6
    for v in range(len(VARIABLES)):
        up, down = x.copy(), x.copy()
        up[:, v] += h
        down[:, v] -= h
        numeric = (pair_distances_and_jacobian(up, pairs, VARIABLES)[0]
                   - pair_distances_and_jacobian(down, pairs, VARIABLES)[0]) / (2 * h)  # fmt: skip
        apart = distance > 1e-4
        np.testing.assert_allclose(jac[..., v][apart], numeric[apart], atol=1e-7)


@pytest.fixture(scope="module")
def salsa_lead():
    """The salsa lead, optimised and balance-refined, before any collision repair: its left
    wrist passes through the torso."""
    from dancebench.refine.balance import refine_balance

    # at 82 bpm (the salsa's half-tempo runner-up) the arms pass through the trunk; the pinned
    # grid keeps this a colliding start whatever the motion tempo estimate picks
    dance = prepare_dance(DanceInputs(clips()[2], retarget="optimised", dance="paper",
                                      meter=MeterOptions(bpm=82.0, offset_s=0.0)),
                          with_table=False)  # fmt: skip
    spacing = keypose_spacing(dance.meter, float(dance.motion.times[-1]))
    refined = refine_balance(dance.retargeting.angles, spacing)
    return dance, spacing, refined.angles


def test_repair_moves_the_arms_until_no_frame_collides(salsa_lead):
    dance, spacing, angles = salsa_lead
    assert collides(angles)
    repair = repair_collisions(angles, spacing, joints=ARM_VARIABLES, target=dance.keyposes.points)
    assert repair.colliding_before and "l_wrist|torso" in repair.pairs_before
    assert not collides(repair.angles) and repair.min_distance_m > 0
    for name in LEGS:
        np.testing.assert_array_equal(repair.angles[name], angles[name])
    trajectory = keypose_trajectory(repair.angles, dance.meter, float(dance.motion.times[-1]))
    assert trajectory.velocity_violations == ()
    # the oracle: MuJoCo's exact geometry on every 100 Hz frame of the first bars
    from dancebench import backends

    require("mujoco")
    engine = backends.make("mujoco")
    for k in range(0, 400):
        engine.set_joint_positions({n: trajectory.angles[n][k] for n in JOINT_NAMES})
        assert engine.self_collisions() == [], trajectory.times[k]
    assert repair.eq16_mm["arms"].mean() >= repair.start_eq16_mm["arms"].mean() - 1e-9


def test_collision_free_key_poses_are_left_alone():
    q = clamp_to_limits({n: np.zeros(8) for n in JOINT_NAMES})  # NAO standing straight
    repair = repair_collisions(q, np.full(8, 0.15))
    assert repair.colliding_before == ()
    for name in JOINT_NAMES:
        np.testing.assert_array_equal(repair.angles[name], q[name])


def test_unknown_joints_are_refused():
    with pytest.raises(RetargetError, match="HeadYaw"):
        repair_collisions({n: np.zeros(8) for n in JOINT_NAMES}, 0.15, joints=("HeadYaw",))
