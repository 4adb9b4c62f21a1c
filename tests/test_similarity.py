"""Eq. 16 and its normalised form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dancebench.common.errors import RetargetError
from dancebench.retarget.similarity import (
    GROUPS,
    TOTAL_LABELS,
    normalised_similarity,
    pairwise_distances,
    pose_difference,
    similarity,
)
from dancebench.robots import nao
from dancebench.robots.nao.labels import robot_points


@pytest.fixture(scope="module")
def poses():
    q = nao.sample_configurations(30, seed=2)
    a = robot_points(q)
    b = robot_points(nao.sample_configurations(30, seed=3))
    return a, b


def test_eq16_matches_a_literal_double_sum(poses):
    a, b = poses
    labels = TOTAL_LABELS
    expected = np.zeros(30)
    for j, i in itertools.combinations_with_replacement(range(len(labels)), 2):  # i >= j
        d_pose = np.linalg.norm(a[labels[i]] - a[labels[j]], axis=1)
        d_robot = np.linalg.norm(b[labels[i]] - b[labels[j]], axis=1)
        expected += np.abs(d_pose - d_robot)
    np.testing.assert_allclose(similarity(a, b)["total"], 1e3 * expected, rtol=1e-12)


def test_pair_counts_per_group():
    neutral = robot_points({})
    counts = {g: pairwise_distances(neutral, labels).shape[1] for g, labels in GROUPS.items()}
    assert counts == {"arms": 15, "legs": 28, "total": 136}


def test_zero_for_the_same_pose_in_another_frame(poses):
    a, _ = poses
    rotation, _ = np.linalg.qr(np.random.default_rng(4).normal(size=(3, 3)))
    moved = {k: v @ rotation.T + [1.0, 2.0, 3.0] for k, v in a.items()}
    for group, value in similarity(a, moved).items():
        assert np.abs(value).max() < 1e-9, group


def test_scaling_a_pose_changes_every_distance_by_the_same_factor(poses):
    a, _ = poses
    scaled = {k: 1.5 * v for k, v in a.items()}
    expected = 0.5e3 * pairwise_distances(a, TOTAL_LABELS).sum(axis=1)
    np.testing.assert_allclose(pose_difference(a, scaled, TOTAL_LABELS), expected, rtol=1e-12)


def test_symmetric_and_positive_for_different_poses(poses):
    a, b = poses
    for group in GROUPS:
        np.testing.assert_allclose(similarity(a, b)[group], similarity(b, a)[group])
        assert (similarity(a, b)[group] > 0).all()


def test_normalised_similarity_is_one_for_identity_and_zero_for_neutral(poses):
    a, b = poses
    neutral = robot_points({})
    assert all(np.allclose(v, 1.0) for v in normalised_similarity(a, a, neutral).values())
    assert all(np.allclose(v, 0.0) for v in normalised_similarity(a, neutral, neutral).values())
    # A pose the neutral matches exactly: 1 for a match, -inf for anything else.
    flat = normalised_similarity(neutral, neutral, neutral)
    assert all(np.all(v == 1.0) for v in flat.values())
    assert np.all(normalised_similarity(neutral, a, neutral)["arms"] == -np.inf)


def test_missing_label_is_a_user_error(poses):
    a, b = poses
    with pytest.raises(RetargetError, match="HEAD"):
        similarity({k: v for k, v in a.items() if k != "HEAD"}, b)
