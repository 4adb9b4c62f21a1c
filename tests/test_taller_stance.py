"""The stepping dance's *taller stance* (the refinement's fallback before standing): the torso
raised and its bounce scaled down, worked out by hand on a bounce of known size, and on a clip
outside the bundle whose stance knees are over their torque in single support at every step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dancebench.meter.beats import meter_from_bpm
from dancebench.stepping.dance import TORSO_RANGE, torso_heights

DAZ = Path(__file__).parent / "data" / "cmu_daz_05_20_modern_dance.bvh"
N_CLASSES = 8


def bounce_points(amplitude_m: float, middle_m: float = 0.16) -> dict:
    """Key-poses whose waist is ``middle_m +- amplitude_m`` over the ankles, class by class
    (the torso 0.13 m higher: NAO's hip under the torso and ankle over the sole)."""
    waist = middle_m + amplitude_m * np.cos(np.arange(N_CLASSES) * np.pi / 2)
    zeros = np.zeros((N_CLASSES, 3))
    chip = zeros.copy()
    chip[:, 2] = waist
    return {"CHIP": chip, "LANK": zeros, "RANK": zeros}


def heights(points, stance=(0.0, 1.0), seconds=4.0):
    times = np.arange(int(seconds * 100)) / 100.0
    return torso_heights(points, meter_from_bpm(120.0, 0.0, seconds), seconds, times, *stance)


@pytest.mark.parametrize(("lift", "bounce"), [(0.008, 0.5), (0.015, 0.3), (0.0, 1.0)])
def test_a_taller_stance_raises_the_mean_and_scales_the_bounce(lift, bounce):
    """A 2 mm bounce (far under the vertical-acceleration cap at 120 bpm, so nothing else
    scales it): the mean rises by exactly ``lift`` and the motion around it is ``bounce``
    times the dancer's (a lift with the other sign, or the bounce left whole, fails)."""
    points = bounce_points(0.002)
    dancer, taller = heights(points), heights(points, (lift, bounce))
    assert np.ptp(dancer) > 0.003  # the bounce is there to scale
    assert taller.mean() == pytest.approx(dancer.mean() + lift, abs=1e-9)
    np.testing.assert_allclose(taller - taller.mean(), bounce * (dancer - dancer.mean()),
                               atol=1e-9)  # fmt: skip


def test_a_taller_stance_stays_within_the_torso_range():
    """Raised past its top, the torso stops at TORSO_RANGE's top, and no sample leaves it."""
    points = bounce_points(0.002)
    taller = heights(points, (0.2, 0.5))
    assert taller.max() <= TORSO_RANGE[1] + 1e-12 and taller.min() >= TORSO_RANGE[0] - 1e-12
    assert taller.mean() == pytest.approx(TORSO_RANGE[1], abs=0.002)


@pytest.mark.slow  # three refinements of a slower clip outside the bundle: the slow set
def test_a_clip_whose_every_step_overloads_a_knee_steps_taller_instead_of_standing(tmp_path):
    """CMU 05_20 (Daz skeleton) played at 0.8 of its speed: every single support puts a stance knee
    over its torque at the dancer's depth, so holding steps cannot cure it and the dance
    used to stand; it now steps, taller."""
    from dancebench.mocap.variants import time_warped
    from dancebench.run.pipeline import DanceInputs, prepare_dance
    from dancebench.stepping.refinement import TALLER

    path = tmp_path / "faster.bvh"
    path.write_text(time_warped(DAZ.read_text(), 0.8))
    stepping = prepare_dance(DanceInputs(mocap=path), with_table=False).stepping
    assert any("torque" in f for f in stepping.first_check.failures())
    assert stepping.dance is not None, stepping.fallbacks
    assert stepping.check.ok
    names = [f"taller stance +{1e3 * lift:.0f} mm, bounce {b:g}" for lift, b in TALLER]
    assert stepping.fallbacks[0] == "the dancer's height" and stepping.fallbacks[1] in names
    assert len(stepping.dance.plan.steps) >= 10
