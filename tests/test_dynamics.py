"""Dynamic mode in every available engine: contract, standing, falling, and the measures."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench import backends
from dancebench.backends.replay import play
from dancebench.measures.recording import dynamic_balance, measures
from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.kinematics import com_position

AVAILABLE = [name for name, reason in backends.available().items() if reason is None]
RATE_HZ = 100.0
# Arms relaxed a little so no joint sits on a limit while standing.
STAND = {"LElbowRoll": -0.3, "RElbowRoll": 0.3, "LShoulderPitch": 1.4, "RShoulderPitch": 1.4}


def hold(pose: dict, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    times = np.arange(0.0, seconds, 1.0 / RATE_HZ)
    row = np.array([pose.get(name, 0.0) for name in JOINT_NAMES])
    return times, np.tile(row, (len(times), 1))


def throw_forward(seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Bend over at the hips as fast as the servos allow, arms thrown forward and up: the
    centre of mass leaves the feet and the robot topples forward."""
    times, q = hold(STAND, seconds)
    bend = np.clip((times - 0.2) / 0.3, 0.0, 1.0)
    for side in "LR":
        q[:, JOINT_NAMES.index(f"{side}HipPitch")] = -1.5 * bend
        q[:, JOINT_NAMES.index(f"{side}ShoulderPitch")] = 1.4 - 2.9 * bend
    return times, q


@pytest.fixture(scope="module", params=AVAILABLE)
def engine(request):
    instance = backends.make(request.param)
    yield instance
    instance.close()


@pytest.fixture(scope="module")
def standing(engine):
    times, q = hold(STAND, 5.0)
    return play(engine, times, q, "dynamic")


def test_same_inputs_give_the_same_numbers(engine):
    times, q = throw_forward(0.6)
    first, second = play(engine, times, q, "dynamic"), play(engine, times, q, "dynamic")
    for field in ("q", "dq", "base_position", "com", "foot_force", "cop"):
        np.testing.assert_array_equal(getattr(first, field), getattr(second, field), field)
    assert measures(first) == measures(second)


def test_values_are_finite_and_shaped(standing):
    n = len(standing.times)
    assert standing.error is None
    assert standing.q.shape == (n, 26) and standing.frames.shape == (n, 28, 3)
    for field in ("q", "dq", "base_position", "base_rotation", "com", "foot_force"):
        assert np.isfinite(getattr(standing, field)).all(), field


def test_reset_really_resets(engine):
    engine.reset(STAND)
    fresh = engine.state()
    engine.set_targets({"LHipPitch": -1.0, "LKneePitch": 1.5})
    engine.step(300)
    assert np.abs(engine.state().q - fresh.q).max() > 0.1  # it did move
    engine.reset(STAND)
    again = engine.state()
    assert again.time == 0.0
    np.testing.assert_allclose(again.q, fresh.q, atol=1e-12)
    np.testing.assert_allclose(again.base_position, fresh.base_position, atol=1e-12)
    np.testing.assert_allclose(again.dq, 0.0, atol=1e-12)


def test_standing_still_for_5_s(standing):
    balance = dynamic_balance(standing)
    assert not balance["fell"]
    # The floor carries the robot's weight: mean of the foot forces within 2 %.
    assert balance["floor_force_mean_N"] == pytest.approx(balance["weight_N"], rel=0.02)
    assert balance["com_margin_min_mm"] > 0 and balance["cop_margin_min_mm"] > 0
    assert balance["com_outside_fraction"] == 0 and balance["cop_outside_fraction"] == 0
    assert balance["double_support_fraction"] == 1.0


def test_throwing_the_torso_forward_makes_it_fall(engine):
    times, q = throw_forward()
    balance = dynamic_balance(play(engine, times, q, "dynamic"))
    assert balance["fell"], balance
    assert 0.2 < balance["fall_time_s"] < 2.0


def test_engine_com_is_nao_com(engine):
    """The recordings' CoM comes from NAO's inertials; each engine's own must agree."""
    engine.reset(STAND | {"LHipRoll": 0.2, "RHipRoll": 0.2, "HeadYaw": 1.0})
    engine.step(200)
    state = engine.state()
    ours = (
        state.base_position
        + state.base_rotation @ com_position(dict(zip(JOINT_NAMES, state.q, strict=True)))[0]
    )
    np.testing.assert_allclose(state.com, ours, atol=1e-6)


def test_divergence_is_a_named_error(engine):
    from dancebench.common.errors import SimulationDiverged

    engine.reset(STAND)
    engine.set_joint_velocities({"LKneePitch": 1e5})
    with pytest.raises(SimulationDiverged, match=engine.name):
        engine.step(10)


def test_divergence_mid_run_is_recorded_not_raised(engine):
    times, q = hold(STAND, 1.0)

    def kick(done, total):  # the engine diverges halfway through the run
        if done >= total // 2:
            engine.set_joint_velocities({"RKneePitch": 1e5})

    recording = play(engine, times, q, "dynamic", progress=kick)
    assert recording.error is not None and recording.error.startswith(engine.name)
    assert total_frames_before(recording, times)
    assert measures(recording)["error"] == recording.error


def total_frames_before(recording, times) -> bool:
    """The run stopped at the kick: fewer frames than commanded, all of them finite."""
    return 0 < len(recording.times) < len(times) and np.isfinite(recording.q).all()


def test_a_push_makes_it_fall(engine):
    """A hard shove backwards at the hips (a velocity kick on both hip pitches)."""
    times, q = hold(STAND, 2.0)
    kicked = []

    def shove(done, total):
        if not kicked and done >= total // 10:
            engine.set_joint_velocities(
                {"LHipPitch": 25.0, "RHipPitch": 25.0, "LAnklePitch": 25.0, "RAnklePitch": 25.0}
            )
            kicked.append(done)

    balance = dynamic_balance(play(engine, times, q, "dynamic", progress=shove))
    assert balance["fell"], balance
