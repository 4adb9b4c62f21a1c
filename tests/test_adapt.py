"""Morphological adaptation: eq. 2, the MSP removal of Fig. 2, eqs. 3-5, and all of them
together on NAO's own poses dressed up as a larger dancer."""

from __future__ import annotations

import numpy as np
import pytest
from test_keyposes import dancer_points

from dancebench.keyposes.adapt import (
    NAO_PARENT,
    adapt_to_nao,
    collinear_pair,
    nao_segment_lengths,
    remove_middle_joint,
    resize_segments,
)
from dancebench.keyposes.synthesis import PARENT, segment_lengths
from dancebench.keyposes.tga import build_tga
from dancebench.retarget.analytic import RETARGETED_JOINTS, nao_angles
from dancebench.retarget.similarity import similarity
from dancebench.robots import nao
from dancebench.robots.nao.labels import robot_points


def random_spheres(n=6, seed=0):
    rng = np.random.default_rng(seed)
    labels = ("CHIP", *PARENT)
    centres = {k: rng.normal(scale=0.3, size=(n, 3)) for k in labels}
    radii = {k: rng.uniform(0.01, 0.1, n) for k in labels}
    lengths = {k: rng.uniform(0.1, 0.5) for k in PARENT}
    return centres, radii, lengths


def test_eq2_scales_each_centre_offset_and_radius_by_its_segment_ratio():
    centres, radii, old = random_spheres()
    new = {k: 0.37 * v if k in ("LKNEE", "CSH") else 1.7 * v for k, v in old.items()}
    c2, r2 = resize_segments(centres, radii, old, new)
    np.testing.assert_array_equal(c2["CHIP"], centres["CHIP"])  # the anchor stays put
    np.testing.assert_array_equal(r2["CHIP"], radii["CHIP"])
    for child, parent in PARENT.items():
        redim = new[child] / old[child]
        np.testing.assert_allclose(
            c2[child] - c2[parent], redim * (centres[child] - centres[parent]), atol=1e-14
        )
        np.testing.assert_allclose(r2[child], redim * radii[child], rtol=1e-14)


def test_eq2_carries_a_segment_change_down_its_chain_only():
    centres, radii, old = random_spheres()
    new = {**old, "LKNEE": 2.0 * old["LKNEE"]}
    c2, _ = resize_segments(centres, radii, old, new)
    shift = centres["LKNEE"] - centres["LHIP"]
    for label in ("LKNEE", "LANK", "LFOOT"):
        np.testing.assert_allclose(c2[label] - centres[label], shift, atol=1e-14)
    for label in set(c2) - {"LKNEE", "LANK", "LFOOT"}:
        np.testing.assert_allclose(c2[label], centres[label], rtol=0, atol=1e-15)


def segment_to_point(base, end, point):
    """Distance from ``point`` to the segment base-end, all (..., 3)."""
    direction = end - base
    t = np.clip(np.sum((point - base) * direction, -1) / np.sum(direction**2, -1), 0.0, 1.0)
    return np.linalg.norm(base + t[..., None] * direction - point, axis=-1)


@pytest.mark.parametrize("middle", [[0.05, 0.25, 0.1], [0.0, -0.1, 0.0], [0.3, 0.0, -0.2]])
def test_msp_removal_gives_the_right_length_nearest_the_removed_centre(middle):
    base = np.zeros((1, 3))
    centre, radius, length = np.array([[0.0, 0.0, 0.2]]), np.array([0.05]), 0.19
    mid = np.array([middle])
    end, shift = remove_middle_joint(base, mid, centre, radius, length)
    np.testing.assert_array_equal(shift, 0.0)  # the spheres meet: nothing moves
    assert np.linalg.norm(end - base) == pytest.approx(length, abs=1e-12)
    assert np.linalg.norm(end - centre) <= radius[0] + 1e-12
    # brute force: no point of the cap gives a segment nearer the removed joint's centre
    rng = np.random.default_rng(0)
    u = rng.normal(size=(200000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cap = length * u[np.linalg.norm(length * u - centre, axis=1) <= radius[0]]
    best = segment_to_point(base, cap, mid).min()
    ours = segment_to_point(base, end, mid)[0]
    assert ours <= best + 1e-12


def test_msp_removal_slides_an_unreachable_sphere_along_the_spine():
    base = np.zeros((2, 3))
    centre = np.array([[0.0, 0.0, 0.5], [0.0, 0.1, 0.05]])  # too far, too near
    radius, length = np.array([0.02, 0.02]), 0.2
    end, shift = remove_middle_joint(base, np.array([[0.1, 0, 0.1]] * 2), centre, radius, length)
    moved = centre + shift
    np.testing.assert_allclose(np.linalg.norm(moved, axis=1), length)
    np.testing.assert_allclose(np.cross(moved, centre), 0.0, atol=1e-15)  # along the line
    np.testing.assert_allclose(np.linalg.norm(end, axis=1), length)
    assert (np.linalg.norm(end - moved, axis=1) <= radius + 1e-12).all()


def test_collinear_pair_on_a_symmetric_pair_meets_eq4():
    n = 50
    rng = np.random.default_rng(3)
    base = rng.normal(size=(n, 3))
    a_centre = base + [0.0, 0.05, 0.01]
    b_centre = base - [0.0, 0.05, 0.01]
    radius = np.full(n, 0.01)
    a, b, shift, held = collinear_pair(
        rng, base, (a_centre, radius), 0.05, (b_centre, radius), 0.05
    )
    assert held.all()
    np.testing.assert_array_equal(shift, 0.0)
    np.testing.assert_allclose(np.cross(a - base, b - base), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(a - base, axis=1), 0.05)
    np.testing.assert_allclose(np.linalg.norm(b - base, axis=1), 0.05)
    assert (np.linalg.norm(a - a_centre, axis=1) <= radius + 1e-12).all()
    assert (np.linalg.norm(b - b_centre, axis=1) <= radius + 1e-12).all()


def test_collinear_pair_translates_the_other_chain_when_eq4_cannot_hold():
    n = 20
    base = np.zeros((n, 3))
    a_centre = np.tile([0.0, 0.05, 0.0], (n, 1))
    b_centre = np.tile([0.0, -0.03, 0.04], (n, 1))  # not across the line from a
    radius = np.full(n, 0.005)
    rng = np.random.default_rng(4)
    a, b, shift, held = collinear_pair(
        rng, base, (a_centre, radius), 0.05, (b_centre, radius), 0.05
    )
    assert not held.any()
    assert (np.linalg.norm(a - a_centre, axis=1) <= radius + 1e-12).all()  # eq. 3 still holds
    np.testing.assert_allclose(b, -(a - base) + base)  # eq. 5: b = p - v l
    np.testing.assert_allclose(shift, b - b_centre)  # the translation of b's chain


def nao_poses(n=8, seed=11):
    q = nao.sample_configurations(n, seed)
    for name in nao.JOINT_NAMES:
        if name not in RETARGETED_JOINTS:
            q[name] = np.zeros(n)
    return q


def test_nao_poses_in_a_bigger_dancer_come_back_through_the_whole_adaptation():
    # Eight NAO poses, scaled 3x with a bent spine through an MSP, one frame per class and
    # variability 0: eq. 2 must shrink them back, the MSP removal straighten the spine (its
    # sphere is out of reach, so the slide is exercised), eqs. 3-5 keep hips and shoulders
    # on their lines, and the angles must be the ones we started from.
    q = nao_poses()
    dancer = dancer_points(n_frames=8, seed=11, scale=3.0)
    tga = build_tga(dancer, np.arange(8), 8, variability=0.0)
    adapted = adapt_to_nao(tga, segment_lengths(dancer), seed=0)
    assert all(v.all() for v in adapted.inside.values())
    back = nao_angles(adapted.points)
    worst = max(float(np.abs(back[j] - q[j]).max()) for j in RETARGETED_JOINTS)
    assert worst < 1e-6, worst
    assert all((v < 1e-6).all() for v in similarity(adapted.points, robot_points(q)).values())


def test_adapted_key_poses_have_nao_proportions():
    dancer = dancer_points(n_frames=400, seed=2, scale=3.0)
    tga = build_tga(dancer, np.arange(400) % 8, 8, variability=1.0)
    human = segment_lengths(dancer)
    poses = adapt_to_nao(tga, human, seed=7)
    assert "MSP" not in poses.points and set(poses.points) == {"CHIP", *NAO_PARENT}
    nao_lengths = nao_segment_lengths(human)
    for child, parent in NAO_PARENT.items():
        expected = nao_lengths["MSP"] + nao_lengths["CSH"] if child == "CSH" else nao_lengths[child]
        gap = np.linalg.norm(poses.points[child] - poses.points[parent], axis=1)
        np.testing.assert_allclose(gap, expected, atol=1e-12)
    p = poses.points
    for a, b, through in (("LHIP", "RHIP", "CHIP"), ("LSH", "RSH", "CSH")):
        np.testing.assert_allclose(np.cross(p[a] - p[through], p[b] - p[through]), 0.0, atol=1e-14)
    assert nao_lengths["MSP"] + nao_lengths["CSH"] == pytest.approx(0.185)


def test_adaptation_is_reproducible():
    dancer = dancer_points(n_frames=80, seed=2)
    tga = build_tga(dancer, np.arange(80) % 8, 8)
    a, b = (adapt_to_nao(tga, segment_lengths(dancer), seed=9) for _ in range(2))
    assert all(np.array_equal(a.points[k], b.points[k]) for k in a.points)
