"""ZMP preview control (Kajita 2003) against known answers: the cart-table model's own ZMP, a
straight sequence of steps tracked within 5 mm, the CoM coming to rest over the last foot."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.common.balance import GRAVITY
from dancebench.stepping.preview import preview_gains, track
from dancebench.stepping.swing import minimum_jerk

DT = 0.01
HEIGHT = 0.26


def walk_reference(steps: int = 6, stride: float = 0.04, width: float = 0.05,
                   single: float = 0.3, double: float = 0.15, lead: float = 1.6,
                   rest: float = 2.5) -> np.ndarray:  # fmt: skip
    """A straight walk's ZMP reference (T, 2) [m]: on each foot during single support (the
    feet alternate sides, each stride ahead), a minimum-jerk transfer between feet in double
    support, standing at the start and at the end (the last foot's point, then held)."""
    knots_t, knots_p = [0.0, lead], [np.zeros(2), np.zeros(2)]
    t = lead
    for k in range(steps):
        foot = np.array([stride * (k + 1), width if k % 2 == 0 else -width])
        knots_t += [t + double, t + double + single]
        knots_p += [foot, foot]
        t += double + single
    knots_t.append(t + rest)
    knots_p.append(knots_p[-1])
    times = np.arange(0.0, knots_t[-1] + 1e-9, DT)
    knots_t, knots_p = np.array(knots_t), np.array(knots_p)
    k = np.clip(np.searchsorted(knots_t, times, side="right") - 1, 0, len(knots_t) - 2)
    span = np.maximum(knots_t[k + 1] - knots_t[k], 1e-12)
    blend = minimum_jerk((times - knots_t[k]) / span)
    return knots_p[k] + (knots_p[k + 1] - knots_p[k]) * blend[:, None]


def test_a_straight_walk_is_tracked_within_5_mm_and_ends_over_the_last_foot():
    reference = walk_reference()
    com = track(reference, DT, HEIGHT)
    error = np.linalg.norm(com.zmp - reference, axis=1)
    assert error.max() < 0.005, error.max()
    last = reference[-1]
    assert np.linalg.norm(com.position[-1] - last) < 0.001  # settled over the last foot
    assert np.linalg.norm(com.velocity[-1]) < 0.005
    # the CoM swings less than the ZMP: it never goes as far out as a foot
    assert np.abs(com.position[:, 1]).max() < 0.05


def test_the_zmp_returned_is_the_cart_tables_of_the_com_returned():
    reference = walk_reference(steps=3)
    com = track(reference, DT, HEIGHT)
    # finite differences of the returned positions give back the returned accelerations
    acceleration = np.gradient(np.gradient(com.position, DT, axis=0), DT, axis=0)
    inner = slice(2, -2)
    assert np.allclose(acceleration[inner], com.acceleration[inner], atol=0.05)
    cart = com.position - HEIGHT / GRAVITY * com.acceleration
    assert np.allclose(cart, com.zmp, atol=1e-12)


def test_a_constant_reference_keeps_the_com_where_it_stands():
    reference = np.tile([0.02, -0.01], (300, 1))
    com = track(reference, DT, HEIGHT)
    assert np.abs(com.position - reference).max() < 1e-4


def test_the_com_moves_before_the_zmp_does_with_the_preview():
    """Preview: the CoM starts to move ahead of a step in the reference (the pre-action a
    servo without preview cannot have), and the ZMP first moves away from the step."""
    reference = np.zeros((400, 2))
    reference[200:, 0] = 0.05
    com = track(reference, DT, HEIGHT)
    assert com.position[190, 0] > 0.002
    assert com.zmp[100:200, 0].min() < -0.001


def test_the_gains_follow_kajitas_riccati_solution():
    gains = preview_gains(DT, HEIGHT)
    assert len(gains.g_p) == 160  # 1.6 s of preview at 10 ms
    assert gains.g_p[0] == pytest.approx(-gains.g_i)
    # the preview gains decay to nothing over the horizon
    assert abs(gains.g_p[-1]) < 1e-3 * abs(gains.g_p).max()
    # steady state: the integral and preview gains undo the state gain on position
    assert abs(gains.g_x[0] + gains.g_p.sum()) < 0.01 * gains.g_x[0]
