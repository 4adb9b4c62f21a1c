"""Joint-limit and velocity-limit reports, and clamping."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.common.errors import RetargetError
from dancebench.retarget.limits import (
    clamp_to_limits,
    joint_limit_violations,
    velocity_violations,
)
from dancebench.robots import nao

LIMITS = nao.limits()


def test_in_limit_angles_report_nothing_and_clamp_to_themselves():
    q = nao.sample_configurations(500, seed=1)
    assert joint_limit_violations(q) == []
    clamped = clamp_to_limits(q)
    assert all(np.array_equal(clamped[k], q[k]) for k in q)


def test_violations_name_joint_bound_distance_and_frames():
    lower, upper = LIMITS["LKneePitch"][:2]
    q = {"LKneePitch": np.array([0.5, upper + 0.2, upper + 0.05, lower - 0.3, 1.0])}
    found = {(v.joint, v.bound): v for v in joint_limit_violations(q)}
    assert set(found) == {("LKneePitch", "upper"), ("LKneePitch", "lower")}
    assert found["LKneePitch", "upper"].frames == (1, 2)
    assert found["LKneePitch", "upper"].worst == pytest.approx(0.2)
    assert found["LKneePitch", "upper"].limit == upper
    assert found["LKneePitch", "lower"].frames == (3,)
    assert found["LKneePitch", "lower"].worst == pytest.approx(0.3)
    np.testing.assert_allclose(clamp_to_limits(q)["LKneePitch"], [0.5, upper, upper, lower, 1.0])


def test_angles_are_measured_and_clamped_on_the_circle():
    # -3.1 rad of knee is 3.18 rad of bend: 1.07 rad past fully bent, 3.0 rad past straight.
    lower, upper = LIMITS["LKneePitch"][:2]
    q = {"LKneePitch": np.array([-3.1])}
    (violation,) = joint_limit_violations(q)
    assert violation.bound == "upper"
    assert violation.worst == pytest.approx(2 * np.pi - 3.1 - upper)
    assert clamp_to_limits(q)["LKneePitch"][0] == upper
    # Just below the lower bound stays at the lower bound.
    assert clamp_to_limits({"LKneePitch": lower - 0.01})["LKneePitch"][0] == lower


def test_hip_yaw_pitch_is_one_motor():
    q = {"LHipYawPitch": np.array([2.0]), "RHipYawPitch": np.array([2.0])}
    assert [v.joint for v in joint_limit_violations(q)] == ["LHipYawPitch"]
    clamped = clamp_to_limits(q)
    assert clamped["LHipYawPitch"] == clamped["RHipYawPitch"]


def test_velocity_report_uses_the_vendor_limit():
    limit = LIMITS["LElbowYaw"][2]
    times = np.arange(5) * 0.01
    q = {"LElbowYaw": np.array([0.0, 0.5 * limit * 0.01, 0.5 * limit * 0.01 + 2 * limit * 0.01,
                                0.0, 0.0])}  # fmt: skip
    (violation,) = velocity_violations(times, q)
    assert violation.joint == "LElbowYaw" and violation.limit == limit
    assert violation.intervals == (1, 2)
    assert violation.peak == pytest.approx(2.5 * limit)
    assert velocity_violations(times, q, margin=3.0) == []


def test_bad_input_is_a_user_error():
    with pytest.raises(RetargetError, match="unknown"):
        clamp_to_limits({"LElbow": 0.0})
    with pytest.raises(RetargetError, match="increasing"):
        velocity_violations(np.array([0.0, 0.0]), {"LElbowYaw": np.zeros(2)})
    with pytest.raises(RetargetError, match="shape"):
        velocity_violations(np.array([0.0, 1.0]), {"LElbowYaw": np.zeros(3)})
