"""The mean floor contact of a tick's engine steps (:func:`dancebench.backends.base.mean_contacts`),
against sums worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dancebench.backends.base import CONTACT_MERGE, mean_contacts


def _cop(points, forces):
    return forces @ points / forces.sum()


def test_forces_are_averaged_and_the_centre_of_pressure_is_the_summed_wrench():
    # step 1: 10 N at the heel corner, 0 N at the toe; step 2: 20 N at the toe, 10 N a
    # fraction of a millimetre from the heel corner; all on the left foot (part 0)
    steps = [
        (np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), np.array([10.0, 0.0]), np.array([0, 0])),
        (np.array([[0.1, 0.0, 0.0], [0.0005, 0.0, 0.0]]), np.array([20.0, 10.0]),
         np.array([0, 0])),
    ]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    np.testing.assert_array_equal(parts, [0])  # one point per known part
    assert forces[0] == pytest.approx((10 + 0 + 20 + 10) / 2)
    np.testing.assert_allclose(points[0], [(20 * 0.1 + 10 * 0.0005) / 40, 0, 0])
    # parts unknown: points merge by place only, the heel's two into one
    points, forces, parts = mean_contacts([(p, f, None) for p, f, _ in steps])
    assert parts is None and len(points) == 2
    heel = np.argmin(points[:, 0])
    assert forces[heel] == pytest.approx(10.0)  # (10 N + 10 N) / 2 steps
    assert points[heel, 0] == pytest.approx(0.00025)
    assert forces[1 - heel] == pytest.approx(10.0)  # 20 N in one of the two steps
    np.testing.assert_allclose(_cop(points, forces), [(20 * 0.1 + 10 * 0.0005) / 40, 0, 0])


def test_each_part_keeps_its_own_force_and_unknown_parts_stay_unknown():
    same_place = np.array([[0.03, -0.05, 0.0]])
    steps = [(same_place, np.array([6.0]), np.array([0])),
             (same_place, np.array([4.0]), np.array([1])),
             (same_place, np.array([2.0]), np.array([2]))]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    by_part = np.bincount(parts, weights=forces, minlength=3)
    np.testing.assert_allclose(by_part, [2.0, 4.0 / 3.0, 2.0 / 3.0])
    _, _, unknown = mean_contacts([(same_place, np.array([6.0]), None),
                                   (same_place, np.array([4.0]), np.array([1]))])  # fmt: skip
    assert unknown is None
    # a step without contacts (MuJoCo: no parts to tell) leaves the others' parts known
    nothing = (np.zeros((0, 3)), np.zeros(0), None)
    _, forces, parts = mean_contacts([(same_place, np.array([6.0]), np.array([1])), nothing])
    np.testing.assert_array_equal(parts, [1])
    assert forces[0] == pytest.approx(3.0)  # 6 N in one of the two steps


def test_points_further_apart_than_the_merge_cell_stay_apart_and_unloaded_ones_keep_their_place():
    a, b = np.array([0.001, 0.001, 0.0]), np.array([3 * CONTACT_MERGE, 0.0, 0.0])
    moved = a + [0.002, 0.0, 0.0]  # the unloaded corner a little further on the next step
    steps = [(np.stack([a, b]), np.array([0.0, 3.0]), None),
             (np.stack([moved, b]), np.array([0.0, 1.0]), None)]  # fmt: skip
    points, forces, parts = mean_contacts(steps)
    assert parts is None and len(points) == 2
    unloaded = np.argmin(forces)
    assert forces[unloaded] == 0.0
    # no 0/0: the plain mean of its positions
    np.testing.assert_allclose(points[unloaded], (a + moved) / 2)
    assert forces.sum() == pytest.approx(2.0)
    empty = mean_contacts([(np.zeros((0, 3)), np.zeros(0), None)] * 3)
    assert empty[0].shape == (0, 3) and empty[1].shape == (0,)


def sway_and_lift(seconds: float):
    """Sample times (T,) [s] at 100 Hz and validated servo targets (T, 26) [rad]: NAO sways
    side to side, squats, and unloads and lifts one foot."""
    from dancebench.backends.base import validated_targets
    from dancebench.robots.nao import JOINT_NAMES

    times = np.arange(0.0, seconds, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        q[:, JOINT_NAMES.index(f"{side}HipRoll")] = 0.12 * np.sin(2 * np.pi * times)
        q[:, JOINT_NAMES.index(f"{side}AnkleRoll")] = -0.12 * np.sin(2 * np.pi * times)
        q[:, JOINT_NAMES.index(f"{side}KneePitch")] = 0.6 + 0.3 * sign * np.sin(np.pi * times)
        q[:, JOINT_NAMES.index(f"{side}HipPitch")] = -0.3
        q[:, JOINT_NAMES.index(f"{side}AnklePitch")] = -0.3
    return times, validated_targets(q)


def test_mujoco_rollout_ticks_are_the_step_loops():
    """MuJoCo steps a replay tick in one rollout call and reads the floor from contact
    sensors: against a twin on the step loop (each step's d.contact and efc_force, merged by
    mean_contacts) through a swing and a squat, the state is the same bit for bit and the
    tick's contacts the same to round-off; parts on the floor without force keep their place
    as mean_contacts gives it."""
    from engines import require

    require("mujoco")
    from dancebench import backends
    from dancebench.robots.nao import JOINT_NAMES

    times, q = sway_and_lift(1.0)
    with backends.make("mujoco") as rolled, backends.make("mujoco") as stepped:
        assert rolled._roll_ticks
        stepped._roll_ticks = False  # the step loop, as a subclass changing _step gets
        for engine in (rolled, stepped):
            engine.reset(dict(zip(JOINT_NAMES, q[0], strict=True)))
        for k in range(1, len(q)):
            a, _ = rolled.tick(q[k], 10, q[k - 1])
            b, _ = stepped.tick(q[k], 10, q[k - 1])
            np.testing.assert_array_equal(rolled._data.qpos, stepped._data.qpos)
            np.testing.assert_array_equal(rolled._data.qvel, stepped._data.qvel)
            assert rolled.time == stepped.time
            np.testing.assert_array_equal(a.contact_parts, b.contact_parts)
            np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=1e-12)
            np.testing.assert_allclose(a.contact_points, b.contact_points, rtol=1e-12,
                                       atol=1e-15)  # fmt: skip
        # a MuJoCo warning (here its reset of a state with absurd speeds) stops a rollout:
        # the tick is then stepped again through the loop, with the loop's outcome
        for engine in (rolled, stepped):
            engine._data.qvel[6:] = 1e12
        a, _ = rolled.tick(q[-1], 10, q[-2])
        b, _ = stepped.tick(q[-1], 10, q[-2])
        assert rolled._data.warning.number.any()
        np.testing.assert_array_equal(rolled._data.qpos, stepped._data.qpos)
        np.testing.assert_array_equal(a.q, b.q)
        # the general path (a part touching without force), against mean_contacts itself
        slots = np.zeros((2, len(rolled._slot_part), 7))
        left = np.flatnonzero(rolled._slot_part == 0)[:2]
        slots[:, left, 0] = 2.0  # the left foot: two contacts in both steps, no force
        slots[:, left, 4:] = [[0.01, 0.02, 0.0], [0.03, 0.04, 0.0]]
        slots = slots.reshape(1, -1, 7)
        sums, negative = rolled._contact_sums(slots, 2)
        points, forces, parts = rolled._tick_contacts(sums[0], negative[0], slots[0], 2)
        np.testing.assert_array_equal(parts, [0])
        np.testing.assert_array_equal(forces, [0.0])
        np.testing.assert_allclose(points, [[0.02, 0.03, 0.0]])


def test_mujoco_replays_blocks_of_ticks_as_tick_by_tick():
    """The replay gives MuJoCo its ticks together (Backend.ticks), which it rolls out 20 at
    a time: the recording is the tick-by-tick one, number for number, up to the fall stop,
    with a progress callback that acts on the engine (a kick) where it is called."""
    from engines import require

    require("mujoco")
    from dancebench import backends
    from dancebench.backends.replay import play
    from dancebench.robots.nao import JOINT_NAMES

    times = np.arange(0.0, 2.0, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    q[:, JOINT_NAMES.index("LHipPitch")] = -1.2 * times  # a forward bend that topples NAO
    q[:, JOINT_NAMES.index("RHipPitch")] = -1.2 * times
    def kick(engine):
        def progress(done, total):
            if done == 30:  # 0.3 s into the dance: a shake of the head
                engine.set_joint_velocities({"HeadYaw": 5.0})
        return progress

    with backends.make("mujoco") as rolled, backends.make("mujoco") as stepped:
        stepped._roll_ticks = False
        a, b = (play(engine, times, q, "dynamic", progress=kick(engine))
                for engine in (rolled, stepped))  # fmt: skip
    assert a.error is None and b.error is None
    assert a.stopped_after_fall_s == b.stopped_after_fall_s
    for name in ("q", "dq", "base_position", "base_rotation", "com", "foot_force",
                 "other_force", "cop"):  # fmt: skip
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12,
                                   atol=1e-12, err_msg=name)  # fmt: skip
    np.testing.assert_array_equal(a.q, b.q)  # the steps themselves: bit for bit


def test_dart_inlined_tick_is_the_generic_step_loop():
    """DART's tick inlines the generic loop (Backend._tick_steps: set targets, one guarded
    step, the step's contacts, mean_contacts of the steps): against a twin on that loop
    through a sway and a squat, the state is the same bit for bit and the tick's contacts
    the same to round-off."""
    from engines import require

    require("dart")
    from dancebench import backends
    from dancebench.backends.base import Backend
    from dancebench.robots.nao import JOINT_NAMES

    times, q = sway_and_lift(0.6)
    with backends.make("dart") as inlined, backends.make("dart") as generic:
        generic._tick_steps = Backend._tick_steps.__get__(generic)
        generic._mean_step_contacts = lambda steps: mean_contacts(
            [generic._contact_arrays(step) for step in steps]
        )
        for engine in (inlined, generic):
            engine.reset(dict(zip(JOINT_NAMES, q[0], strict=True)))
        for k in range(1, len(q)):
            start = None if k % 7 == 0 else q[k - 1]  # and a tick held at its targets
            a, _ = inlined.tick(q[k], 10, start)
            b, _ = generic.tick(q[k], 10, start)
            np.testing.assert_array_equal(inlined._robot.getPositions(),
                                          generic._robot.getPositions())  # fmt: skip
            np.testing.assert_array_equal(inlined._robot.getVelocities(),
                                          generic._robot.getVelocities())  # fmt: skip
            np.testing.assert_array_equal(inlined._targets, generic._targets)
            assert inlined.time == generic.time
            assert a.contact_parts is None and b.contact_parts is None
            np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=1e-12)
            np.testing.assert_allclose(a.contact_points, b.contact_points, rtol=1e-12,
                                       atol=1e-15)  # fmt: skip
