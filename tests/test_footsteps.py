"""NAO's footstep range and soles that never overlap, worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.stepping.footsteps import (
    SOLE_GAP,
    STEP_THETA,
    STEP_X,
    STEP_Y,
    clip_step,
    compose,
    outline,
    polygon_gap,
    relative,
    step_gap,
)


def square(x: float, y: float, side: float = 1.0) -> np.ndarray:
    return np.array([[x, y], [x + side, y], [x + side, y + side], [x, y + side]])


def test_polygon_gap_by_hand():
    assert polygon_gap(square(0, 0), square(3, 0)) == pytest.approx(2.0)
    assert polygon_gap(square(0, 0), square(0, 1.5)) == pytest.approx(0.5)
    assert polygon_gap(square(0, 0), square(0.5, 0.5)) == pytest.approx(-0.5)


def test_the_soles_outlines_are_naos():
    left = outline(np.zeros(3), "left")
    assert left[:, 0].min() == pytest.approx(-0.047) and left[:, 0].max() == pytest.approx(0.110)
    assert left[:, 1].min() == pytest.approx(-0.038) and left[:, 1].max() == pytest.approx(0.050)
    right = outline(np.zeros(3), "right")
    assert right[:, 1].min() == pytest.approx(-0.050) and right[:, 1].max() == pytest.approx(0.038)
    # side by side 100 mm apart (NAO's stance): 24 mm between the soles
    assert step_gap(np.array([0.0, 0.1, 0.0]), "left") == pytest.approx(0.024)


@pytest.mark.parametrize("foot, wanted, expected", [
    ("left", (0.2, 0.3, 0.0), (STEP_X[1], STEP_Y[1], 0.0)),  # too far: each to its maximum
    ("left", (-0.3, 0.09, 0.0), (STEP_X[0], 0.09, 0.0)),
    ("right", (0.05, -0.12, -0.9), (0.05, -0.12, -STEP_THETA)),
    ("right", (0.0, 0.05, 0.0), (0.0, -STEP_Y[0], 0.0)),  # the right foot stays right
    ("left", (0.0, -0.05, 0.0), (0.0, STEP_Y[0], 0.0)),
])  # fmt: skip
def test_clip_step_by_hand(foot, wanted, expected):
    assert np.allclose(clip_step(np.array(wanted), foot), expected)


def test_a_foot_turned_in_is_moved_out_until_the_soles_are_apart():
    """The left foot turned out by 0.5 rad at the narrowest width swings its heel into the
    other sole: worked out, its inner heel corner lies 0.047 sin 0.5 + 0.038 cos 0.5 = 55.9 mm
    inboard of its ankle, the other sole's edge 38 mm: at 88 mm they overlap by 6 mm."""
    wanted = np.array([0.0, STEP_Y[0], 0.5])
    inner_heel = 0.047 * np.sin(0.5) + 0.038 * np.cos(0.5)
    assert step_gap(wanted, "left") == pytest.approx(STEP_Y[0] - inner_heel - 0.038, abs=1e-9)
    assert step_gap(wanted, "left") < 0
    clipped = clip_step(wanted, "left")
    assert step_gap(clipped, "left") >= SOLE_GAP
    assert clipped[2] == pytest.approx(0.5)  # the turn is kept: only moved outward
    assert clipped[1] < 0.088 + inner_heel + 0.038 + SOLE_GAP + 0.002 + 1e-9  # 2 mm steps


def test_compose_and_relative_are_inverses():
    rng = np.random.default_rng(3)
    for _ in range(20):
        pose = np.array([*rng.normal(0, 0.2, 2), rng.uniform(-3, 3)])
        step = np.array([*rng.normal(0, 0.1, 2), rng.uniform(-0.5, 0.5)])
        assert np.allclose(relative(compose(pose, step), pose), step)


def test_every_clipped_step_is_in_range_and_apart():
    rng = np.random.default_rng(0)
    for _ in range(200):
        foot = "left" if rng.random() < 0.5 else "right"
        side = 1 if foot == "left" else -1
        step = clip_step(np.array([rng.normal(0, 0.1), rng.normal(side * 0.1, 0.1),
                                   rng.normal(0, 0.6)]), foot)  # fmt: skip
        assert STEP_X[0] - 1e-12 <= step[0] <= STEP_X[1] + 1e-12
        assert STEP_Y[0] - 1e-12 <= side * step[1] <= STEP_Y[1] + 1e-12
        assert abs(step[2]) <= STEP_THETA + 1e-12
        assert step_gap(step, foot) >= SOLE_GAP - 1e-12
