"""Dynamic replay through dancebench's harness against a bare loop of the same engine.

The bare loop steps the same model with the same servo targets at the same steps (the
fairness protocol's: each sample's targets interpolated linearly from the previous sample's
at every engine step), using the engine's own API and nothing else; the harness adds target
validation, divergence checks and state recording (the floor contacts read at every step and
averaged over each sample: fairness.CONTACTS). Target: the harness keeps at least 90 % of
the bare loop's steps/s.

MuJoCo's bare loop steps the model without the harness's floor contact sensors (their
~1.3 us a step counts against the harness); the harness steps MuJoCo's ticks in rollout
calls, so its C floor (~20.8 us a step with the sensors) is under the bare Python loop's
(~21.5 us: mj_step ~19.5 us and ~2 us of Python a step).

Measured in one run on the 2-core machine, otherwise idle (load average 1.0; 2026-12-25, after
DART's tick was inlined and the contact merge made one reduceat): harness/bare PyBullet 0.970,
MuJoCo 0.944, DART 0.824 (under load 2-4: 0.941, 0.922, 0.764; the run after issue 27's first
round: 0.909, 0.963, 0.814). DART's ratio is noise-bound on a loaded machine: 0.76-0.94 over 7
runs after the change, 0.82-0.87 over 3 before it, alternated; in thread CPU time (best of 7)
the harness takes 320-329 us a step against 330-334 before, the bare loop 250-283. What the
harness adds to DART's step, per step (best of 6, in the loop): reading the step's contacts ~9
us (getLastCollisionResult + getContacts, binding copies), their points and forces ~10-13 us
(each an Eigen vector crossing the bindings, ~0.5 us, ~7 contacts), the merge by place ~6-9 us
(60-95 us a tick), the pose ~4 us, and world.step itself ~3 % slower between that Python work
than in the bare loop. dartpy has no per-body contact wrench and no bulk contact readout, so
the contacts' binding cost stays: DART stays under 0.9 (0.82 in a quiet run).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from bench.swing import swing
from dancebench import backends
from dancebench.backends.replay import play
from dancebench.robots.nao import JOINT_NAMES

AVAILABLE = [n for n, reason in backends.available().items() if reason is None]
TIMES, Q = swing(3.0)
ROUNDS = 7  # alternating bare/harness runs; the best of each is compared


def _bare_loop(backend) -> tuple[int, float]:
    """Steps taken and wall seconds of the engine's own loop for TIMES/Q."""
    substeps = int(round((TIMES[1] - TIMES[0]) / backend.timestep))
    backend.reset(dict(zip(JOINT_NAMES, Q[0], strict=True)))
    name = backend.name
    # the targets of every step (sample k's reached linearly from sample k-1's), worked out
    # before the clock starts: the bare loop is the engine's floor
    fractions = np.arange(1, substeps + 1)[:, None] / substeps
    previous = np.concatenate([Q[:1], Q[:-1]])
    # (sample 0 is where the harness starts: no steps before it)
    steps = [previous[k] + fractions * (Q[k] - previous[k]) for k in range(1, len(Q))]
    start = time.perf_counter()
    if name == "mujoco":
        import mujoco

        from dancebench.backends.mujoco_ import build_spec

        # the model without the harness's floor contact sensors (their cost is the
        # harness's), from the backend's state after the reset
        m = build_spec(backend.timestep, **backend.options).compile()
        d = mujoco.MjData(m)
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(m, full))
        mujoco.mj_getState(backend._model, backend._data, state, full)
        mujoco.mj_setState(m, d, state, full)
        d.ctrl[:] = backend._data.ctrl
        d.qacc_warmstart[:] = backend._data.qacc_warmstart
        mujoco.mj_forward(m, d)
        ctrl, target = backend._ctrl_index, backend._target_index
        start = time.perf_counter()
        for rows in steps:
            for row in rows:
                d.ctrl[ctrl] = row[target]
                mujoco.mj_step(m, d)
    elif name == "pybullet":
        import pybullet

        client, robot, indices = backend._client, backend._robot, backend._indices
        gains, vgains, efforts = backend._position_gains, backend._velocity_gains, backend._efforts
        for rows in steps:
            for row in rows:
                pybullet.setJointMotorControlArray(
                    robot,
                    indices,
                    pybullet.POSITION_CONTROL,
                    targetPositions=row.tolist(),
                    positionGains=gains,
                    velocityGains=vgains,
                    forces=efforts,
                    physicsClientId=client,
                )
                pybullet.stepSimulation(physicsClientId=client)
    elif name == "dart":
        from dancebench.backends.fairness import SERVO_TIME_CONSTANT

        robot, world = backend._robot, backend._world
        index, target = backend._servo_index, backend._servo_target
        commands = np.zeros(robot.getNumDofs())
        for rows in steps:
            for row in rows:  # DART's servo takes a velocity command every step
                commands[index] = (row[target] - robot.getPositions()[index]) / SERVO_TIME_CONSTANT
                robot.setCommands(commands)
                world.step()
    else:  # a new engine needs its bare loop here
        pytest.fail(f"no bare loop for {name}")
    return substeps * (len(Q) - 1), time.perf_counter() - start


@pytest.mark.parametrize("name", AVAILABLE)
def test_harness_keeps_90_percent_of_bare_engine_speed(benchmark, name):
    with backends.make(name) as backend:
        # Alternate bare and harness runs and keep each one's best, so that load from other
        # processes on the machine hits both alike.
        bare, harness = [], []
        for _ in range(ROUNDS):
            steps, seconds = _bare_loop(backend)
            bare.append(steps / seconds)
            recording = play(backend, TIMES, Q, "dynamic", settle_s=0.0)
            assert recording.error is None, recording.error
            harness.append(recording.n_steps / recording.loop_seconds)
        benchmark.pedantic(
            play,
            args=(backend, TIMES, Q, "dynamic"),
            kwargs={"settle_s": 0.0},
            rounds=1,
            iterations=1,
        )
    ratio = max(harness) / max(bare)
    benchmark.extra_info.update(
        bare_steps_per_s=max(bare), harness_steps_per_s=max(harness), ratio=ratio
    )
    print(
        f"\n{name}: bare {max(bare):,.0f} steps/s, harness {max(harness):,.0f} steps/s, "
        f"ratio {ratio:.3f}"
    )
    assert ratio >= 0.90, f"{name}: harness at {ratio:.1%} of the bare engine's speed"
