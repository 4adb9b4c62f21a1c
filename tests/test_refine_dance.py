"""The refined dance (dancebench.refine.dance): its ZMP kernel against the time-sampled
cart-table ZMP, its result checked independently on the 100 Hz trajectory (kinematic ZMP,
clearance, limits, feet), the fallback that always ends feasible, and the legs' measures."""

from __future__ import annotations

import numpy as np
import pytest
from stances import stance_with_margin

import dancebench.refine.dance as refine
from dancebench.data import clips
from dancebench.meter.beats import meter_from_bpm
from dancebench.refine.balance import STANCE, feet_and_com, leg_angles
from dancebench.refine.collision_repair import pair_distances
from dancebench.refine.path_balance import com_from_left_sole, segment_com, segment_zmp
from dancebench.refine.variables import variables_of
from dancebench.retarget.kinematic_balance import kinematic_balance
from dancebench.retarget.leg_motion import legs_motion_ratio, single_support_kept
from dancebench.retarget.limits import joint_limit_violations, velocity_violations
from dancebench.retarget.trajectory import build_trajectory
from dancebench.robots.nao import JOINT_NAMES, sample_configurations
from dancebench.run.pipeline import DanceInputs, prepare_dance

SALSA = next(c for c in clips() if "salsa_lead" in c.name)


def _q(angles) -> np.ndarray:
    return np.stack([angles[n] for n in JOINT_NAMES], axis=1)


@pytest.fixture(scope="module")
def salsa():
    return prepare_dance(DanceInputs(SALSA, dance="standing"), with_table=False)


def test_com_jacobian_matches_finite_differences():
    x = variables_of(sample_configurations(5, 3))
    _, jac = com_from_left_sole(x, jacobian=True)
    h = 1e-6
    for k in range(x.shape[1]):
        step = np.zeros(x.shape[1])
        step[k] = h
        numeric = (com_from_left_sole(x + step) - com_from_left_sole(x - step)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], numeric, atol=1e-8)


def _planted_transition(arms: np.ndarray) -> np.ndarray:
    """Variables (2, 19) of a transition with these arms (2, 8) [rad] and the pelvis swaying
    and squatting over planted feet."""
    from dancebench.refine.balance import LEG_VARIABLES
    from dancebench.refine.variables import VARIABLES

    x = np.zeros((2, 19))
    x[:, :8] = arms
    legs = leg_angles(np.array([[0.01, -0.03, 0.31], [-0.01, -0.07, 0.29]]))
    for name in LEG_VARIABLES:
        x[:, VARIABLES.index(name)] = legs[name]
    return x


def test_segment_zmp_is_the_cart_table_zmp_of_the_sampled_transition():
    """One sine transition with the pelvis swaying and squatting over planted feet, sampled
    at 5 kHz in time and differentiated there (common.balance.cart_table_zmp over the left
    sole), against the closed form along the segment."""
    arms = variables_of(sample_configurations(2, 7))[:, :8]
    x = _planted_transition(arms)
    duration = 0.2
    times = np.linspace(0.0, duration, 1001)
    w = 0.5 - 0.5 * np.cos(np.pi * times / duration)
    path = x[0] + (x[1] - x[0]) * w[:, None]
    from dancebench.common.balance import cart_table_zmp

    com = com_from_left_sole(path)
    reference = cart_table_zmp(com, times, 0.0)
    closed = segment_zmp(segment_com(x[:1], x[1:], samples=400), np.array([[duration]]))[0, 0]
    grid = np.linspace(0.0, 1.0, 401)
    for k in (100, 300, 500, 700, 900):  # away from the one-sided ends of np.gradient
        j = int(np.argmin(np.abs(grid - w[k])))
        np.testing.assert_allclose(closed[j], reference[k], atol=1.5e-3)


def test_segment_zmp_plus_its_offset_is_the_whole_body_zmp_of_the_sampled_transition():
    """As above, with the arms swinging: the closed form's cart-table ZMP plus
    segment_zmp_offset against the whole-body ZMP of the transition sampled in time
    (kinematic_balance.trajectory_zmp over the left sole, itself checked against MuJoCo)."""
    from dancebench.refine.path_balance import segment_zmp_offset
    from dancebench.refine.variables import angles_of
    from dancebench.retarget.kinematic_balance import trajectory_zmp
    from dancebench.robots.nao.kinematics import frame_positions

    arms = variables_of(sample_configurations(2, 11))[:, :8]
    arms[1] = arms[0] + 0.4 * (arms[1] - arms[0])  # a swing a dance could ask for
    x = _planted_transition(arms)
    duration = 0.3
    times = np.linspace(0.0, duration, 1501)
    w = 0.5 - 0.5 * np.cos(np.pi * times / duration)
    angles = angles_of(x[0] + (x[1] - x[0]) * w[:, None])
    sole = frame_positions(angles)["LSole"]
    reference = trajectory_zmp(times, angles, sole, np.zeros(len(times)))
    spacing = np.array([[duration]])
    samples = 400
    cart = segment_zmp(segment_com(x[:1], x[1:], samples=samples), spacing)[0, 0]
    offset = segment_zmp_offset(x[:1], x[1:], spacing, samples=samples)[0, 0]
    grid = np.linspace(0.0, 1.0, samples + 1)
    worst_offset = 0.0
    for k in (150, 450, 750, 1050, 1350):
        j = int(np.argmin(np.abs(grid - w[k])))
        np.testing.assert_allclose(cart[j] + offset[j], reference[k], atol=1.5e-3)
        worst_offset = max(worst_offset, float(np.abs(offset[j]).max()))
    assert worst_offset > 5e-3  # the arms' momentum matters here: the test can tell


def test_the_safe_stance_passes_every_check(salsa):
    """The fallback's floor: a constant stance stands, is collision-free and within limits."""
    duration = float(salsa.motion.times[-1])
    x = refine.pose_variables(np.tile(refine.safe_stance(), (8, 1)))
    check = refine.check_dance(x, salsa.meter, duration)
    assert check.ok, check


@pytest.mark.parametrize(("inside_mm", "ok"), [(0.02, False), (10.0, False), (19.5, False),
                                               (21.0, True), (40.0, True)])  # fmt: skip
def test_the_dance_check_holds_the_zmp_and_com_to_the_margin(inside_mm, ok):
    """Eight key-poses of one still stance whose CoM, and so its kinematic ZMP, is
    ``inside_mm`` inside both soles (worked out by hand, tests/stances.py): the check reports
    the margins in metres and fails under MARGIN (20 mm, less its 0.1 mm slack); a margin in
    mm against MARGIN in metres would pass even 0.02 mm."""
    x, margin = stance_with_margin(inside_mm / 1e3)
    meter = meter_from_bpm(120.0, 0.0, 2.0)
    check = refine.check_dance(np.tile(x, (8, 1)), meter, 2.0)
    assert check.zmp_margin_m == pytest.approx(margin, abs=1e-6)
    assert check.com_margin_m == pytest.approx(margin, abs=1e-6)
    assert check.ok == ok, check


@pytest.mark.parametrize(("inside_mm", "ok"), [(25.0, False), (35.0, True)])
def test_the_dance_check_holds_the_zmp_to_the_margin_where_the_com_is_inside(inside_mm, ok):
    """Key-poses swaying the CoM between ``inside_mm`` and 1 mm more inside, a key-pose each
    quarter beat at 120 bpm: the sway's acceleration carries the kinematic ZMP about 10 mm
    further out than the CoM goes. At 25 mm the CoM keeps MARGIN (20 mm) but the ZMP does
    not, and the ZMP alone fails the check; at 35 mm both keep it."""
    (near, margin), (far, _) = stance_with_margin(inside_mm / 1e3), stance_with_margin(
        inside_mm / 1e3 + 0.001)  # fmt: skip
    check = refine.check_dance(np.concatenate([near, far] * 4), meter_from_bpm(120.0, 0.0, 2.0),
                               2.0)  # fmt: skip
    assert check.com_margin_m == pytest.approx(margin, abs=1e-6)
    assert check.com_margin_m >= refine.MARGIN
    assert 0.0 < check.zmp_margin_m < check.com_margin_m - 0.005
    assert (check.zmp_margin_m >= refine.MARGIN) == ok
    assert check.ok == ok, check


@pytest.mark.parametrize(("com_mm", "ok"), [(0.02, False), (10.0, False), (19.5, False),
                                            (21.0, True), (40.0, True)])  # fmt: skip
def test_the_dance_check_holds_the_com_to_the_margin_on_its_own(monkeypatch, com_mm, ok):
    """The CoM condition by itself: a sine-blended key-pose trajectory has its CoM extremes at
    key-poses, where the ZMP is always further out, so no real trajectory lets the CoM fail
    alone. Here the kinematic balance of a stance 40 mm inside is kept, ZMP included, and
    only its CoM margin is set to ``com_mm``: a CoM compared in mm against MARGIN in metres
    (or left out) passes 0.02 mm."""
    from dancebench.retarget import kinematic_balance as kb

    real = kb.kinematic_balance

    def com_at(times, q):
        out = dict(real(times, q))
        out["com_margin_min_mm"] = com_mm
        return out

    monkeypatch.setattr(kb, "kinematic_balance", com_at)
    x, margin = stance_with_margin(0.040)
    check = refine.check_dance(np.tile(x, (8, 1)), meter_from_bpm(120.0, 0.0, 2.0), 2.0)
    assert check.zmp_margin_m == pytest.approx(margin, abs=1e-6)
    assert check.com_margin_m == pytest.approx(com_mm / 1e3, abs=1e-9)
    assert check.ok == ok, check


def test_refined_salsa_checked_independently(salsa):
    """Every constraint on the whole played trajectory, with the checks of other modules."""
    r, trajectory = salsa.refinement, salsa.trajectory
    assert r is not None and r.check.ok
    # the solve itself gets there on the bundled salsa, nothing shrunk: a constraint modelled
    # wrongly in the solve (e.g. the effort at a transition's end with the wrong sign: shrink
    # 0.75) shows here, though the fallback would still end feasible
    assert r.solved_check.ok and r.shrink == 1.0, r.solved_check
    times = trajectory.times
    # the kinematic ZMP at 1 kHz (time differences, over the planted sole)
    fine_t, fine = build_trajectory(trajectory.keypose_angles, salsa.meter, float(times[-1]),
                                    1000.0)  # fmt: skip
    fine_balance = kinematic_balance(fine_t, _q(fine))
    assert fine_balance["zmp_margin_min_mm"] >= 1e3 * refine.MARGIN - 0.5
    assert fine_balance["com_margin_min_mm"] >= 1e3 * refine.MARGIN
    assert fine_balance["single_support_fraction"] == 0.0
    # the whole-body ZMP between the ankles' lines: the weight split between them leaves
    # each sole at least SOLE_LOAD of it (a solve target: within 2 % here)
    from dancebench.retarget.kinematic_balance import commanded_zmp, floor_contact
    from dancebench.robots.nao.kinematics import frame_positions

    _, floor, on_floor = floor_contact(fine)
    zmp = commanded_zmp(fine_t, fine, floor, on_floor)
    soles = frame_positions(fine)
    right_share = (soles["LSole"][:, 1] - zmp[:, 1]) / (soles["LSole"][:, 1] - soles["RSole"][:, 1])
    assert right_share.min() >= refine.SOLE_LOAD - 0.02 and right_share.max() <= 1.0 - (
        refine.SOLE_LOAD - 0.02), (right_share.min(), right_share.max())
    assert not joint_limit_violations(trajectory.keypose_angles)
    assert not velocity_violations(times, trajectory.angles)
    # clearance at every 100 Hz sample, on the shared pair list
    assert pair_distances(trajectory.angles).min() >= refine.CLEARANCE - 1e-6
    # both soles flat, at the stance, at every sample
    feet = feet_and_com(trajectory.angles)
    assert np.abs(feet["LSole_rot"]).max() < 1e-6 and np.abs(feet["RSole_rot"]).max() < 1e-6
    assert np.abs(feet["RSole"] - feet["LSole"] - STANCE).max() < 3e-3
    # the legs really move (squat and sway): not frozen (the old --balance: 0.004 rad of leg
    # motion, a ratio near 0.002); at the salsa's estimated 164 bpm the ratio is 0.12: the
    # issue's 0.5 is not met (README)
    assert legs_motion_ratio(trajectory.angles, salsa.paper_trajectory.angles) > 0.05
    # every arm motor within its planned torque (dancebench.robots.nao.arm_effort)
    from dancebench.refine.dance_check import arm_effort_excess

    assert arm_effort_excess(times, trajectory.angles) <= 0.0
    assert single_support_kept(salsa.paper_trajectory.angles,
                               salsa.paper_trajectory.angles) in (None, 1.0)  # fmt: skip


def test_only_the_arm_in_a_short_pair_retreats():
    """The fallback's first resort moves the arm(s) whose links are in the pairs left short:
    the right arm for a right wrist near the right thigh, both for wrists near each other,
    all arm joints when no arm link is in the pair."""
    right = np.array([v.startswith("R") for v in refine.ARM_VARIABLES])
    assert right.sum() == 4
    np.testing.assert_array_equal(refine._short_arms(("RThigh|r_wrist",)), right)
    np.testing.assert_array_equal(refine._short_arms(("LForeArm|torso",)), ~right)
    assert refine._short_arms(("l_wrist|r_wrist",)).all()
    assert refine._short_arms(("LThigh|RThigh",)).all()


@pytest.mark.slow
def test_a_pair_left_short_is_cleared_by_the_local_polish(monkeypatch):
    """A pair left short of its clearance at a few key-poses by the whole-problem stages is
    cleared by the polish of those key-poses' arms alone, so nothing is shrunk. Made so on
    purpose, not by the last bits of one clip: the check asks 2 mm more than the whole
    problem aims for (so every pair that binds there ends 2 mm short) and the stiffer whole
    stages are off; the polish aims further."""
    from dancebench.refine import dance_check

    sizes = []
    real = refine.least_squares

    def counted(fun, x0, **kwargs):
        sizes.append(len(x0))
        return real(fun, x0, **kwargs)

    monkeypatch.setattr(refine, "least_squares", counted)
    monkeypatch.setattr(refine, "POLISH", 0)
    monkeypatch.setattr(dance_check, "CLEARANCE", refine.SOLVE_CLEARANCE + 0.002)
    dance = prepare_dance(DanceInputs(SALSA, dance="standing"), with_table=False)
    r = dance.refinement
    assert r.solved_check.ok and r.shrink == 1.0, r.solved_check
    assert r.check.ok and r.check.clearance_m >= dance_check.CLEARANCE
    # the polish ran: a solve over the arm joints (8 per key-pose) of the key-poses left
    # short only, not the whole problem (at the default meter all 8 key-poses bind: 64 of 88)
    whole = max(sizes)
    assert sizes[-1] < whole and sizes[-1] % 8 == 0, sizes
    assert sizes[-1] // 8 <= whole // 11, sizes  # no more key-poses than the dance has


def test_a_failed_solve_still_ends_feasible(salsa, monkeypatch):
    """With the constraints switched off in the solve, the result breaks them; the fallback
    must shrink it until the whole trajectory passes."""
    monkeypatch.setattr(refine, "WEIGHTS", (0.0,))
    duration = float(salsa.motion.times[-1])
    r = refine.refine_dance(salsa.retargeting.angles, salsa.keyposes.points, salsa.meter,
                            duration)  # fmt: skip
    assert not r.solved_check.ok
    assert r.check.ok and r.shrink < 1.0
    assert r.check == refine.check_dance(variables_of(r.angles), salsa.meter, duration)


def test_the_solve_jacobian_matches_finite_differences(salsa):
    """Every residual block of the refinement (eq. 16, velocity, arm effort, leg limits and
    reach, support, clearance) against central differences, at a start where the effort,
    support and clearance hinges are active."""
    from dancebench.refine.optimise import keypose_spacing
    from dancebench.retarget.similarity import TOTAL_LABELS, pairwise_distances
    from dancebench.robots.nao.collision_pairs import collision_pairs

    duration = float(salsa.motion.times[-1])
    paper = variables_of(salsa.paper_trajectory.keypose_angles)
    target = pairwise_distances({k: np.asarray(salsa.keyposes.points[k]) for k in TOTAL_LABELS},
                                TOTAL_LABELS)  # fmt: skip
    problem = refine._Problem(np.zeros_like(paper), target, keypose_spacing(salsa.meter, duration),
                              refine.spacing_range(salsa.meter, duration), collision_pairs(),
                              10.0, refine.SOLVE_CLEARANCE)  # fmt: skip
    u = refine._start(np.clip(paper, refine.LOWER, refine.UPPER))
    u[:, 8:] += np.random.default_rng(0).normal(0.0, 0.01, (len(u), 3))  # sway, squat
    flat = u.ravel()
    values, jac = problem.fun(flat), problem.jac(flat).toarray()
    step = np.random.default_rng(1).normal(size=flat.size) * 1e-7
    numeric = (problem.fun(flat + step) - problem.fun(flat - step)) / 2
    assert np.linalg.norm(numeric - jac @ step) < 1e-4 * np.linalg.norm(numeric)
    # the paper's arms ask beyond the effort budget: that block is active here
    from dancebench.refine.dance_check import arm_effort_excess

    paper_traj = salsa.paper_trajectory
    assert arm_effort_excess(paper_traj.times, paper_traj.angles) > 0.0
    assert (values > 0).sum() > len(u) * 136


def test_zmp_margin_keeps_each_sole_loaded_by_hand():
    """The support rectangle spans y = -150 ... +50 mm from the left sole (soles 100 mm
    apart, outer edges 50 mm from the ankles); the ankles are at 0 and -100 mm. Each sole
    keeping 10 % puts the ZMP within -90 ... -10 mm: 60 mm in from the rectangle's sides;
    half each, on the midline (100 mm); none, a ZMP allowed to the ankle's line (50 mm). The
    forward margin is the plain one."""
    from dancebench.refine.balance import _SUPPORT_HIGH, _SUPPORT_LOW

    np.testing.assert_allclose([_SUPPORT_LOW[1], _SUPPORT_HIGH[1]], [-0.150, 0.050], atol=1e-9)
    np.testing.assert_allclose(refine.zmp_margin(0.035, 0.10), [0.035, 0.060], atol=1e-12)
    np.testing.assert_allclose(refine.zmp_margin(0.035, 0.5), [0.035, 0.100], atol=1e-12)
    np.testing.assert_allclose(refine.zmp_margin(0.035, 0.0), [0.035, 0.050], atol=1e-12)
    np.testing.assert_allclose(refine.zmp_margin(0.070, 0.0), [0.070, 0.070], atol=1e-12)


def test_legs_motion_ratio_by_hand():
    t = np.linspace(0, 1, 101)
    reference = {n: np.zeros_like(t) for n in JOINT_NAMES}
    played = {n: np.zeros_like(t) for n in JOINT_NAMES}
    reference["LKneePitch"] = np.sin(2 * np.pi * t)
    played["LKneePitch"] = 0.5 * np.sin(2 * np.pi * t) + 0.3  # a constant offset is no motion
    played["LShoulderPitch"] = np.cos(2 * np.pi * t)  # arms do not count
    assert legs_motion_ratio(played, reference) == pytest.approx(0.5)
    assert legs_motion_ratio(played, played | {"LKneePitch": 0 * t}) is None


def test_a_repair_that_cannot_reach_its_clearance_reports_what_is_left(monkeypatch):
    """Issue 12 item 4: the repair returns the best poses and what is left, never raises."""
    import dancebench.refine.collision_repair as repair
    from dancebench.refine.optimise import keypose_spacing
    from dancebench.run.benchmark import refinement_record

    dance = prepare_dance(DanceInputs(SALSA, dance="paper"), with_table=False)
    monkeypatch.setattr(repair, "MAX_ROUNDS", 0)  # no round at all: nothing is repaired
    duration = float(dance.motion.times[-1])
    result = repair.repair_collisions(dance.trajectory.keypose_angles,
                                      keypose_spacing(dance.meter, duration))  # fmt: skip
    assert result.colliding_after and result.pairs_after and result.min_distance_m < 0
    assert set(result.pairs_after) <= set(result.pairs_before)
    record = refinement_record(type(dance)(**{**dance.__dict__, "collision_repair": result}))
    left = record["collisions_left"]
    assert left["pairs"] == list(result.pairs_after)
    assert left["keyposes"] == [k + 1 for k in result.colliding_after]
    assert left["depth_mm"] == pytest.approx(-1e3 * result.min_distance_m, abs=1e-3)


def test_dance_option_choices_and_combinations(capsys):
    from dancebench.cli import main

    assert main(["keyposes", "--balance"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dancebench: error:") and "--dance paper" in err[0]
    with pytest.raises(SystemExit):
        main(["keyposes", "--dance", "wild"])


@pytest.mark.slow
@pytest.mark.parametrize("clip", clips(), ids=lambda c: c.stem)
def test_the_refined_dance_stands_in_every_engine(clip):
    """The default dance of every bundled clip (seed 0) in every available engine: no fall,
    no self-collision frame in either mode, nothing commanded beyond a position or velocity
    limit, the centre of pressure at least 5 mm inside the feet."""
    from dancebench import backends
    from dancebench.run.benchmark import run_benchmark

    names = [n for n in backends.NAMES if n not in backends.unavailable]
    assert names, "no engine installed"
    result = run_benchmark(DanceInputs(clip, dance="standing"), names, jobs=2)
    for name in names:
        block = result.metrics["backends"][name]
        assert block["status"] == "ok", (name, block["reason"])
        assert block["dynamic"]["balance"]["fell"] is False, name
        for mode in ("kinematic", "dynamic"):
            assert block[mode]["self_collisions"]["frames"] == 0, (name, mode)
            assert block[mode]["limits_commanded"]["position_frames"] == 0, (name, mode)
            assert block[mode]["limits_commanded"]["velocity_frames"] == 0, (name, mode)
    assert result.metrics["refinement"]["feasible"] is True
    # the CoP stays >= 5 mm inside the feet in every engine (README: seeds 0-4; it touched
    # the edge with held replay targets, with one step's contacts read per sample (DART)
    # and with a sole unloaded by the dance (MuJoCo rocking from foot to foot))
    for name in names:
        balance = result.metrics["backends"][name]["dynamic"]["balance"]
        assert balance["cop_margin_min_mm"] >= 5.0, (name, balance)
