"""The stepping dance's first fallback, *arms clear*: where its check finds an arm link too
close to the body, the arms are solved again for a wider clearance before any step is given
up. CMU 05_20 on the Daz release's skeleton (tests/data/, not bundled) is the case that asks
for it: its right wrist passes 2.6 mm from the right thigh in the first attempt, whose arm
solve aimed for 12 mm against the retargeting's legs, not the leaning legs danced."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dancebench.stepping.refinement import WIDER_CLEARANCE, arm_too_close

DAZ = Path(__file__).parent / "data" / "cmu_daz_05_20_modern_dance.bvh"


@pytest.mark.parametrize(("pairs", "arm"), [
    ((), False), (("LThigh|RThigh",), False), (("RThigh|r_wrist",), True),
    (("LTibia|RTibia", "Head|LForeArm"), True), (("LBicep|Torso",), True)])  # fmt: skip
def test_an_arm_is_too_close_when_a_short_pair_has_an_arm_link(pairs, arm):
    assert arm_too_close(SimpleNamespace(pairs_left=pairs)) == arm


def test_the_aims_widen():
    from dancebench.stepping.check import CLEARANCE as CHECKED
    from dancebench.stepping.upper_body import CLEARANCE

    assert CHECKED < CLEARANCE < WIDER_CLEARANCE[0] < WIDER_CLEARANCE[1]


@pytest.fixture(scope="module")
def daz():
    from dancebench.run.pipeline import DanceInputs, prepare_dance

    return prepare_dance(DanceInputs(mocap=DAZ), with_table=False)


@pytest.mark.slow  # a whole refinement on a clip outside the bundle: in the slow set
def test_an_arm_too_close_is_cleared_before_any_step_is_given_up(daz):
    stepping = daz.stepping
    assert arm_too_close(stepping.first_check), stepping.first_check.failures()
    assert stepping.dance is not None, stepping.fallbacks
    # (within reach the wrist comes closer still; at the dancer's height its arms clear)
    assert stepping.fallbacks == ("the dancer's height", "arms clear 20 mm")
    assert stepping.check.ok and stepping.check.clearance_m >= 0.005
    # no step narrowed or held (the fallbacks say so): the arms paid, not the feet
    assert len(stepping.dance.plan.steps) >= 2


@pytest.mark.slow
def test_the_arm_solve_keeps_the_wider_clearance_it_aims_for(daz):
    """Against the same legs, the 20 mm aim keeps every arm pair further apart than the
    12 mm aim, along every transition, and at least the check's 5 mm."""
    from dancebench.refine.collision_repair import path_clearance
    from dancebench.refine.optimise import keypose_spacing
    from dancebench.refine.variables import variables_of
    from dancebench.robots.nao.collision_pairs import collision_pairs
    from dancebench.stepping.upper_body import ARM_LINKS, CLEARANCE, PATH_SAMPLES, dance_arms

    spacing = keypose_spacing(daz.meter, float(daz.motion.times[-1]))
    pairs = [p for p in collision_pairs() if set(p) & ARM_LINKS]
    nearest = {}
    for aim in (CLEARANCE, WIDER_CLEARANCE[0]):
        arms = dance_arms(daz.retargeting.angles, daz.keyposes.points, spacing, aim)
        at, along = path_clearance(variables_of(arms), PATH_SAMPLES, pairs)
        nearest[aim] = min(float(at.min()), float(along.min()))
    assert nearest[WIDER_CLEARANCE[0]] > nearest[CLEARANCE] + 0.003
    assert nearest[WIDER_CLEARANCE[0]] >= 0.005
    assert np.isfinite(list(nearest.values())).all()
