"""Key-pose synthesis (eq. 1) on synthetic TGAs."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.common.errors import RetargetError
from dancebench.keyposes.synthesis import (
    PARENT,
    draw_segment,
    reach_cap,
    sample_cap,
    segment_lengths,
    synthesise,
)
from dancebench.keyposes.tga import build_tga
from dancebench.mocap.body_model import LABELS, to_body_frame
from dancebench.retarget.analytic import RETARGETED_JOINTS
from dancebench.robots import nao
from dancebench.robots.nao.labels import robot_points


def dancer_points(n_frames=400, seed=0, scale=3.0):
    """A dancer-sized skeleton moving like NAO: NAO's labels scaled about CHIP, plus MSP.

    The poses are ``nao.sample_configurations(n_frames, seed)`` with the joints that
    :func:`dancebench.retarget.analytic.nao_angles` does not extract set to 0.

    Returns body-frame points (label -> (frames, 3) [m]) with all 18 body-model labels.
    """
    q = nao.sample_configurations(n_frames, seed)
    for name in nao.JOINT_NAMES:
        if name not in RETARGETED_JOINTS:  # AnkleRoll, head, wrists, hands
            q[name] = np.zeros(n_frames)
    points = robot_points(q)
    chip = points["CHIP"]
    # MSP halfway up the spine and 20 mm in front of it (a curved spine, as a dancer's)
    points["MSP"] = chip + 0.55 * (points["CSH"] - chip) + [0.02, 0.0, 0.0]
    scaled = {k: chip + scale * (v - chip) for k, v in points.items()}
    return to_body_frame({k: scaled[k] for k in LABELS})


@pytest.fixture(scope="module")
def dancer():
    body = dancer_points()
    classes = np.arange(400) % 8
    return build_tga(body, classes, 8, variability=1.0), segment_lengths(body)


def test_segment_lengths_are_kept_exactly(dancer):
    tga, lengths = dancer
    poses = synthesise(tga, lengths, seed=3)
    assert set(poses.points) == set(LABELS)
    for child, parent in PARENT.items():
        gap = np.linalg.norm(poses.points[child] - poses.points[parent], axis=1)
        np.testing.assert_allclose(gap, lengths[child], rtol=0, atol=1e-12)


def test_points_lie_in_their_spheres_and_inside_says_so(dancer):
    tga, lengths = dancer
    poses = synthesise(tga, lengths, seed=3)
    for i, label in enumerate(tga.labels):
        distance = np.linalg.norm(poses.points[label] - tga.centres[:, i], axis=1)
        truly_inside = distance <= tga.radii[:, i] + 1e-9
        np.testing.assert_array_equal(poses.inside[label], truly_inside)
    share = np.mean([v.mean() for v in poses.inside.values()])
    assert share > 0.95, share


def test_same_seed_same_poses_other_seed_other_poses(dancer):
    tga, lengths = dancer
    a, b, c = (synthesise(tga, lengths, seed=s) for s in (5, 5, 6))
    assert all(np.array_equal(a.points[k], b.points[k]) for k in a.points)
    assert not np.allclose(a.points["LHND"], c.points["LHND"])


def test_a_joint_draws_the_same_numbers_whatever_other_joints_do(dancer):
    tga, lengths = dancer
    radii = np.array(tga.radii)
    radii[:, tga.labels.index("RHND")] *= 0.5
    from dataclasses import replace

    other = replace(tga, radii=radii)
    a, b = synthesise(tga, lengths, seed=1), synthesise(other, lengths, seed=1)
    changed = {k for k in a.points if not np.array_equal(a.points[k], b.points[k])}
    # RELB looks ahead at RHND's sphere, so it may change too; nothing else can.
    assert changed <= {"RHND", "RELB"} and "RHND" in changed


def test_cap_samples_are_uniform_on_the_cap():
    rng = np.random.default_rng(0)
    axis = np.array([[0.0, 0.6, 0.8]])
    cos_alpha = np.array([0.5])
    u = sample_cap(rng, axis, cos_alpha, 200000)[0]
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    along = u @ axis[0]
    assert along.min() >= 0.5 - 1e-12
    # equal area: the cosine to the axis is uniform on [cos(alpha), 1] (Archimedes)
    counts, _ = np.histogram(along, bins=10, range=(0.5, 1.0))
    assert np.abs(counts / counts.mean() - 1).max() < 0.03
    # and the azimuth is uniform: the mean direction lies on the axis
    mean = u.mean(axis=0)
    assert np.linalg.norm(np.cross(mean, axis[0])) < 3e-3


def test_reach_cap_matches_the_law_of_cosines():
    base = np.zeros((3, 3))
    centre = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    radius = np.array([0.5, 0.1, 0.5])
    _, cos_alpha, reachable = reach_cap(base, centre, radius, 1.0)
    assert cos_alpha[0] == pytest.approx((1 + 1 - 0.25) / 2)
    assert cos_alpha[1] == pytest.approx((1 + 1 - 0.01) / 2)
    np.testing.assert_array_equal(reachable, [True, True, False])


def test_fallback_for_a_sphere_out_of_reach_points_at_its_centre():
    rng = np.random.default_rng(0)
    base = np.zeros((1, 3))
    centre, radius = np.array([[0.0, 2.0, 0.0]]), np.array([0.3])
    point, inside = draw_segment(rng, base, (centre, radius), 1.0)
    np.testing.assert_allclose(point, [[0.0, 1.0, 0.0]])
    assert not inside[0]


def test_look_ahead_keeps_the_child_reachable():
    # The joint's cap is wide, the child's sphere small: most directions strand the child.
    n = 400
    base = np.zeros((n, 3))
    sphere = (np.tile([1.0, 0.0, 0.0], (n, 1)), np.full(n, 0.6))
    child = (np.tile([1.9, 0.6, 0.0], (n, 1)), np.full(n, 0.05), 1.0)
    rng = np.random.default_rng(1)
    with_look, _ = draw_segment(rng, base, sphere, 1.0, [child], attempts=64)
    blind, _ = draw_segment(np.random.default_rng(1), base, sphere, 1.0, [], attempts=64)

    def child_reachable(points):
        gap = np.linalg.norm(child[0] - points, axis=1)
        return np.abs(gap - 1.0) <= child[1] + 1e-9

    assert child_reachable(with_look).mean() > 0.99
    assert child_reachable(blind).mean() < 0.5


def test_bad_arguments_are_user_errors(dancer):
    tga, lengths = dancer
    with pytest.raises(RetargetError, match="attempts"):
        synthesise(tga, lengths, attempts=0)
    with pytest.raises(RetargetError, match="LFOOT"):
        synthesise(tga, {k: v for k, v in lengths.items() if k != "LFOOT"})
    with pytest.raises(RetargetError, match="> 0"):
        synthesise(tga, {**lengths, "LELB": 0.0})
