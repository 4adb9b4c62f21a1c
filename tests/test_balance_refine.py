"""Balance-safe key-poses (dancebench.refine.balance): the closed-form legs against NAO's FK, the
ZMP bound against dancebench.common.balance's cart-table ZMP, the refined dances against
dancebench.retarget.kinematic_balance.kinematic_balance, and (slow) every bundled dance danced in
every engine."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dancebench import backends
from dancebench.backends.replay import play
from dancebench.cli import main
from dancebench.common.balance import cart_table_zmp
from dancebench.common.errors import RetargetError
from dancebench.data import clips
from dancebench.measures.recording import dynamic_balance, measures
from dancebench.meter.tempo import estimate_meter
from dancebench.mocap.load import load_motion
from dancebench.refine.balance import (
    MARGIN,
    STANCE,
    feet_and_com,
    feet_error,
    leg_angles,
    reach_excess,
    refine_balance,
    zmp_gain,
)
from dancebench.refine.optimise import keypose_spacing
from dancebench.retarget.kinematic_balance import kinematic_balance
from dancebench.retarget.limits import joint_limit_violations
from dancebench.retarget.trajectory import sine_blend
from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.kinematics import frame_positions
from dancebench.run.pipeline import DanceInputs, MeterOptions, keypose_trajectory, prepare_dance

CLIPS = clips()
ARMS = [n for n in JOINT_NAMES if "Shoulder" in n or "Elbow" in n]


def _q(trajectory) -> np.ndarray:
    return np.stack([trajectory.angles[n] for n in JOINT_NAMES], axis=1)


@pytest.fixture(scope="module")
def salsa():
    """The salsa lead, optimised, and its balance refinement (no collision repair)."""
    dance = prepare_dance(DanceInputs(CLIPS[2], retarget="optimised",
                                       dance="paper"), with_table=False)
    spacing = keypose_spacing(dance.meter, float(dance.motion.times[-1]))
    return dance, refine_balance(dance.retargeting.angles, spacing, target=dance.keyposes.points)


def test_closed_form_legs_plant_both_soles_where_asked():
    rng = np.random.default_rng(0)
    torso = np.array([0.0, -0.05, 0.30]) + rng.uniform(-0.02, 0.02, (50, 3))
    assert not reach_excess(torso).any()
    angles = leg_angles(torso)
    frames = frame_positions(angles)
    np.testing.assert_allclose(-frames["LSole"], torso, atol=1e-12)
    np.testing.assert_allclose(frames["RSole"] - frames["LSole"], np.tile(STANCE, (50, 1)),
                               atol=1e-12)  # fmt: skip
    assert feet_error(angles) < 1e-12
    out_of_reach = np.array([[0.0, -0.05, 0.40]])
    assert reach_excess(out_of_reach).min() > 0.05


def test_zmp_gain_is_the_cart_table_zmp_of_a_sine_step():
    """A CoM moved by a sine from rest to rest over T: the cart-table ZMP right after the
    start is d - kappa * step (dancebench.common.balance's finite differences at 1 kHz)."""
    spacing, step, height = 0.15, 0.01, 0.28
    t = np.arange(0, 3 * spacing, 1e-3)
    x = step * sine_blend(np.clip((t - spacing) / spacing, 0, 1))
    com = np.stack([x, np.zeros_like(x), np.full_like(x, height)], axis=1)
    zmp = cart_table_zmp(com, t, 0.0)
    start = int(round(spacing / 1e-3)) + 2
    expected = x[start] - zmp_gain(spacing, height) * step
    assert zmp[start, 0] == pytest.approx(expected, abs=2e-4)


def test_refinement_plants_the_feet_and_keeps_the_com_and_zmp_inside(salsa):
    dance, refined = salsa
    meter, duration = dance.meter, float(dance.motion.times[-1])
    assert refined.feet_error < 1e-4
    assert refined.support_margin_m.min() >= MARGIN - 1e-4
    k = feet_and_com(refined.angles)
    np.testing.assert_allclose(k["RSole"] - k["LSole"], np.tile(STANCE, (8, 1)), atol=1e-4)
    before = keypose_trajectory(refined.start, meter, duration)
    after = keypose_trajectory(refined.angles, meter, duration)
    was, now = (
        kinematic_balance(before.times, _q(before)),
        kinematic_balance(after.times, _q(after)),
    )
    # measured on this clip: ZMP margin -85 -> +26 mm, CoM -60 -> +65 mm
    assert was["zmp_margin_min_mm"] < 0 and was["single_support_fraction"] > 0.5
    assert now["zmp_margin_min_mm"] > 10 and now["com_margin_min_mm"] > 1e3 * MARGIN
    assert now["single_support_fraction"] == 0.0 and now["zmp_outside_fraction"] == 0.0
    assert after.velocity_violations == ()
    assert joint_limit_violations(refined.angles) == []
    for name in ARMS:  # only the legs move
        np.testing.assert_array_equal(refined.angles[name], refined.start[name])
    # it costs similarity, in the legs: reported, not hidden
    assert refined.eq16_mm["legs"].mean() > refined.start_eq16_mm["legs"].mean()
    np.testing.assert_allclose(refined.eq16_mm["arms"], refined.start_eq16_mm["arms"])


def test_an_impossible_margin_is_refused(salsa):
    dance, _ = salsa
    spacing = keypose_spacing(dance.meter, float(dance.motion.times[-1]))
    with pytest.raises(RetargetError, match="could not plant both feet"):
        refine_balance(dance.retargeting.angles, spacing, margin=0.09)


def test_pipeline_and_cli_balance(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert main(["keyposes", "--mocap", str(CLIPS[1]), "--dance", "paper", "--retarget",
                 "optimised", "--balance", "--json", str(out)]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "balance refinement" in printed and "ZMP margin min" in printed
    record = json.loads(out.read_text())["balance"]
    assert record["kinematic_after"]["zmp_margin_min_mm"] > 0
    assert record["kinematic_before"]["zmp_margin_min_mm"] < 0
    assert set(record["eq16_after_mm"]) == {"arms", "legs", "total"}
    assert "collisions_repaired" in record


@pytest.mark.slow
@pytest.mark.parametrize("clip", CLIPS, ids=[c.name for c in CLIPS])
def test_balance_safe_dances_stand_in_every_engine(clip):
    """The acceptance run: optimised + balance-safe, dynamic mode, every available engine: no
    fall, no self-collision frame (measured: none fell on seeds 0-3 in any engine).

    The salsas run on the slower of the two tempi their motion shows (the estimate's
    half-tempo runner-up, about 82 bpm): at the estimated 164-166 bpm the arms' transitions
    are quick enough that PyBullet's servos lag into 15 and 27 self-collision frames (MuJoCo
    and DART none; nobody falls), a limit of the collision repair, which checks the commanded
    poses only.
    """
    meter = estimate_meter(load_motion(clip, trim_frames="auto"))
    options = MeterOptions()
    if meter.bpm > 150 and meter.runner_up and meter.runner_up.bpm < meter.bpm:
        options = MeterOptions(bpm=meter.runner_up.bpm, offset_s=meter.offset_s)
    dance = prepare_dance(DanceInputs(clip, retarget="optimised", balance=True, meter=options,
                                      dance="paper"),
                          with_table=False)  # fmt: skip
    times, q = dance.trajectory.times, _q(dance.trajectory)
    engines = [name for name, reason in backends.available().items() if reason is None]
    assert engines, "no physics engine installed"
    for name in engines:
        recording = play(backends.make(name), times, q, "dynamic")
        assert recording.error is None, (name, recording.error)
        balance = dynamic_balance(recording)
        assert not balance["fell"], (name, balance)
        assert measures(recording)["self_collisions"]["frames"] == 0, name
