"""Balance kernels against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.common import balance
from dancebench.retarget.kinematic_balance import kinematic_balance
from dancebench.robots.nao import JOINT_NAMES

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_convex_hull_drops_interior_points_and_is_counter_clockwise():
    points = np.vstack([SQUARE, [[0.5, 0.5], [0.2, 0.7]]])
    hull = balance.convex_hull(points)
    assert len(hull) == 4 and {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(1.0)  # positive: counter-clockwise


@pytest.mark.parametrize(
    "point, margin",
    [((0.5, 0.5), 0.5), ((0.9, 0.5), 0.1), ((1.5, 0.5), -0.5), ((2.0, 2.0), -np.sqrt(2)),
     ((0.0, 0.5), 0.0)],
)  # fmt: skip
def test_signed_margin(point, margin):
    hull = balance.convex_hull(SQUARE)
    assert balance.signed_margin(np.array(point), hull) == pytest.approx(margin)


def test_no_support_polygon_means_outside():
    assert balance.signed_margin(np.array([0.0, 0.0]), np.empty((0, 2))) == -np.inf


def test_cart_table_zmp_of_a_constant_acceleration():
    """A CoM at height h accelerating at a: the ZMP trails it by h * a / g."""
    times = np.linspace(0.0, 1.0, 101)
    a, h = 2.0, 0.25
    com = np.stack([0.5 * a * times**2, np.zeros_like(times), np.full_like(times, h)], axis=1)
    zmp = balance.cart_table_zmp(com, times, 0.0)
    np.testing.assert_allclose(zmp[5:-5, 0], com[5:-5, 0] - h * a / balance.GRAVITY, atol=1e-9)
    np.testing.assert_allclose(zmp[:, 1], 0.0)


def test_smooth_ignores_missing_frames():
    values = np.array([1.0, np.nan, 3.0, 3.0, np.nan])
    np.testing.assert_allclose(balance.smooth(values, 3), [1.0, 2.0, 3.0, 3.0, 3.0])


def test_fall_index_from_tilt_and_height():
    upright = np.tile(np.eye(3), (5, 1, 1))
    tilted = upright.copy()
    angle = np.radians(60)
    tilted[3:] = [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    assert balance.fall_index(tilted, np.full(5, 0.33), 0.33) == 3
    assert balance.fall_index(upright, np.array([0.33, 0.33, 0.1, 0.1, 0.1]), 0.33) == 2
    assert balance.fall_index(upright, np.full(5, 0.33), 0.33) is None


def test_foot_slip_is_travel_within_one_contact_phase():
    centres = np.zeros((6, 1, 3))
    centres[:, 0, 0] = [0.0, 0.01, 0.03, 0.5, 0.5, 0.51]
    contact = np.array([[True], [True], [True], [False], [True], [True]])
    np.testing.assert_allclose(balance.foot_slip(centres, contact), [0.03])


def test_kinematic_balance_of_standing_still_is_centred():
    times = np.arange(0.0, 1.0, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    result = kinematic_balance(times, q)
    assert result["single_support_fraction"] == 0.0
    assert result["zmp_outside_fraction"] == 0.0
    # Standing, the CoM is ahead of the ankles and nearest the heels' edge, 47 mm behind them
    # (NAO's sole outline, robots/nao/README.md).
    from dancebench.robots.nao.kinematics import com_position

    heel_margin = 1e3 * (0.047 + com_position({})[0, 0])
    assert result["com_margin_min_mm"] == pytest.approx(heel_margin, abs=1e-6)
    assert result["zmp_margin_min_mm"] == pytest.approx(result["com_margin_min_mm"], abs=1e-6)


def test_kinematic_balance_sees_a_lifted_foot():
    times = np.arange(0.0, 1.0, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    q[:, JOINT_NAMES.index("RKneePitch")] = 1.0  # right foot off the floor
    q[:, JOINT_NAMES.index("RHipPitch")] = -0.5
    result = kinematic_balance(times, q)
    assert result["single_support_fraction"] == 1.0
