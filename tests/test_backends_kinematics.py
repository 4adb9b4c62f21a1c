"""Every available engine loads the same NAO: same frames, same mass, same self-collisions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dancebench import backends
from dancebench.robots import nao
from dancebench.robots.nao.kinematics import frame_positions

AVAILABLE = [name for name, reason in backends.available().items() if reason is None]
N_CONFIGURATIONS = 200

# Left arm hanging down with the elbow fully bent: the hand ends inside the chest.
HAND_IN_TORSO = {"LShoulderPitch": np.pi / 2, "LElbowRoll": -1.54462}
BENT_KNEE_STAND = {
    **{f"{s}HipPitch": -0.6 for s in "LR"},
    **{f"{s}KneePitch": 1.2 for s in "LR"},
    **{f"{s}AnklePitch": -0.6 for s in "LR"},
}


@pytest.fixture(scope="module", params=AVAILABLE)
def backend(request):
    instance = backends.make(request.param)
    yield instance
    instance.close()


@pytest.fixture(scope="module")
def configurations():
    return nao.sample_configurations(N_CONFIGURATIONS, seed=7)


@pytest.fixture(scope="module")
def engine_frames(configurations):
    """``{backend: {frame: (N, 3)}}`` read back from every available engine."""
    out = {}
    for name in AVAILABLE:
        with backends.make(name) as engine:
            rows = []
            for k in range(N_CONFIGURATIONS):
                engine.set_joint_positions({j: v[k] for j, v in configurations.items()})
                rows.append(engine.frame_positions())
            out[name] = {f: np.array([r[f] for r in rows]) for f in nao.FRAME_NAMES}
    return out


def test_three_engines_are_installed_for_ci():
    # CI installs dancebench[all]; without this, the rest would silently test fewer engines.
    assert AVAILABLE == list(backends.NAMES), backends.available()


def test_engine_frames_match_our_kinematics(engine_frames, configurations):
    ours = frame_positions(configurations)
    for name, frames in engine_frames.items():
        worst = max(np.abs(frames[f] - ours[f]).max() for f in nao.FRAME_NAMES)
        assert worst < 1e-5, f"{name}: worst frame difference {worst * 1e3:.5f} mm"


def test_engines_agree_with_each_other(engine_frames):
    for a, b in itertools.combinations(engine_frames, 2):
        worst = max(
            np.abs(engine_frames[a][f] - engine_frames[b][f]).max() for f in nao.FRAME_NAMES
        )
        assert worst < 1e-5, f"{a} vs {b}: {worst * 1e3:.5f} mm"


def test_frames_are_in_the_torso_frame(backend):
    backend.set_joint_positions({})
    frames = backend.frame_positions()
    np.testing.assert_allclose(frames["LShoulderPitch"], [0.0, 0.098, 0.1], atol=1e-7)
    np.testing.assert_allclose(frames["RSole"], [0.0, -0.05, -0.33301], atol=1e-7)
    assert set(frames) == set(nao.FRAME_NAMES)


def test_total_mass(backend):
    assert abs(backend.total_mass() - nao.total_mass()) < 1e-3


@pytest.mark.parametrize("pose", [{}, BENT_KNEE_STAND], ids=["zero", "bent-knee"])
def test_standing_poses_have_no_self_contact(backend, pose):
    backend.set_joint_positions({j: 0.0 for j in nao.JOINT_NAMES} | pose)
    assert backend.self_collisions() == []


def test_hand_inside_torso_is_a_self_collision(backend):
    backend.set_joint_positions({j: 0.0 for j in nao.JOINT_NAMES} | HAND_IN_TORSO)
    hits = backend.self_collisions()
    pairs = {(a, b) for a, b, _ in hits}
    assert ("l_wrist", "torso") in pairs, hits
    depth = dict(((a, b), d) for a, b, d in hits)[("l_wrist", "torso")]
    assert 0.01 < depth < 0.1  # [m]


def test_self_collision_depths_agree_across_engines():
    depths = {}
    for name in AVAILABLE:
        with backends.make(name) as engine:
            engine.set_joint_positions(HAND_IN_TORSO)
            depths[name] = {(a, b): d for a, b, d in engine.self_collisions()}
    reference = depths[AVAILABLE[0]]
    for name, found in depths.items():
        assert found.keys() == reference.keys(), (name, found, reference)
        for pair, depth in found.items():
            assert abs(depth - reference[pair]) < 1e-4, (name, pair, depth, reference[pair])


def test_hip_yaw_pitch_is_one_motor_in_every_engine(backend):
    backend.set_joint_positions({"LHipYawPitch": -0.4})
    assert backend.joint_positions()["RHipYawPitch"] == pytest.approx(-0.4)


def test_bad_joint_names_and_values_are_refused(backend):
    from dancebench.common.errors import RobotModelError

    with pytest.raises(RobotModelError, match="unknown NAO joint"):
        backend.set_joint_positions({"LElbow": 0.1})
    with pytest.raises(RobotModelError, match="finite"):
        backend.set_joint_positions({"LElbowRoll": float("nan")})


def test_close_twice_is_harmless():
    for name in AVAILABLE:
        engine = backends.make(name)
        engine.close()
        engine.close()
        with pytest.raises(RuntimeError, match="closed"):
            engine.frame_positions()
