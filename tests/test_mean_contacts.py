"""The mean floor contact of a tick's engine steps (:func:`dancebench.backends.base.mean_contacts`),
against sums worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.backends.base import CONTACT_MERGE, mean_contacts


def _cop(points, forces):
    return forces @ points / forces.sum()


def test_forces_are_averaged_and_the_centre_of_pressure_is_the_summed_wrench():
    # step 1: 10 N at the heel corner, 0 N at the toe; step 2: 20 N at the toe, 10 N a
    # fraction of a millimetre from the heel corner; all on the left foot (part 0)
    steps = [
        (np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), np.array([10.0, 0.0]), np.array([0, 0])),
        (np.array([[0.1, 0.0, 0.0], [0.0005, 0.0, 0.0]]), np.array([20.0, 10.0]),
         np.array([0, 0])),
    ]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    np.testing.assert_array_equal(parts, [0])  # one point per known part
    assert forces[0] == pytest.approx((10 + 0 + 20 + 10) / 2)
    np.testing.assert_allclose(points[0], [(20 * 0.1 + 10 * 0.0005) / 40, 0, 0])
    # parts unknown: points merge by place only, the heel's two into one
    points, forces, parts = mean_contacts([(p, f, None) for p, f, _ in steps])
    assert parts is None and len(points) == 2
    heel = np.argmin(points[:, 0])
    assert forces[heel] == pytest.approx(10.0)  # (10 N + 10 N) / 2 steps
    assert points[heel, 0] == pytest.approx(0.00025)
    assert forces[1 - heel] == pytest.approx(10.0)  # 20 N in one of the two steps
    np.testing.assert_allclose(_cop(points, forces), [(20 * 0.1 + 10 * 0.0005) / 40, 0, 0])


def test_each_part_keeps_its_own_force_and_unknown_parts_stay_unknown():
    same_place = np.array([[0.03, -0.05, 0.0]])
    steps = [(same_place, np.array([6.0]), np.array([0])),
             (same_place, np.array([4.0]), np.array([1])),
             (same_place, np.array([2.0]), np.array([2]))]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    by_part = np.bincount(parts, weights=forces, minlength=3)
    np.testing.assert_allclose(by_part, [2.0, 4.0 / 3.0, 2.0 / 3.0])
    _, _, unknown = mean_contacts([(same_place, np.array([6.0]), None),
                                   (same_place, np.array([4.0]), np.array([1]))])  # fmt: skip
    assert unknown is None
    # a step without contacts (MuJoCo: no parts to tell) leaves the others' parts known
    nothing = (np.zeros((0, 3)), np.zeros(0), None)
    _, forces, parts = mean_contacts([(same_place, np.array([6.0]), np.array([1])), nothing])
    np.testing.assert_array_equal(parts, [1])
    assert forces[0] == pytest.approx(3.0)  # 6 N in one of the two steps


def test_points_further_apart_than_the_merge_cell_stay_apart_and_unloaded_ones_keep_their_place():
    a, b = np.array([0.001, 0.001, 0.0]), np.array([3 * CONTACT_MERGE, 0.0, 0.0])
    moved = a + [0.002, 0.0, 0.0]  # the unloaded corner a little further on the next step
    steps = [(np.stack([a, b]), np.array([0.0, 3.0]), None),
             (np.stack([moved, b]), np.array([0.0, 1.0]), None)]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    assert parts is None and len(points) == 2
    unloaded = np.argmin(forces)
    assert forces[unloaded] == 0.0
    # no 0/0: the plain mean of its positions
    np.testing.assert_allclose(points[unloaded], (a + moved) / 2)
    assert forces.sum() == pytest.approx(2.0)
    empty = mean_contacts([(np.zeros((0, 3)), np.zeros(0), None)] * 3)
    assert empty[0].shape == (0, 3) and empty[1].shape == (0,)
