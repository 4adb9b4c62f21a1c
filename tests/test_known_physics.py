"""Known-answer physics in every engine, and the settings each engine really runs with.

The references are analytic (1/2 g t^2, the weight, statics of a body at rest, a first-order
servo law, an imposed rotation) or the fairness protocol itself, never an engine's own output:
a time step left at an engine default, a quaternion read in the wrong order, a servo gain off
by a factor, or a damping term one engine adds must each fail here.
"""

from __future__ import annotations

import numpy as np
import pytest
from engines import require

from dancebench import backends
from dancebench.backends.fairness import (
    DEFAULT_TIMESTEP,
    GRAVITY,
    SERVO_TIME_CONSTANT,
    expected_settings,
    mismatches,
)
from dancebench.backends.replay import play
from dancebench.common import balance
from dancebench.common.rotations import quaternion_to_matrix
from dancebench.measures.recording import dynamic_balance, smoothing_window
from dancebench.retarget.limits import clamp_to_limits
from dancebench.robots.nao import JOINT_NAMES

AVAILABLE = [name for name, reason in backends.available().items() if reason is None]
#: a tilt with no symmetry: 0.7 rad about (1, 2, 3)/|.|, so no two axes or signs can be
#: swapped without changing the matrix (a 180 deg or single-axis case would hide that)
TILT_AXIS, TILT_ANGLE = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0), 0.7
#: The servo step test's joint: no gravity load and a small step, so the torque bound is far.
SERVO_JOINT, SERVO_STEP = "HeadYaw", 0.002
#: How far each engine's step response may be from the first-order law as it discretises
#: it (fraction of the step), and why.
SERVO_TOLERANCE = {
    # velocity constraints, explicit: q_n = 1 - (1 - dt / tau)^n up to the solver's tolerance
    "pybullet": 0.01,
    "dart": 0.01,
    # a PD law with a finite damping gain (kv = 1 N m s/rad) on the head's ~1e-3 kg m^2,
    # integrated implicitly (the discrete integrator): q_n = 1 - (tau / (tau + dt))^n, with
    # the ~1 ms lag the inertia adds that the constraint servos do not have (fairness.py)
    "mujoco": 0.10,
}
#: Engines whose servo is the implicit (backward Euler) discretisation of the law.
IMPLICIT_SERVO = {"mujoco"}


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@pytest.fixture(scope="module", params=AVAILABLE)
def engine(request):
    instance = backends.make(request.param)
    yield instance
    instance.close()


# -- settings read back from the engine --------------------------------------------------------
@pytest.mark.parametrize("timestep", [DEFAULT_TIMESTEP, 0.5e-3, 2e-3])
@pytest.mark.parametrize("name", AVAILABLE)
def test_every_engine_runs_with_the_protocol_settings(name, timestep):
    with backends.make(name, timestep=timestep) as engine:
        reported = engine.settings()
        expected = expected_settings(name, timestep)
        assert mismatches(reported, expected) == {}
        assert reported["timestep_s"] == pytest.approx(timestep, rel=1e-12)
        assert reported["gravity_m_s2"] == pytest.approx(GRAVITY, rel=1e-12)


def test_the_default_timestep_is_the_protocols():
    for name in AVAILABLE:
        with backends.make(name) as engine:
            assert engine.settings()["timestep_s"] == DEFAULT_TIMESTEP == 1e-3


def test_a_setting_left_at_an_engine_default_is_a_mismatch():
    expected = expected_settings("mujoco")
    assert mismatches({**expected, "timestep_s": 0.002}, expected) == {
        "timestep_s": (0.001, 0.002)
    }
    assert "cone" in mismatches({**expected, "cone": "mjCONE_ELLIPTIC"}, expected)


@pytest.mark.parametrize(
    "name, options, key, value",
    [
        ("mujoco", {"cone": "elliptic", "impratio": 10.0}, "cone", "mjCONE_ELLIPTIC"),
        ("mujoco", {"integrator": "implicitfast"}, "integrator", "mjINT_IMPLICITFAST"),
        ("mujoco", {"noslip_iterations": 10}, "noslip_iterations", 10),
        ("pybullet", {"solver_iterations": 200}, "numSolverIterations", 200),
        ("dart", {"lcp_solver": "pgs"}, "lcp_solver", "PgsBoxedLcpSolver"),
    ],
)
def test_backend_options_reach_the_engine(name, options, key, value):
    require(name)
    with backends.make(name, **options) as engine:
        settings = engine.settings()
        assert settings[key] == value and settings["options"] == options
        assert mismatches(settings, expected_settings(name, DEFAULT_TIMESTEP, options)) == {}


def test_unknown_backend_options_are_refused():
    with pytest.raises(ValueError, match="unknown backend option 'cone'"):
        backends.make(AVAILABLE[0] if AVAILABLE[0] != "mujoco" else "dart", cone="elliptic")


# -- free fall -----------------------------------------------------------------------------------
def test_free_fall_drops_half_g_t_squared(engine):
    """0.3 s of free fall from 2 m (no floor contact): the centre of mass drops g t^2 / 2
    (within 1 %, well above the integrators' n (n +- 1) / n^2 discretisation) and does not
    move sideways."""
    engine.reset()
    engine.set_base_pose([0.0, 0.0, 2.0], np.eye(3))
    start = engine.state().com
    steps = int(round(0.3 / DEFAULT_TIMESTEP))
    engine.step(steps)
    now = engine.state()
    assert now.time == pytest.approx(0.3)
    drop = start[2] - now.com[2]
    assert drop == pytest.approx(0.5 * GRAVITY * 0.3**2, rel=0.01)
    # and exactly as the three engines' semi-implicit Euler integrates it, v first, then x:
    # g dt^2 n (n + 1) / 2; a damping term (PyBullet's 0.04 default) falls 1 % short of it
    dt = DEFAULT_TIMESTEP
    assert drop == pytest.approx(GRAVITY * dt**2 * steps * (steps + 1) / 2, rel=1e-3)
    np.testing.assert_allclose(now.com[:2], start[:2], atol=1e-6)
    assert len(now.contact_forces) == 0


# -- an imposed tilt, read back --------------------------------------------------------------------
def test_an_imposed_tilt_reads_back_in_state_and_sample(engine):
    tilt = rotation_about(TILT_AXIS, TILT_ANGLE)
    position = np.array([0.1, -0.2, 1.0])
    engine.reset()
    engine.set_base_pose(position, tilt)
    state, sample = engine.state(), engine.sample()
    np.testing.assert_allclose(state.base_rotation, tilt, atol=1e-6)
    np.testing.assert_allclose(state.base_position, position, atol=1e-6)
    np.testing.assert_allclose(quaternion_to_matrix(sample.base_quaternion).reshape(3, 3), tilt,
                               atol=1e-6)  # fmt: skip
    np.testing.assert_allclose(sample.base_position, position, atol=1e-6)
    # and through one tick of the replay's fast path (the per-step sample of a dynamic run)
    engine.set_base_pose(position, tilt)
    ticked, _ = engine.tick(state.q, 1)
    np.testing.assert_allclose(quaternion_to_matrix(ticked.base_quaternion).reshape(3, 3),
                               engine.state().base_rotation, atol=1e-9)  # fmt: skip
    assert np.arccos((np.trace(engine.state().base_rotation.T @ tilt) - 1) / 2) < 0.01


# -- standing still ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def neutral_stand(engine):
    """3 s standing in the neutral pose (every joint at 0, clamped into its limits)."""
    neutral = clamp_to_limits({name: np.zeros(1) for name in JOINT_NAMES})
    times = np.arange(0.0, 3.0, 0.01)
    q = np.tile([float(neutral[name][0]) for name in JOINT_NAMES], (len(times), 1))
    return play(engine, times, q, "dynamic")


def test_standing_still_floor_force_is_the_weight(neutral_stand):
    balance_ = dynamic_balance(neutral_stand)
    assert not balance_["fell"]
    weight = 5.305354 * GRAVITY  # NAO's mass from the vendor file (robots/nao/README.md)
    assert balance_["weight_N"] == pytest.approx(weight, rel=1e-6)
    total = neutral_stand.foot_force.sum(axis=1) + neutral_stand.other_force
    assert total.mean() == pytest.approx(weight, rel=0.02)
    assert neutral_stand.other_force.max() == 0.0


def test_standing_still_cop_is_under_the_com(neutral_stand):
    """At rest the centre of pressure is the CoM's ground projection (statics)."""
    window = smoothing_window(neutral_stand.times)
    cop = balance.smooth(neutral_stand.cop, window)[len(neutral_stand.times) // 3:]
    com = neutral_stand.com[len(neutral_stand.times) // 3:]
    offset = np.linalg.norm(cop[:, :2] - com[:, :2], axis=1)
    assert np.isfinite(offset).all() and offset.max() < 0.005, offset.max()


def test_standing_still_feet_do_not_slip(neutral_stand):
    slip = dynamic_balance(neutral_stand)["foot_slip_max_mm"]
    assert slip["left"] < 1.0 and slip["right"] < 1.0, slip


# -- a servo step ----------------------------------------------------------------------------------
def test_a_servo_step_follows_the_first_order_law(engine):
    """One joint's target steps by 2 mrad while the robot stands: the joint follows
    q(t) = step (1 - exp(-t / tau)), tau = 5 ms, as the engine discretises it."""
    stand = {"LShoulderPitch": 1.4, "RShoulderPitch": 1.4, "LElbowRoll": -0.3, "RElbowRoll": 0.3}
    engine.reset(stand)
    engine.step(300)
    j = JOINT_NAMES.index(SERVO_JOINT)
    start = engine.state().q[j]
    targets = np.array([stand.get(name, 0.0) for name in JOINT_NAMES])
    targets[j] = start + SERVO_STEP
    engine.set_targets(targets)
    response = []
    for _ in range(30):
        engine.step(1)
        response.append((engine.state().q[j] - start) / SERVO_STEP)
    response = np.array(response)
    n = np.arange(1, 31)
    dt = DEFAULT_TIMESTEP
    if engine.name in IMPLICIT_SERVO:
        discrete = 1.0 - (SERVO_TIME_CONSTANT / (SERVO_TIME_CONSTANT + dt)) ** n
    else:
        discrete = 1.0 - (1.0 - dt / SERVO_TIME_CONSTANT) ** n
    assert np.abs(response - discrete).max() < SERVO_TOLERANCE[engine.name]
    # the time to 63 % of the step is tau (exp(-1)), within the discretisation: 1.5 steps
    crossing = np.interp(1.0 - np.exp(-1.0), response[:15], n[:15] * dt)
    assert abs(crossing - SERVO_TIME_CONSTANT) < 1.5 * dt, crossing
    assert response[-1] == pytest.approx(1.0, abs=0.01)  # it gets there, without overshoot
    assert response.max() < 1.01


def test_a_ramp_of_samples_is_tracked_like_a_continuous_reference(engine):
    """The replay's interpolated targets (fairness.TARGETS): samples 10 ms apart moving a
    joint at 0.2 rad/s, given through ``tick(targets, 10, start)``. A first-order servo
    tracking a ramp of slope v settles to velocity v and a lag of (tau - dt) v behind the
    step's target (0.8 mrad: the explicit law q' = (r_next - q) / tau servos to the value the
    target has at the step's end; MuJoCo's implicit one lags tau v); held for
    the 10 ms instead (no ``start``), the servo would lurch after each sample and slow to
    about 0.3 v by its end."""
    stand = {"LShoulderPitch": 1.4, "RShoulderPitch": 1.4, "LElbowRoll": -0.3, "RElbowRoll": 0.3}
    engine.reset(stand)
    engine.step(300)
    j = JOINT_NAMES.index(SERVO_JOINT)
    targets = engine.state().q.copy()
    slope, period = 0.2, 10
    previous = targets.copy()
    for _ in range(20):  # 200 ms: 40 time constants, the ramp's steady state
        targets = previous.copy()
        targets[j] += slope * period * DEFAULT_TIMESTEP
        sample, _ = engine.tick(targets, period, previous)
        previous = targets
    tolerance = 0.02 if engine.name != "mujoco" else SERVO_TOLERANCE["mujoco"]
    assert sample.dq[j] == pytest.approx(slope, rel=tolerance)
    lag = targets[j] - sample.q[j]
    # (the implicit law servos q_next toward r_next: the lag is tau v)
    lead = 0.0 if engine.name in IMPLICIT_SERVO else DEFAULT_TIMESTEP
    expected = (SERVO_TIME_CONSTANT - lead) * slope
    assert lag == pytest.approx(expected, rel=max(0.05, tolerance))


def test_the_replay_gives_the_engines_interpolated_targets(engine):
    """Through the replay itself: a head-yaw ramp sampled at 100 Hz is reached at its own
    speed at the samples (held targets: about 0.3 of it, the servo having stopped)."""
    from dancebench.backends.replay import play

    times = np.arange(0.0, 0.3001, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    j = JOINT_NAMES.index(SERVO_JOINT)
    slope = 0.2
    q[:, j] = slope * times
    recording = play(engine, times, q, "dynamic", after_fall_s=None)
    tolerance = 0.02 if engine.name != "mujoco" else SERVO_TOLERANCE["mujoco"]
    np.testing.assert_allclose(recording.dq[10:, j], slope, rtol=tolerance)


def test_no_engine_caps_the_servo_velocity_at_the_joint_limit(engine):
    """Velocity limits are measured, not enforced (fairness.py): a 0.1 rad head-yaw step
    asks for 20 rad/s; every engine's servo then exceeds the 8.27 rad/s limit, bounded only by
    the torque (DART's servo capped itself at the limit until the protocol lifted it)."""
    from dancebench.robots.nao import limits

    engine.reset()
    engine.step(100)
    j = JOINT_NAMES.index("HeadYaw")
    targets = engine.state().q.copy()
    targets[j] += 0.1
    engine.set_targets(targets)
    peak = 0.0
    for _ in range(20):
        engine.step(1)
        peak = max(peak, abs(engine.state().dq[j]))
    assert peak > 1.2 * limits()["HeadYaw"][2], peak


def test_a_tick_reports_the_mean_floor_contact_of_its_steps(engine):
    """A tick's contacts are the mean over its engine steps (fairness.CONTACTS), not the last
    step's: against a twin engine stepped one step at a time through the same interpolated
    targets while NAO sways and squats (so the load moves from step to step), the tick's
    normal force on each foot is the mean of the twin's per-step forces and its centre of
    pressure that of the summed wrench. Dividing by another count, keeping only the last
    step, or weighting the points wrongly fails."""
    from dancebench.backends.base import validated_targets
    from dancebench.backends.replay import _contact_summary

    # two fresh engines (the fixture's, used by other tests, keeps solver caches a reset
    # does not clear)
    with backends.make(engine.name) as first, backends.make(engine.name) as twin:
        stand = {"LKneePitch": 0.5, "RKneePitch": 0.5, "LHipPitch": -0.25, "RHipPitch": -0.25,
                 "LAnklePitch": -0.25, "RAnklePitch": -0.25}  # fmt: skip
        for b in (first, twin):
            b.reset(stand)
            b.step(300)
        start = validated_targets(first.state().q.copy())
        sway = start.copy()
        for side in "LR":  # a quick sideways sway and squat: 10 ms of a fast motion
            sway[JOINT_NAMES.index(f"{side}HipRoll")] += 0.04
            sway[JOINT_NAMES.index(f"{side}AnkleRoll")] -= 0.04
            sway[JOINT_NAMES.index(f"{side}KneePitch")] += 0.05
        n = 10
        sample, _ = first.tick(sway, n, start)
        steps = []
        for i in range(1, n + 1):
            s, _ = twin.tick(start + (sway - start) * (i / n), 1)
            steps.append(s)
    per_step = [np.asarray(s.contact_forces) for s in steps]
    totals = np.array([f.sum() for f in per_step])
    assert totals.std() > 1e-3 * totals.mean()  # the load moves: the last step is not the mean
    assert np.asarray(sample.contact_forces).sum() == pytest.approx(totals.mean(), rel=1e-6)
    moment = sum(np.asarray(s.contact_forces) @ np.asarray(s.contact_points) for s in steps)
    cop = np.asarray(sample.contact_forces) @ np.asarray(sample.contact_points)
    np.testing.assert_allclose(cop / np.asarray(sample.contact_forces).sum(),
                               moment / totals.sum(), atol=1e-9)  # fmt: skip
    # per foot, through the replay's own summary (parts known or assigned from the pose)
    from dancebench.robots.nao.kinematics import link_poses

    def feet(s):
        poses = link_poses(dict(zip(JOINT_NAMES, np.asarray(s.q)[:, None], strict=True)))
        r = quaternion_to_matrix(np.asarray(s.base_quaternion)[None]).reshape(1, 3, 3)
        return _contact_summary([(s.contact_points, s.contact_forces, s.contact_parts)], r,
                                np.asarray(s.base_position)[None], poses)[0][0]  # fmt: skip

    np.testing.assert_allclose(feet(sample), np.mean([feet(s) for s in steps], axis=0),
                               rtol=1e-6, atol=1e-6)  # fmt: skip
