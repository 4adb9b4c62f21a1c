"""Every robot of the registry, in every engine, from its one description: the same frames,
mass, self-collisions and stance as our numpy kinematics; ``dancebench robots``; and NAO's
generic tables equal to its own modules."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from dancebench import backends
from dancebench.humanoid.clearance import pair_distances
from dancebench.robots import kinematics
from dancebench.robots.labels import robot_points
from dancebench.robots.pairs import collision_pairs
from dancebench.robots.registry import ROBOT_NAMES, robot

AVAILABLE = [name for name, reason in backends.available().items() if reason is None]
OTHERS = [name for name in ROBOT_NAMES if name != "nao"]


def _dancebench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dancebench", *args], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def test_robots_lists_every_robot_as_json_lines():
    done = _dancebench("robots", "--json")
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["name"] for r in rows] == list(ROBOT_NAMES)
    for row in rows:
        assert set(row) == {"name", "dof", "height_m", "mass_kg", "licence", "source"}
    by_name = {r["name"]: r for r in rows}
    # NAO: 25 motors (26 joints, the hip yaw-pitch one motor); Aldebaran's H25 V5 datasheet:
    # 574 mm tall, 5.305 kg in the vendor URDF
    assert by_name["nao"]["dof"] == 25
    assert abs(by_name["nao"]["height_m"] - 0.574) < 0.01
    assert abs(by_name["nao"]["mass_kg"] - 5.3054) < 1e-4
    assert by_name["op3"]["dof"] == 20 and by_name["g1"]["dof"] == 29
    # G1: Unitree's 1320 mm standing (our neutral pose bends the knees 0.4 rad)
    assert 1.25 < by_name["g1"]["height_m"] < 1.33
    assert by_name["op3"]["licence"] == "Apache-2.0" and by_name["g1"]["licence"] == "BSD-3-Clause"
    assert all("==" in r["source"] for r in rows)


def test_an_unknown_robot_is_a_one_line_error_naming_the_choices(tmp_path):
    done = _dancebench("export-robot", "--robot", "asimo", "--format", "urdf",
                       "--out", str(tmp_path / "x.urdf"))  # fmt: skip
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1
    assert "--robot" in done.stderr and "asimo" in done.stderr and "g1" in done.stderr
    assert not (tmp_path / "x.urdf").exists()


def test_nao_s_generic_labels_and_distances_are_its_own():
    """The generic tables on NAO's model give NAO's own modules' numbers exactly."""
    from dancebench.refine.collision_repair import pair_distances as nao_distances
    from dancebench.robots import nao
    from dancebench.robots.nao.labels import robot_points as nao_points

    model = robot("nao")
    q = nao.sample_configurations(60, seed=5)
    ours, theirs = robot_points(model, q), nao_points(q)
    assert all(np.array_equal(ours[k], theirs[k]) for k in theirs)
    assert np.array_equal(pair_distances(model, q), nao_distances(q))


@pytest.fixture(scope="module", params=OTHERS)
def model(request):
    return robot(request.param)


def test_every_engine_loads_the_robot_with_our_frames_and_mass(model):
    q = kinematics.sample_configurations(model, 40, seed=3)
    ours = kinematics.frame_positions(model, q)
    for name in AVAILABLE:
        with backends.make(name, robot=model) as engine:
            assert engine.joint_names == model.joint_names
            assert abs(engine.total_mass() - model.total_mass) < 1e-9 * model.total_mass
            worst = 0.0
            for k in range(40):
                engine.set_joint_positions({j: v[k] for j, v in q.items()})
                frames = engine.frame_positions()
                assert set(frames) == set(model.frame_names)
                worst = max(worst, max(float(np.abs(frames[f] - ours[f][k]).max())
                                       for f in model.frame_names))  # fmt: skip
            assert worst < 1e-6, (model.name, name, worst)


def test_every_engine_finds_our_self_collisions(model):
    """Which pairs overlap, on random poses: each engine's detector and our exact numpy
    distances agree (up to pairs within 1 mm of touching)."""
    q = kinematics.sample_configurations(model, 60, seed=11)
    ours = pair_distances(model, q)
    pairs = collision_pairs(model)
    overlaps = 0
    for name in AVAILABLE:
        with backends.make(name, robot=model) as engine:
            for k in range(60):
                expected = {pairs[i] for i in np.flatnonzero(ours[k] < 0)}
                overlaps += len(expected)
                engine.set_joint_positions({j: v[k] for j, v in q.items()})
                found = {(a, b) for a, b, _ in engine.self_collisions()}
                for pair in found ^ expected:
                    assert abs(ours[k, pairs.index(pair)]) < 1e-3, (model.name, name, k, pair)
    assert overlaps > 20  # random poses do overlap, or this would test nothing


def test_every_engine_stands_the_robot_in_its_neutral_pose(model):
    """2 s on the floor under gravity in the neutral pose: upright, the feet carrying the
    robot's weight (the servos hold it: kv of ``servo_damping`` in MuJoCo)."""
    weight = model.total_mass * 9.81
    for name in AVAILABLE:
        with backends.make(name, robot=model) as engine:
            engine.reset(model.neutral)
            start = engine.state()
            engine.step(2000)
            end = engine.state()
            assert end.base_rotation[2, 2] > np.cos(0.01), (model.name, name)
            assert abs(end.base_position[2] - start.base_position[2]) < 0.002, (model.name, name)
            assert abs(end.contact_forces.sum() - weight) < 0.02 * weight, (model.name, name)
            reached = np.array([end.q[model.joint_names.index(j)] for j in model.neutral])
            assert np.abs(reached - np.array(list(model.neutral.values()))).max() < 0.01


def test_the_neutral_pose_has_no_self_collision_in_any_engine(model):
    assert (pair_distances(model, model.neutral) > 0.005).all()
    for name in AVAILABLE:
        with backends.make(name, robot=model) as engine:
            engine.set_joint_positions(model.neutral)
            assert engine.self_collisions() == [], (model.name, name)


def test_video_refuses_a_robot_the_run_was_not_danced_by(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"inputs": {"robot": "op3"}}))
    np.savez(run / "series.npz", times=np.zeros(1))
    done = _dancebench("video", str(run), "--robot", "nao")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "danced by op3" in done.stderr
    assert not (run / "dance.mp4").exists()


@pytest.mark.parametrize("name", [n for n in ("pybullet", "dart") if n in AVAILABLE])
def test_g1_s_centre_of_pressure_follows_the_commanded_zmp_of_a_fast_sway(name):
    """G1 swings its arms at 8 Hz, standing: the commanded whole-body ZMP (the kinematics'
    multibody ZMP, :func:`commanded_zmp`) swings 27 mm (std) fore and aft, inside the soles.
    The constraint servos of PyBullet and DART track it, so the floor's centre of pressure
    is that ZMP. With PyBullet's 50 sequential-impulse iterations (NAO's setting) the chain
    of 33 kg is not converged and rocks the robot toe to heel: CoP std 76 mm, 100 mm rms
    off the ZMP; G1's ``pybullet_solver`` (Dantzig) follows it within 16 mm."""
    from dancebench.backends.replay import play
    from dancebench.retarget.kinematic_balance import commanded_zmp, floor_contact

    model = robot("g1")
    names = model.joint_names
    times = np.arange(0.0, 2.0, 0.01)
    swing = np.array([0.014 if ("shoulder_pitch" in n) else -0.014 if "elbow" in n else 0.0
                      for n in names])  # fmt: skip
    q = np.array([model.neutral.get(n, 0.0) for n in names]) + swing * (
        0.5 - 0.5 * np.cos(2 * np.pi * 8.0 * times))[:, None]  # fmt: skip
    angles = dict(zip(names, q.T, strict=True))
    corners, floor, on_floor = floor_contact(angles, model)
    zmp = commanded_zmp(times, angles, floor, on_floor, model)[50:, 0]  # after 0.5 s
    with backends.make(name, robot=model) as engine:
        cop = play(engine, times, q, mode="dynamic").cop[50:, 0]
    zmp, cop = zmp - zmp.mean(), cop - cop.mean()
    assert 0.02 < zmp.std() and np.isfinite(cop).all()
    assert abs(cop.std() / zmp.std() - 1.0) < 0.2, (cop.std(), zmp.std())
    assert np.sqrt(np.mean((cop - zmp) ** 2)) < 0.7 * zmp.std()


def test_pybullet_s_solver_switch_prints_nothing():
    """PyBullet announces a constraint solver switch on the C stdout: G1's backend must not
    put it into a command's output (``--json`` and pipes)."""
    pytest.importorskip("pybullet")
    code = ("from dancebench import backends; from dancebench.robots.registry import robot; "
            "b = backends.make('pybullet', robot=robot('g1')); b.close(); print('end')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout == "end\n"


def test_another_robot_s_table_1_words_keep_the_analytic_retargeting_nao_s():
    """The report renames NAO to the robot everywhere but where NAO is meant: Table 1's
    paragraph says the analytic columns are the paper's retargeting, which the robot lacks."""
    from dancebench.report.document import Paragraph
    from dancebench.report.robot_words import keypose_text, renamed

    closer, farther = {"danced": {"total": 1.0}, "neutral": {"total": 2.0}}, \
        {"danced": {"total": 3.0}, "neutral": {"total": 2.0}}  # fmt: skip
    # counted from Table 1's rows: a stepping dance's refinement record has no count
    metrics = {"inputs": {"robot": "g1"}, "refinement": {"method": "stepping"},
               "keyposes": [closer] * 7 + [farther]}  # fmt: skip
    (block,) = renamed([Paragraph(keypose_text(metrics))], "Unitree G1")
    assert "which this robot does not have" in block.text
    assert "Unitree G1's analytic" not in block.text and "Unitree G1 has" not in block.text
    assert "closer than the neutral pose on 7 of 8" in block.text
