"""The human's support from motion capture: a synthetic gait of known step times, feet turned out,
squats, and the support of each metrical class, against answers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.keyposes.support import metrical_support
from dancebench.meter.beats import meter_from_bpm, metrical_classes
from dancebench.mocap.support import (
    BOTH,
    LEFT,
    NONE,
    RIGHT,
    class_support,
    debounce,
    human_support,
    squat_times,
)

FPS = 120.0
ANKLE, TOE = 0.08, 0.02  # [m] rest heights of the ankle and toe markers
HIP = 0.1  # [m] half the hip width


def gait(flights, duration=6.0, toe_out=0.0, lift=0.08):
    """Body points of a dancer stepping in place and forward: ``flights`` are (foot, lift
    frame, land frame, dx) - the foot leaves the floor at its lift frame (up by ``lift`` at
    once), travels ``dx`` forward at constant speed and is on the floor again from its land
    frame; feet ``2 HIP`` apart, turned out by ``toe_out`` [rad] each."""
    n = int(duration * FPS)
    times = np.arange(n) / FPS
    x = {"L": np.zeros(n), "R": np.zeros(n)}
    z = {"L": np.zeros(n), "R": np.zeros(n)}
    for foot, a, b, dx in flights:
        x[foot][a:b] = x[foot][a - 1] + dx * (np.arange(b - a) + 1) / (b - a + 1)
        x[foot][b:] = x[foot][a - 1] + dx
        z[foot][a:b] = lift
    points = {}
    for side, y, turn in (("L", HIP, toe_out), ("R", -HIP, -toe_out)):
        ankle = np.stack([x[side], np.full(n, y), ANKLE + z[side]], axis=1)
        toe = ankle + np.array([0.15 * np.cos(turn), 0.15 * np.sin(turn), TOE - ANKLE])
        points[f"{side}ANK"], points[f"{side}FOOT"] = ankle, toe
        points[f"{side}HIP"] = np.stack([0.5 * (x["L"] + x["R"]), np.full(n, y),
                                         np.full(n, 0.9)], axis=1)  # fmt: skip
        points[f"{side}KNEE"] = 0.5 * (points[f"{side}HIP"] + ankle)
    points["CHIP"] = 0.5 * (points["LHIP"] + points["RHIP"])
    return points, times


FLIGHTS = [("R", 120, 180, 0.2), ("L", 240, 300, 0.2), ("R", 330, 389, 0.1),
           ("L", 480, 540, -0.05)]  # fmt: skip


def test_steps_of_a_synthetic_gait_are_found_to_the_frame():
    points, times = gait(FLIGHTS)
    found = human_support(points, times)
    assert len(found.steps) == len(FLIGHTS)
    for step, (foot, a, b, _) in zip(found.steps, FLIGHTS, strict=True):
        assert step.foot == {"L": "left", "R": "right"}[foot]
        assert abs(step.lift_s - times[a]) <= 1.0 / FPS + 1e-9
        assert abs(step.land_s - times[b]) <= 1.0 / FPS + 1e-9
        assert step.height_m == pytest.approx(0.08, abs=1e-9)


def test_where_a_step_lands_relative_to_the_other_foot_by_hand():
    points, times = gait(FLIGHTS)
    steps = human_support(points, times).steps
    # right 0.2 ahead of the left, 0.2 to its right: (0.2, -0.2); then the left to 0.2
    # ahead of its start, level with the right: (0, +0.2); the right 0.1 on: (0.1, -0.2);
    # the left 0.05 back: (-0.15, 0.2)
    expected = [(0.2, -0.2), (0.0, 0.2), (0.1, -0.2), (-0.15, 0.2)]
    for step, (dx, dy) in zip(steps, expected, strict=True):
        assert step.dx_m == pytest.approx(dx, abs=1e-9)
        assert step.dy_m == pytest.approx(dy, abs=1e-9)
        assert step.dtheta_rad == pytest.approx(0.0, abs=1e-9)
    # relative to the pelvis (mid-hip), where each foot lands
    assert steps[0].pelvis_x_m == pytest.approx(0.2 - 0.1, abs=1e-9)  # the pelvis: mid feet
    assert steps[0].pelvis_y_m == pytest.approx(-HIP, abs=1e-9)


def test_feet_at_ease_turned_out_step_without_a_turn():
    points, times = gait(FLIGHTS, toe_out=0.35)
    found = human_support(points, times)
    assert found.toe_out["left"] == pytest.approx(0.35, abs=1e-9)
    assert found.toe_out["right"] == pytest.approx(-0.35, abs=1e-9)
    for step in found.steps:
        assert step.dtheta_rad == pytest.approx(0.0, abs=1e-9)
    assert found.steps[1].dx_m == pytest.approx(0.0, abs=1e-9)  # in the heading's frame


def test_support_per_frame_and_thresholds_scale_with_the_body():
    points, times = gait(FLIGHTS, lift=0.035)  # between the 25 and 45 mm thresholds
    assert len(human_support(points, times).steps) == 0  # never clearly off the floor
    # a dancer half as tall: thresholds halved, the same lift is a step
    assert len(human_support(points, times, body_height_m=0.85).steps) == len(FLIGHTS)
    found = human_support(*gait(FLIGHTS))
    assert found.state[150] == LEFT and found.state[270] == RIGHT and found.state[60] == BOTH


def test_debounce_flips_the_short_inner_runs_only():
    flags = np.array([1, 1, 1, 0, 1, 1, 1, 1, 0, 0, 0, 0, 1, 0], bool)
    out = debounce(flags, 2)
    assert out.tolist() == [1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0]


def test_squats_are_the_waist_minima_deep_enough():
    times = np.arange(0, 4, 1 / FPS)
    waist = 0.9 - 0.04 * np.exp(-((times - 1.0) / 0.1) ** 2) - 0.01 * np.exp(
        -((times - 2.5) / 0.1) ** 2)  # fmt: skip
    found = squat_times(waist, times)
    assert found.tolist() == pytest.approx([1.0], abs=1.0 / FPS)  # the 1 cm dip is no squat


def test_class_support_by_hand():
    state = np.array([BOTH, BOTH, LEFT, LEFT, LEFT, NONE, RIGHT, BOTH, NONE])
    index = np.array([0, 0, 1, 1, 1, 2, 2, 0, 2])
    height = np.zeros((9, 2))
    height[5] = [0.05, 0.01]  # flight with the right foot lower: counts for right
    height[8] = [0.01, 0.05]  # ... the left lower: counts for left
    assert class_support(state, index, 3, height).tolist() == [BOTH, LEFT, RIGHT]
    # a tie goes to both, then left, then right
    assert class_support(np.array([LEFT, RIGHT]), np.array([0, 0]), 1).tolist() == [LEFT]


def test_the_tga_support_carries_each_class_steps():
    points, times = gait(FLIGHTS)
    human = human_support(points, times)
    meter = meter_from_bpm(60.0, 0.0, times[-1], 2)  # a beat a second, classes 0.25 s apart
    index, n = metrical_classes(meter, times)
    metrical = metrical_support(human, points, meter, index, n)
    # the right foot lands at 1.5 s: the quarter-beat grid's class 6 of 8 (bar of 2 beats);
    # again at 389 / 120 = 3.24 s, 1.24 s into its bar: class 5
    step = metrical.steps[("right", 6)]
    assert step.count == 1 and step.dx_m == pytest.approx(0.2, abs=1e-9)
    assert metrical.steps[("right", 5)].dx_m == pytest.approx(0.1, abs=1e-9)
    assert metrical.leg_length_m == pytest.approx(0.9 - ANKLE, abs=0.003)  # hip to ankle
    assert metrical.hip_width_m == pytest.approx(2 * HIP)
    assert metrical.step("right", 7).dx_m == pytest.approx(0.2, abs=1e-9)  # nearest class
    assert metrical.step("right", 4).dx_m == pytest.approx(0.1, abs=1e-9)
