"""The self-collision geometry: NAO's sole outline, capsules that are the same solid in every
engine (URDF capsule, MuJoCo capsule, DART's cylinder + two spheres), one pair list."""

from __future__ import annotations

import re

import numpy as np
import pytest

from dancebench import backends
from dancebench.refine.collision_repair import pair_distances
from dancebench.robots import nao
from dancebench.robots.nao.collision_pairs import collision_pairs
from dancebench.robots.nao.description import GEOMETRY
from dancebench.robots.nao.description import MODEL as NAO
from dancebench.robots.nao.kinematics import sole_corners
from dancebench.robots.urdf import urdf_string

AVAILABLE = [name for name, reason in backends.available().items() if reason is None]


def test_the_soles_are_nao_s_outline_24_mm_apart_in_the_neutral_pose():
    zero = {name: np.zeros(1) for name in nao.JOINT_NAMES}
    corners = sole_corners(zero)
    left, right = corners["LSole"][0], corners["RSole"][0]
    # left foot: x -47...+110 mm, y -38...+50 mm around its ankle (at y = +50 mm)
    np.testing.assert_allclose(sorted(set(np.round(left[:, 0], 6))), [-0.047, 0.110])
    np.testing.assert_allclose(sorted(set(np.round(left[:, 1], 6))), [0.012, 0.100])
    np.testing.assert_allclose(right * [1, -1, 1], left, atol=1e-12)  # mirrored
    assert left[:, 1].min() - right[:, 1].max() == pytest.approx(0.024)
    feet = dict(zip(collision_pairs(), pair_distances(zero)[0], strict=True))
    assert feet[("l_ankle", "r_ankle")] == pytest.approx(0.024)


def inside_capsule(points, shape):
    radius, length = shape.size
    axis = "xyz".index(shape.axis)
    local = points - np.asarray(shape.center)
    t = np.clip(local[:, axis], -length / 2, length / 2)
    nearest = np.zeros_like(local)
    nearest[:, axis] = t
    return np.linalg.norm(local - nearest, axis=1) <= radius


def test_the_composed_urdf_capsule_is_the_same_solid():
    """DART's capsule: a cylinder and two spheres in the URDF; a point is in their union
    exactly when it is in the capsule."""
    text = urdf_string(NAO, capsules="composed")
    assert "<capsule" not in text
    rng = np.random.default_rng(0)
    for link, (shape,) in GEOMETRY.items():
        if shape.kind != "capsule":
            continue
        block = re.search(rf'<link name="{link}">(.*?)</link>', text, re.S).group(1)
        collisions = re.findall(r"<collision>(.*?)</collision>", block, re.S)
        assert len(collisions) == 3, link
        radius, length = shape.size
        points = np.asarray(shape.center) + rng.uniform(-1, 1, (4000, 3)) * (radius + length)
        union = np.zeros(len(points), dtype=bool)
        for part in collisions:
            xyz = np.array(re.search(r'xyz="([^"]+)"', part).group(1).split(), dtype=float)
            rpy = np.array(re.search(r'rpy="([^"]+)"', part).group(1).split(), dtype=float)
            r = float(re.search(r'radius="([^"]+)"', part).group(1))
            assert r == radius
            local = points - xyz
            if "<sphere" in part:
                union |= np.linalg.norm(local, axis=1) <= r
            else:
                h = float(re.search(r'length="([^"]+)"', part).group(1))
                axis = 0 if abs(rpy[1]) > 1 else 2  # turned about y: along x
                radial = np.delete(local, axis, axis=1)
                union |= (np.abs(local[:, axis]) <= h / 2) & (np.linalg.norm(radial, axis=1) <= r)
        np.testing.assert_array_equal(union, inside_capsule(points, shape), err_msg=link)
    assert "<capsule" in urdf_string(NAO, capsules="native")


def test_every_engine_finds_the_same_pairs_on_random_poses():
    """One pair list, the same solids: the three engines agree with our exact distances on
    which pairs overlap (up to pairs within 1 mm of touching: contact margins), and with
    MuJoCo on how deep. Depths of deep overlaps are each detector's own estimate (EPA, FCL's
    cylinder for DART's composed capsule): the typical pair agrees to 0.1 mm, a deep
    tibia-in-foot overlap differs by ~10 mm (README)."""
    q = nao.sample_configurations(120, seed=21)
    ours = pair_distances(q)
    pairs = collision_pairs()
    engines = {name: backends.make(name) for name in AVAILABLE}
    differences = {name: [] for name in AVAILABLE}
    try:
        overlaps = 0
        for k in range(120):
            expected = {pairs[i] for i in np.flatnonzero(ours[k] < 0)}
            overlaps += len(expected)
            found = {}
            for name, engine in engines.items():
                engine.set_joint_positions({j: v[k] for j, v in q.items()})
                found[name] = {(a, b): d for a, b, d in engine.self_collisions()}
                for pair in found[name].keys() ^ expected:
                    assert abs(ours[k, pairs.index(pair)]) < 1e-3, (name, k, pair)
            if "mujoco" in found:
                for name in AVAILABLE:
                    differences[name] += [found[name][p] - found["mujoco"][p]
                                          for p in found[name].keys() & found["mujoco"].keys()]
        assert overlaps > 20  # the random poses do overlap, or this would test nothing
    finally:
        for engine in engines.values():
            engine.close()
    for name, values in differences.items():
        values = np.abs(values)
        assert len(values) > 20 and np.median(values) < 1e-4, (name, np.median(values))
        assert np.percentile(values, 90) < 2e-3, (name, np.percentile(values, 90))
