"""The stepping dance (the default refined dance), read back from its commanded joint angles
alone: the floating base the angles make with the floor puts each foot where the plan says,
lifted by the plan's height, on its own side, the soles never overlapping, and the whole-body
ZMP inside the feet on the floor."""

from __future__ import annotations

import numpy as np
import pytest
from stances import stance_with_margin

from dancebench.data import clips
from dancebench.mocap.support import BOTH
from dancebench.run.pipeline import DanceInputs, prepare_dance
from dancebench.stepping import check as stepping_check
from dancebench.stepping.check import check_stepping, floating_base
from dancebench.stepping.footsteps import outline, polygon_gap, relative
from dancebench.stepping.swing import foot_tracks

SALSA = next(c for c in clips() if "salsa_lead" in c.name)
FOLLOW = next(c for c in clips() if "salsa_follow" in c.name)


@pytest.fixture(scope="module")
def salsa():
    return prepare_dance(DanceInputs(mocap=SALSA), with_table=False)


def test_the_default_dance_steps_and_passes_its_own_check(salsa):
    stepping = salsa.stepping
    assert stepping is not None and stepping.dance is not None and stepping.check.ok
    plan = stepping.dance.plan
    assert len(plan.steps) >= 10
    assert stepping.check.single_support_fraction >= 0.15
    assert stepping.check.zmp_margin_m >= stepping_check.MARGIN
    assert stepping.check.reference_margin_m >= stepping_check.REFERENCE_MARGIN


def test_each_foot_lands_where_the_plan_puts_it_from_the_other_foot(salsa):
    """Read from the commanded angles alone: the landed foot relative to the support foot is
    the plan's step (a swing with the sign of dy flipped, or landing anywhere else, fails)."""
    from dancebench.robots.nao import JOINT_NAMES
    from dancebench.robots.nao.kinematics import link_poses

    made = salsa.stepping.dance
    base = floating_base(made.q)
    ankle = {}
    poses = link_poses(dict(zip(JOINT_NAMES, made.q.T, strict=True)))
    for j, link in enumerate(("l_ankle", "r_ankle")):
        p = base.position + np.einsum("tij,tj->ti", base.rotation, poses[link][1])
        r = base.rotation @ poses[link][0]
        ankle[j] = np.column_stack([p[:, :2], np.arctan2(r[:, 1, 0], r[:, 0, 0])])
    for step in made.plan.steps:
        k = int(np.searchsorted(made.times, step.land_s + 0.02))
        j = 0 if step.foot == "left" else 1
        landed = relative(ankle[j][k], ankle[1 - j][k])
        assert landed[:2] == pytest.approx([step.dx_m, step.dy_m], abs=1e-3)
        assert landed[2] == pytest.approx(step.dtheta_rad, abs=1e-3)
        assert np.sign(landed[1]) == (1 if step.foot == "left" else -1)


def test_each_swing_lifts_the_foot_by_the_plans_height_and_no_more(salsa):
    """The swing sole's highest point over the floor during its step, from the commanded
    angles, is the plan's swing height (half the lift, or none, fails)."""
    made = salsa.stepping.dance
    base = floating_base(made.q)
    for step in made.plan.steps:
        j = 0 if step.foot == "left" else 1
        during = (made.times > step.lift_s) & (made.times < step.land_s)
        apex = base.corners[during, j, :, 2].min(axis=1).max()
        assert apex == pytest.approx(step.height_m, abs=1e-3)
        # on the floor before the lift and after the touchdown
        before = int(np.searchsorted(made.times, step.lift_s)) - 1
        after = int(np.searchsorted(made.times, step.land_s)) + 1
        assert base.on_floor[before, j] and base.on_floor[after, j]


def _torso_over_its_ceiling(q: np.ndarray) -> float:
    """[m] how far the torso, on the floating base the commanded angles make with the floor,
    comes over the within-reach ceiling: TORSO_RANGE's top less LEAN_REACH_MARGIN less the
    far hip's raise by the torso's roll (its 50 mm half spacing x |sin roll|)."""
    from dancebench.stepping.dance import LEAN_REACH_MARGIN, TORSO_RANGE

    base = floating_base(q)
    roll = np.arctan2(base.rotation[:, 2, 1], base.rotation[:, 2, 2])
    ceiling = TORSO_RANGE[1] - LEAN_REACH_MARGIN - 0.05 * np.abs(np.sin(roll))
    return float(np.max(base.position[:, 2] - ceiling))


def test_the_first_dance_keeps_the_torso_within_the_leans_reach(salsa):
    """Read from the commanded angles: the default dance (no fallback) keeps its torso under
    the within-reach ceiling at every sample, where the same plan at the dancer's height goes
    over it (so the bound binds on this clip; a ceiling with the raise's sign flipped, or
    left off, fails)."""
    from dancebench.stepping.dance import stepping_dance

    stepping = salsa.stepping
    assert stepping.fallbacks == ()
    assert _torso_over_its_ceiling(stepping.dance.q) <= 2e-4  # the reconstruction's rounding
    tall = stepping_dance(stepping.arms, salsa.keyposes.points, salsa.tga, salsa.meter,
                          float(salsa.motion.times[-1]), plan=stepping.dance.plan)  # fmt: skip
    assert _torso_over_its_ceiling(tall.q) > 0.002


def test_the_soles_never_overlap_and_the_swing_stays_on_its_side(salsa):
    made = salsa.stepping.dance
    tracks = foot_tracks(made.plan, made.times)
    gaps = [polygon_gap(outline(tracks["left"][k, [0, 1, 3]], "left"),
                        outline(tracks["right"][k, [0, 1, 3]], "right"))
            for k in range(0, len(made.times), 3)]  # fmt: skip
    assert min(gaps) > 0.0
    for step in made.plan.steps:
        j = 0 if step.foot == "left" else 1
        during = (made.times > step.lift_s) & (made.times < step.land_s)
        side = np.array([relative(tracks[("left", "right")[j]][k, [0, 1, 3]],
                                  tracks[("left", "right")[1 - j]][k, [0, 1, 3]])[1]
                         for k in np.flatnonzero(during)])  # fmt: skip
        assert (np.sign(side) == (1 if j == 0 else -1)).all()


def test_the_check_finds_the_floating_base_the_plan_planned(salsa):
    made = salsa.stepping.dance
    base = floating_base(made.q)
    assert np.abs(base.position - made.base_position).max() < 2e-3
    found = base.on_floor[:, 0] * 1 + base.on_floor[:, 1] * 2
    planned = made.plan.support_at(made.times)
    up = np.stack([made.tracks[f][:, 2] > 2 * stepping_check.ON_FLOOR
                   for f in ("left", "right")], axis=1)  # a swing sole clear of the floor
    clear = up.any(axis=1) | (planned == BOTH)
    assert (found[clear] == planned[clear]).all()
    assert salsa.stepping.check.contact_mismatch == 0


def test_the_check_fails_a_dance_that_drops_the_balance(salsa):
    """The same steps with the CoM left where it stands (no weight shift): the whole-body ZMP
    leaves the single support's sole and the check says so."""
    from dancebench.stepping.dance import _soles
    from dancebench.stepping.whole_body import solve

    made = salsa.stepping.dance
    still = np.tile(made.com[:1, :2], (len(made.times), 1))
    support = made.plan.support_at(made.times)
    in_air = np.stack([(support & 1) == 0, (support & 2) == 0], axis=1)
    unbalanced = solve(made.q, _soles(made.tracks), still, made.base_position[:, 2],
                       in_air=in_air)  # fmt: skip
    check = check_stepping(made.times, unbalanced.q, made.plan, made.tracks,
                           made.zmp_reference)  # fmt: skip
    assert not check.ok and check.zmp_outside > 0
    assert any("ZMP" in f for f in check.failures())


def _still(target_m: float):
    """``stance_with_margin(target_m)`` held for 11 samples at 100 Hz: (times, q (11, 26),
    the margin worked out by hand [m])."""
    from dancebench.refine.variables import angles_of
    from dancebench.robots.nao import JOINT_NAMES

    x, margin = stance_with_margin(target_m)
    angles = angles_of(x)
    q = np.tile([float(angles[name][0]) for name in JOINT_NAMES], (11, 1))
    return np.arange(11) / 100.0, q, margin


@pytest.mark.parametrize("inside_mm", [0.02, 5.0, 10.0, 14.0])
def test_the_check_fails_a_zmp_barely_inside_the_soles(inside_mm):
    """A stance still on both soles with its whole-body ZMP 0.02 to 14 mm inside the
    polygon: inside, but under MARGIN (15 mm), so the check fails on the ZMP alone, from the
    first sample (a margin in mm compared with MARGIN in metres passes it as 20 mm and
    more)."""
    times, q, margin = _still(inside_mm / 1e3)
    assert margin == pytest.approx(inside_mm / 1e3, abs=1e-7)
    check = check_stepping(times, q)
    assert check.zmp_margin_m == pytest.approx(margin, abs=1e-6)  # metres, as named
    assert check.zmp_outside == 0
    assert not check.ok
    (failure,) = check.failures()
    assert failure.startswith(f"whole-body ZMP {inside_mm:.1f} mm inside at worst")
    assert check.first_failure_s == 0.0


@pytest.mark.parametrize("inside_mm", [16.0, 20.0, 40.0])
def test_the_check_passes_a_zmp_comfortably_inside_the_soles(inside_mm):
    """The same stance with its ZMP MARGIN + 1 mm and more inside passes every check."""
    times, q, margin = _still(inside_mm / 1e3)
    check = check_stepping(times, q)
    assert check.zmp_margin_m == pytest.approx(inside_mm / 1e3, abs=1e-6)
    assert check.zmp_margin_m >= stepping_check.MARGIN
    assert check.ok and check.failures() == [] and check.first_failure_s is None, check


@pytest.mark.parametrize(("inside_mm", "ok"), [(0.02, False), (10.0, False), (14.0, False),
                                               (16.0, True), (40.0, True)])  # fmt: skip
def test_the_check_holds_the_zmp_reference_to_its_margin(inside_mm, ok):
    """A plan without steps (both soles down all along, the left at the origin, the right
    STANCE beside it: the planned polygon is the rectangle of SOLE_CORNERS x from the heel
    to the toe) and a ZMP reference held ``inside_mm`` ahead of the heels, midway between the
    feet; the stance itself 40 mm inside. Under REFERENCE_MARGIN (15 mm) the reference alone
    fails the check; over it, everything passes."""
    from dancebench.refine.balance import STANCE
    from dancebench.robots.nao.description import SOLE_CORNERS
    from dancebench.stepping.plan import StepPlan

    times, q, _ = _still(0.040)
    plan = StepPlan(steps=(), start={"left": (0.0, 0.0, 0.0), "right": (0.0, STANCE[1], 0.0)},
                    human_changes=0, merged=0, held=0, keypose_times=np.zeros(0),
                    keypose_support=np.zeros(0, dtype=int))  # fmt: skip
    heel = min(c[0] for c in SOLE_CORNERS)
    reference = np.tile([heel + inside_mm / 1e3, 0.5 * STANCE[1]], (len(times), 1))
    check = check_stepping(times, q, plan, foot_tracks(plan, times), reference)
    assert check.reference_margin_m == pytest.approx(inside_mm / 1e3, abs=1e-9)
    assert check.contact_mismatch == 0 and check.zmp_margin_m >= stepping_check.MARGIN
    assert check.ok == ok
    assert check.failures() == ([] if ok else [f"ZMP reference {inside_mm:.1f} mm inside at "
                                               "worst"])  # fmt: skip


@pytest.mark.slow  # a long run: in the slow set CI runs once
@pytest.mark.parametrize("variant", ["mirrored", "warp0.8", "warp1.25", "seed3"])
def test_variants_of_a_clip_dance_with_steps(variant, tmp_path):
    from dancebench.mocap.variants import mirrored, time_warped

    text = FOLLOW.read_text()
    seed = 0
    if variant == "mirrored":
        text = mirrored(text)
    elif variant.startswith("warp"):
        text = time_warped(text, float(variant[4:]))
    else:
        seed = 3
    path = tmp_path / f"{variant}.bvh"
    path.write_text(text)
    dance = prepare_dance(DanceInputs(mocap=path, seed=seed), with_table=False)
    stepping = dance.stepping
    assert stepping.dance is not None, stepping.fallbacks
    assert stepping.check.ok
    assert len(stepping.dance.plan.steps) >= 10
    assert stepping.dance.plan.kept_ratio > 0.4
    support = stepping.dance.plan.support_at(stepping.dance.times)
    assert np.mean(support != BOTH) >= 0.15
