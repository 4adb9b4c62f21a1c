"""What an engine made of the step plan, on recordings made by hand: touchdown timing and
placement, the turn the plan did not ask for, slip counted only in planned support."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dancebench.common import balance
from dancebench.measures.recording import dynamic_balance
from dancebench.measures.steps import (
    TOUCH_FRACTION,
    StepSchedule,
    step_measures,
    yaw_drift_deg,
)
from dancebench.robots import nao
from dancebench.robots.nao.kinematics import sole_corners
from dancebench.stepping.whole_body import yaw_matrices

RATE = 100.0
WEIGHT = nao.total_mass() * balance.GRAVITY


def recording(n=300, yaw=None, lift=None):
    """NAO standing still in its zero pose (soles 100 mm apart), the torso turning by
    ``yaw`` (n,) [rad]; over the samples ``lift`` (slice) the left foot unloaded and up by
    9 mm (the left leg bent with the sole kept flat, right under the hip)."""
    times = np.arange(n) / RATE
    q = np.zeros((n, len(nao.JOINT_NAMES)))
    corners = sole_corners({})
    height = -min(float(c[..., 2].min()) for c in corners.values())
    position = np.tile([0.0, 0.0, height], (n, 1))
    rotation = yaw_matrices(np.zeros(n) if yaw is None else yaw)
    force = np.tile([0.5 * WEIGHT, 0.5 * WEIGHT], (n, 1))
    if lift is not None:
        force[lift, 0] = 0.0
        force[lift, 1] = WEIGHT
        k = np.arange(n)[lift]
        q[k, nao.JOINT_NAMES.index("LHipPitch")] = -0.3
        q[k, nao.JOINT_NAMES.index("LKneePitch")] = 0.6
        q[k, nao.JOINT_NAMES.index("LAnklePitch")] = -0.3
    return SimpleNamespace(times=times, q=q, base_position=position, base_rotation=rotation,
                           foot_force=force, cop=np.zeros((n, 3)), com=position.copy(),
                           other_force=np.zeros(n), q_commanded=q.copy())  # fmt: skip


def test_a_touchdown_is_timed_and_placed_against_the_plan():
    rec = recording(lift=slice(100, 150))
    # the plan: the left foot lands at 1.52 s, 0.1 m left of the right foot, no turn
    good = StepSchedule(np.full(300, 3), (("left", 1.52, (0.0, 0.1, 0.0)),))
    out = step_measures(rec, good, 300)
    assert out["touchdowns"] == 1
    assert out["timing_error_ms_max"] == pytest.approx(20.0, abs=1e-6)  # it touched at 1.50
    assert out["placement_error_mm_max"] == pytest.approx(0.0, abs=1e-6)
    # planned 15 mm further ahead: the landing is 15 mm off
    off = StepSchedule(np.full(300, 3), (("left", 1.52, (0.015, 0.1, 0.0)),))
    assert step_measures(rec, off, 300)["placement_error_mm_max"] == pytest.approx(15.0,
                                                                                   abs=1e-6)


def test_a_touchdown_too_far_from_the_planned_time_is_not_matched():
    rec = recording(lift=slice(100, 150))
    late = StepSchedule(np.full(300, 3), (("left", 1.8, (0.0, 0.1, 0.0)),))
    assert step_measures(rec, late, 300)["touchdowns"] == 0
    wrong_foot = StepSchedule(np.full(300, 3), (("right", 1.5, (0.0, -0.1, 0.0)),))
    assert step_measures(rec, wrong_foot, 300)["touchdowns"] == 0


def test_a_light_touch_is_a_touchdown():
    rec = recording(lift=slice(100, 150))
    rec.foot_force[150:160, 0] = 1.1 * TOUCH_FRACTION * WEIGHT  # barely loaded yet
    out = step_measures(rec, StepSchedule(np.full(300, 3), (("left", 1.5, (0, 0.1, 0)),)), 300)
    assert out["touchdowns"] == 1 and out["timing_error_ms_max"] == pytest.approx(0.0)


def test_yaw_drift_is_the_turn_the_plan_did_not_ask_for():
    turn = np.radians(np.linspace(0.0, 12.0, 300))
    rec = recording(yaw=turn)
    assert yaw_drift_deg(rec, None, 300) == pytest.approx(12.0)
    asked = StepSchedule(np.full(300, 3), (), np.radians(np.linspace(0.0, 10.0, 300)))
    assert yaw_drift_deg(rec, asked, 300) == pytest.approx(2.0)
    assert yaw_drift_deg(recording(yaw=-turn), None, 300) == pytest.approx(-12.0)  # signed
    assert yaw_drift_deg(rec, None, 100) == pytest.approx(12.0 * 99 / 299)  # upright only


def test_slip_counts_only_while_the_plan_has_the_foot_in_support():
    """The left foot slides 30 mm during a stretch the plan has it in the air (a swing): no
    slip; the same slide while the plan has it down is slip."""
    rec = recording()
    slide = np.zeros(300)
    slide[100:150] = np.linspace(0.0, 0.03, 50)
    slide[150:] = 0.03
    # move the whole robot: both soles slide with it (the base carries them)
    rec.base_position[:, 0] += slide
    swing = np.full(300, 3)
    swing[95:155] = 2  # left foot planned up
    planned_up = dynamic_balance(rec, StepSchedule(swing, (), np.zeros(300)))
    assert planned_up["foot_slip_max_mm"]["left"] == pytest.approx(0.0, abs=1e-6)
    assert planned_up["foot_slip_max_mm"]["right"] == pytest.approx(30.0, abs=1e-6)
    down = dynamic_balance(rec, StepSchedule(np.full(300, 3), (), np.zeros(300)))
    assert down["foot_slip_max_mm"]["left"] == pytest.approx(30.0, abs=1e-6)
