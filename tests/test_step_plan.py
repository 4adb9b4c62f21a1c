"""The step plan's rules on metrical supports made by hand: touchdowns on the beat grid, single
supports of 0.25 s at least, merged and held support changes counted, steps scaled to NAO."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.keyposes.support import ClassStep, MetricalSupport
from dancebench.meter.beats import meter_from_bpm
from dancebench.mocap.support import BOTH, LEFT, RIGHT
from dancebench.stepping.footsteps import STEP_X, STEP_Y, relative, step_gap
from dancebench.stepping.plan import (
    DOUBLE_SUPPORT_MIN_S,
    FIRST_LIFT_S,
    LAST_LAND_S,
    NAO_LEG_M,
    SINGLE_SUPPORT_MIN_S,
    STANCE_WIDTH,
    SWING_HEIGHT,
    nao_target,
    plan_steps,
    support_changes,
)


def metrical(support, steps=None, leg=0.8, hips=0.2) -> MetricalSupport:
    return MetricalSupport(np.array(support), steps or {}, leg, hips)


def test_a_flight_each_bar_is_planned_by_hand():
    """60 bpm, 2 beats a bar, key-poses every 0.25 s; the right foot up at classes 2-4 (the
    human lifts it midway between 0.25 and 0.5 s into the bar and lands it midway between 1.0
    and 1.25 s). The first flight cannot lift before 1 s: it lands on the next half-beat that
    leaves a 0.25 s single support, 1.5 s; the others lift with the human and land on the
    half-beat nearest the human's landing (1.125 s into the bar: 1.0)."""
    meter = meter_from_bpm(60.0, 0.0, 8.0, 2)
    plan = plan_steps(meter, 8.0, metrical([BOTH, BOTH, LEFT, LEFT, LEFT, BOTH, BOTH, BOTH]))
    got = [(s.foot, round(s.lift_s, 9), round(s.land_s, 9)) for s in plan.steps]
    assert got == [("right", 1.0, 1.5), ("right", 2.375, 3.0), ("right", 4.375, 5.0),
                   ("right", 6.375, 7.0)]  # fmt: skip
    assert plan.human_changes == 8 and plan.planned_changes == 8 and plan.kept_ratio == 1.0
    assert plan.merged == 0 and plan.held == 0
    support = plan.support_at(np.array([0.5, 1.2, 1.6, 2.5]))
    assert support.tolist() == [BOTH, LEFT, BOTH, LEFT]


def test_fast_flights_are_merged_or_held_and_counted():
    """240 bpm: key-poses 62.5 ms apart. Two right-foot flights one key-pose apart cannot have
    a double support between them: merged (their landing and lift: two changes). Feet
    swapping every key-pose (a support change every 62.5 ms) cannot all be danced with single
    supports of 0.25 s: most are held. A lone short flight is kept: NAO lifts up to a beat
    earlier so that its single support lasts 0.25 s."""
    meter = meter_from_bpm(240.0, 0.0, 6.0, 2)
    merged = plan_steps(meter, 6.0, metrical([BOTH, LEFT, LEFT, BOTH, LEFT, LEFT, LEFT, LEFT]))
    assert merged.merged > 0
    assert merged.planned_changes + merged.merged + merged.held == merged.human_changes
    swapping = plan_steps(meter, 6.0, metrical([LEFT, RIGHT] * 4))
    assert swapping.held > swapping.planned_changes
    assert swapping.kept_ratio < 0.5
    lone = plan_steps(meter, 6.0, metrical([BOTH, BOTH, BOTH, LEFT, BOTH, BOTH, BOTH, BOTH]))
    # a flight every 0.5 s bar: all but the two before the first lift at 1 s and the one
    # landing after the last 0.3 s
    assert lone.held == 2 * 3 and lone.planned_changes == lone.human_changes - 6
    for step in lone.steps:
        assert step.land_s - step.lift_s == pytest.approx(SINGLE_SUPPORT_MIN_S, abs=0.07)


@pytest.mark.parametrize("bpm", [80.0, 110.0, 164.0])
@pytest.mark.parametrize("support", [
    [BOTH, LEFT, LEFT, RIGHT, RIGHT, BOTH, BOTH, LEFT],
    [BOTH, RIGHT, RIGHT, RIGHT, LEFT, LEFT, LEFT, LEFT],
    [LEFT, LEFT, BOTH, RIGHT, RIGHT, RIGHT, BOTH, BOTH],
])  # fmt: skip
def test_every_plan_keeps_the_timing_rules(bpm, support):
    duration = 12.0
    meter = meter_from_bpm(bpm, 0.1, duration, 2)
    plan = plan_steps(meter, duration, metrical(support))
    beat = 60.0 / bpm
    half_beats = 0.1 + 0.5 * beat * np.arange(-4, 4 * duration / beat)
    previous_land = -np.inf
    for step in plan.steps:
        assert np.min(np.abs(half_beats - step.land_s)) < 1e-9  # on a beat or a half-beat
        assert step.land_s - step.lift_s >= SINGLE_SUPPORT_MIN_S - 1e-9
        assert step.lift_s - previous_land >= DOUBLE_SUPPORT_MIN_S - 1e-9
        assert step.lift_s >= FIRST_LIFT_S - 1e-9
        assert step.land_s <= duration - LAST_LAND_S + 1e-9
        previous_land = step.land_s
        assert SWING_HEIGHT[0] <= step.height_m <= SWING_HEIGHT[1]
    assert plan.planned_changes + plan.merged + plan.held == plan.human_changes


def test_placements_are_in_naos_range_from_the_other_foot():
    rng = np.random.default_rng(1)
    steps = {(foot, c): ClassStep(0, 0, 0, 0.05, 1, (rng.normal(0, 0.3),
                                                       side * rng.uniform(0.0, 0.4),
                                                       rng.normal(0, 0.5)))
             for foot, side in (("left", 1), ("right", -1)) for c in range(8)}  # fmt: skip
    meter = meter_from_bpm(100.0, 0.0, 20.0, 2)
    plan = plan_steps(meter, 20.0, metrical([BOTH, LEFT, LEFT, LEFT, BOTH, RIGHT, RIGHT,
                                             RIGHT], steps))  # fmt: skip
    assert len(plan.steps) > 10
    for step in plan.steps:
        side = 1 if step.foot == "left" else -1
        move = relative(np.asarray(step.end), np.asarray(step.support))
        assert np.allclose(move, (step.dx_m, step.dy_m, step.dtheta_rad), atol=1e-9)
        assert STEP_X[0] - 1e-9 <= step.dx_m <= STEP_X[1] + 1e-9
        assert STEP_Y[0] - 1e-9 <= side * step.dy_m <= STEP_Y[1] + 1e-9
        assert step_gap(move, step.foot) > 0
    # targets in one home frame: a long dance does not walk away
    last = np.array([plan.steps[-1].end, plan.steps[-2].end])
    assert np.abs(last[:, :2]).max() < 0.3


def test_nao_target_by_hand():
    """A landing 0.2 m ahead of the pelvis and 0.15 m to its left, turned 0.1 rad, by a dancer
    with 0.8 m legs and 0.2 m hips: NAO's is 0.2 x (0.2029 / 0.8) ahead and
    0.05 + (0.15 - 0.1) x (0.2029 / 0.8) to the left, turned 0.1 rad."""
    found = metrical([BOTH] * 8, {("left", 3): ClassStep(0, 0, 0, 0.12, 1, (0.2, 0.15, 0.1))})
    target, height = nao_target(found, "left", 3)
    scale = NAO_LEG_M / 0.8
    assert target == pytest.approx([0.2 * scale, 0.5 * STANCE_WIDTH + 0.05 * scale, 0.1])
    assert height == pytest.approx(0.12 * scale)
    stance, _ = nao_target(found, "right", 3)  # never lands: NAO's stance
    assert stance == pytest.approx([0.0, -0.5 * STANCE_WIDTH, 0.0])


def test_support_changes_count_lifts_and_touchdowns_from_both_feet():
    assert support_changes([BOTH, LEFT, RIGHT, BOTH]) == 4  # R up, R down + L up, L down
    assert support_changes([LEFT, LEFT]) == 1  # the right foot lifts once
    assert support_changes([BOTH]) == 0
