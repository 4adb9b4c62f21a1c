"""TGA spheres: known clouds, the radius rule's properties, and the real salsa clip."""

import numpy as np
import pytest

from dancebench import data
from dancebench.common.errors import MeterError
from dancebench.keyposes.tga import build_tga
from dancebench.meter.beats import metrical_classes
from dancebench.meter.tempo import estimate_meter
from dancebench.mocap.body_model import LABELS, body_points, to_body_frame
from dancebench.mocap.load import load_motion


def cube_cloud(centre, half_edge):
    """The 8 corners of a cube: mean ``centre``, every corner sqrt(3) * half_edge away."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return np.asarray(centre) + half_edge * corners


def test_known_clouds_give_known_spheres():
    # Class 0: a cube of half-edge 0.1 around (1, 0, 0); class 1: a single point; frames in
    # class -1 are far away and must not count.
    cloud = cube_cloud([1.0, 0.0, 0.0], 0.1)
    hand = np.concatenate([cloud, [[0.0, 0.5, 0.2]], [[50.0, 50.0, 50.0]] * 3])
    classes = np.array([0] * 8 + [1] + [-1] * 3)
    head = hand + [0, 0, 1]
    tga = build_tga({"LHND": hand, "HEAD": head}, classes, n_classes=2)
    assert tga.labels == ("LHND", "HEAD")
    np.testing.assert_allclose(tga.centres[0], [[1, 0, 0], [1, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(tga.centres[1], [[0, 0.5, 0.2], [0, 0.5, 1.2]])
    np.testing.assert_allclose(tga.radii[0], np.sqrt(3) * 0.1)
    np.testing.assert_array_equal(tga.radii[1], 0.0)
    np.testing.assert_array_equal(tga.counts, [8, 1])
    centre, radius = tga.sphere(0, "HEAD")
    np.testing.assert_allclose(centre, [1, 0, 1], atol=1e-15)
    assert radius == pytest.approx(np.sqrt(3) * 0.1)


def test_matches_a_plain_per_class_loop():
    rng = np.random.default_rng(7)
    points = {label: rng.normal(size=(300, 3)) for label in LABELS}
    classes = rng.integers(-1, 8, size=300)
    tga = build_tga(points, classes, 8, variability=2.5)
    for c in range(8):
        for j, label in enumerate(LABELS):
            cloud = points[label][classes == c]
            centre = cloud.mean(axis=0)
            rms = np.sqrt(np.mean(np.sum((cloud - centre) ** 2, axis=1)))
            np.testing.assert_allclose(tga.centres[c, j], centre, rtol=1e-12, atol=1e-15)
            assert tga.radii[c, j] == pytest.approx(2.5 * rms, rel=1e-12)
        assert tga.counts[c] == np.sum(classes == c)


def test_radius_scales_linearly_with_variability_and_with_the_body():
    rng = np.random.default_rng(8)
    points = {"LHND": rng.normal(size=(80, 3)), "RHND": rng.normal(size=(80, 3))}
    classes = np.arange(80) % 4
    base = build_tga(points, classes, 4)
    np.testing.assert_allclose(build_tga(points, classes, 4, variability=4.0).radii, 4 * base.radii)
    np.testing.assert_array_equal(build_tga(points, classes, 4, variability=0.0).radii, 0.0)
    # the paper's resizing (eq. 2) assumes radius proportional to segment length
    scaled = build_tga({k: 0.6 * v for k, v in points.items()}, classes, 4)
    np.testing.assert_allclose(scaled.radii, 0.6 * base.radii, rtol=1e-12)
    np.testing.assert_allclose(scaled.centres, 0.6 * base.centres, rtol=1e-12)


@pytest.mark.parametrize(
    ("classes", "n", "variability", "match"),
    [
        ([0, 1, 0, 1], 3, 1.0, r"class\(es\) 2 of 3 have no frames"),
        ([0, 1, 0], 2, 1.0, "class_index has shape"),
        ([0, 1, 2, 1], 2, 1.0, "must lie in -1..1"),
        ([0, 1, -2, 1], 2, 1.0, "must lie in -1..1"),
        ([0, 1, 0, 1], 2, -1.0, "variability must be a number >= 0"),
        ([0, 1, 0, 1], 2, float("nan"), "variability must be"),
    ],
)
def test_bad_input(classes, n, variability, match):
    points = {"HEAD": np.zeros((4, 3))}
    with pytest.raises(MeterError, match=match):
        build_tga(points, np.array(classes), n, variability)


def test_salsa_tga_end_to_end():
    motion = load_motion(data.default_clip(), trim_frames="auto")
    body = to_body_frame(body_points(motion))
    meter = estimate_meter(motion)
    class_index, n_classes = metrical_classes(meter, motion.times)
    tga = build_tga(body, class_index, n_classes)
    assert tga.centres.shape == (8, 18, 3) and tga.radii.shape == (8, 18)
    assert np.isfinite(tga.centres).all() and tga.counts.min() >= 7
    # CHIP is the body frame's origin: its sphere is a point at zero
    chip = LABELS.index("CHIP")
    np.testing.assert_allclose(tga.centres[:, chip], 0, atol=1e-12)
    np.testing.assert_allclose(tga.radii[:, chip], 0, atol=1e-12)
    # the hands move between bars, the hips barely do: spheres of a few cm to a few dm
    hands = [LABELS.index("LHND"), LABELS.index("RHND")]
    assert 0.02 < tga.radii[:, hands].min() and tga.radii[:, hands].max() < 0.5
    assert tga.radii[:, LABELS.index("LHIP")].max() < 0.01  # fixed by the hip line
    # and the sphere centres still look like a person: head up, feet down, left on the left
    centres = dict(zip(LABELS, np.moveaxis(tga.centres, 1, 0), strict=True))
    assert (centres["HEAD"][:, 2] > 0.5).all() and (centres["LFOOT"][:, 2] < -0.7).all()
    assert (centres["LSH"][:, 1] > 0.05).all() and (centres["RSH"][:, 1] < -0.05).all()
