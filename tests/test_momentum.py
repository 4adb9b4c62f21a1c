"""The whole-body ZMP of a commanded motion (dancebench.robots.nao.momentum and the kinematic
balance built on it) against MuJoCo's recursive Newton-Euler inverse dynamics: the wrench the
floor must give a NAO that moves its joints while its left sole stays put."""

import numpy as np
import pytest

from dancebench.retarget.kinematic_balance import trajectory_zmp
from dancebench.robots.nao import JOINT_NAMES, MIMIC, limits
from dancebench.robots.nao.kinematics import frame_positions
from dancebench.robots.nao.momentum import TOTAL_MASS, com_and_angular_momentum, multibody_zmp

mujoco = pytest.importorskip("mujoco", reason="MuJoCo's inverse dynamics is the reference")

HEIGHT = 1.0  # [m] the sole held this far above MuJoCo's floor: no contact in the inverse


def _motion(seed: int, times: np.ndarray) -> dict:
    """Smooth joint motions within the limits: every joint a sum of two sines."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in JOINT_NAMES:
        if name in MIMIC:
            continue
        lo, hi, _, _ = limits()[name]
        mid, amp = 0.5 * (lo + hi), 0.25 * (hi - lo)
        f1, f2 = rng.uniform(0.5, 2.0, 2)
        p1, p2 = rng.uniform(0, 2 * np.pi, 2)
        out[name] = mid + amp * (0.6 * np.sin(2 * np.pi * f1 * times + p1)
                                 + 0.4 * np.sin(2 * np.pi * f2 * times + p2))  # fmt: skip
    for follower, leader in MIMIC.items():
        out[follower] = out[leader].copy()
    return out


def _floor_zmp_from_mujoco(times, angles):
    """ZMP (T, 2) [m] relative to the left sole from the free torso's inverse-dynamics
    wrench, the torso upright and moved so that the left sole stays where it is."""
    from dancebench.backends.mujoco_ import build_spec

    # rigid-body dynamics alone: MuJoCo's discrete integrator (the protocol's) folds the
    # actuators' implicit damping and stiffness into its inverse (M + h D + h^2 K)
    model = build_spec(integrator="implicitfast").compile()
    data = mujoco.MjData(model)
    sole = frame_positions(angles)["LSole"]
    base = -sole + np.array([0.0, 0.0, HEIGHT])  # torso origin, world (sole at (0, 0, 1))
    columns = {n: model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES}
    dofs = {n: model.jnt_dofadr[model.joint(n).id] for n in JOINT_NAMES}
    q = np.stack([angles[n] for n in JOINT_NAMES], axis=1)
    dq = np.gradient(q, times, axis=0)
    ddq = np.gradient(dq, times, axis=0)
    v = np.gradient(base, times, axis=0)
    a = np.gradient(v, times, axis=0)
    out = np.zeros((len(times), 2))
    for k in range(len(times)):
        data.qpos[:] = 0.0
        data.qpos[:3], data.qpos[3] = base[k], 1.0
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        data.qvel[:3], data.qacc[:3] = v[k], a[k]
        for j, n in enumerate(JOINT_NAMES):
            data.qpos[columns[n]] = q[k, j]
            data.qvel[dofs[n]], data.qacc[dofs[n]] = dq[k, j], ddq[k, j]
        mujoco.mj_inverse(model, data)
        force, torque = data.qfrc_inverse[:3], data.qfrc_inverse[3:6]  # at the torso origin
        origin = base[k] - np.array([0.0, 0.0, HEIGHT])  # relative to the sole, sole plane z=0
        # moment about p on the sole's plane: torque + (origin - p) x force, horizontal = 0
        px = origin[0] - (torque[1] + origin[2] * force[0]) / force[2]
        py = origin[1] + (torque[0] - origin[2] * force[1]) / force[2]
        out[k] = px, py
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_whole_body_zmp_is_mujocos(seed):
    times = np.arange(0.0, 1.0, 0.002)
    angles = _motion(seed, times)
    sole = frame_positions(angles)["LSole"]
    ours = trajectory_zmp(times, angles, sole, np.zeros(len(times)))
    reference = _floor_zmp_from_mujoco(times, angles)
    inner = slice(5, -5)  # central differences are one-sided at the ends
    error = np.abs(ours[inner] - reference[inner]).max()
    spread = np.abs(reference[inner] - reference[inner].mean(axis=0)).max()
    assert spread > 0.02  # a motion that moves the ZMP by centimetres
    assert error < 1e-3, error  # [m]


def test_the_cart_table_zmp_is_the_limit_without_momentum_or_vertical_acceleration():
    com = np.array([[0.01, -0.02, 0.25]])
    acceleration = np.array([[0.8, -0.3, 0.0]])
    cart = com[:, :2] - com[:, 2:] / 9.81 * acceleration[:, :2]
    np.testing.assert_allclose(multibody_zmp(com, acceleration, np.zeros((1, 3))), cart)
    # a growing pitch momentum L'_y (about +y) moves the ZMP to -x by L'_y / (m g), a roll
    # momentum L'_x to +y (the floor pushes the opposite way to the spin it must feed)
    rate = np.array([[0.3, 0.5, 0.0]])
    shifted = multibody_zmp(com, acceleration, rate)
    np.testing.assert_allclose(shifted - cart, [[-0.5 / (TOTAL_MASS * 9.81),
                                                 0.3 / (TOTAL_MASS * 9.81)]])  # fmt: skip
    # falling at a_z = -g/2 halves the weight: the inertial offset doubles
    down = multibody_zmp(com, acceleration + [0, 0, -9.81 / 2], np.zeros((1, 3)))
    np.testing.assert_allclose(down - com[:, :2], 2 * (cart - com[:, :2]))


def test_a_rigid_body_motion_has_the_momentum_of_its_spin():
    """The whole robot still in its joints: the angular momentum is zero (the torso frame
    does not turn), the CoM is the same at every sample."""
    times = np.linspace(0.0, 1.0, 11)
    still = {n: np.full(11, 0.1) for n in JOINT_NAMES}
    com, momentum = com_and_angular_momentum(times, still)
    np.testing.assert_allclose(momentum, 0.0, atol=1e-15)
    np.testing.assert_allclose(com, com[0:1].repeat(11, axis=0))


def test_there_is_no_zmp_where_the_floor_would_have_to_pull():
    """By hand, CoM 0.3 m up: accelerating forward at 1 m/s^2 puts the ZMP 0.3 / 9.81 m
    behind it; falling at 1.5 g the floor would have to pull (no ZMP, NaN); falling at
    0.99 g it would carry 1 % of the weight, under a 2 % minimum load (NaN), and a real
    (far) ZMP without one."""
    com = np.array([[0.0, 0.0, 0.3]] * 3)
    acceleration = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, -1.5 * 9.81], [1.0, 0.0, -0.99 * 9.81]])
    rate = np.zeros((3, 3))
    zmp = multibody_zmp(com, acceleration, rate, 9.81, min_load=0.02)
    assert zmp[0] == pytest.approx([-0.3 / 9.81, 0.0])
    assert np.isnan(zmp[1]).all() and np.isnan(zmp[2]).all()
    loose = multibody_zmp(com, acceleration, rate, 9.81)
    assert np.isnan(loose[1]).all()
    assert loose[2] == pytest.approx([-0.3 / (0.01 * 9.81), 0.0])
