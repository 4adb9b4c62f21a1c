"""`dancebench backends` and `dancebench export-robot`."""

from __future__ import annotations

import subprocess
import sys

import pytest

from dancebench import backends
from dancebench.robots import nao


def run(*args):
    return subprocess.run([sys.executable, "-m", "dancebench", *args], capture_output=True,
                          text=True)


def test_backends_lists_every_engine_with_its_version():
    result = run("backends")
    assert result.returncode == 0, result.stderr
    for name, reason in backends.available().items():
        line = next(line for line in result.stdout.splitlines() if line.startswith(name))
        if reason is None:
            assert line.endswith("available")
            assert backends.backend_class(name).engine_version() in line
        else:
            assert "unavailable" in line


def test_exported_urdf_loads_in_pybullet(tmp_path):
    pybullet = pytest.importorskip("pybullet")
    out = tmp_path / "nao.urdf"
    assert run("export-robot", "--format", "urdf", "--out", str(out)).returncode == 0
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(str(out), physicsClientId=client)
        names = {
            pybullet.getJointInfo(robot, i, physicsClientId=client)[1].decode()
            for i in range(pybullet.getNumJoints(robot, physicsClientId=client))
        }
        assert set(nao.JOINT_NAMES) <= names
        assert {"LSole_fixed", "RSole_fixed"} <= names
        links = [-1, *range(pybullet.getNumJoints(robot, physicsClientId=client))]
        mass = sum(pybullet.getDynamicsInfo(robot, i, physicsClientId=client)[0] for i in links)
        assert mass == pytest.approx(nao.total_mass(), abs=1e-3)  # the sole links weigh ~0
    finally:
        pybullet.disconnect(client)


def test_exported_mjcf_loads_in_mujoco(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    out = tmp_path / "nao.xml"
    assert run("export-robot", "--format", "mjcf", "--out", str(out)).returncode == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert {model.joint(i).name for i in range(model.njnt)} >= set(nao.JOINT_NAMES)
    assert model.body_mass.sum() == pytest.approx(nao.total_mass(), abs=1e-9)


def test_export_refuses_an_unknown_format(tmp_path):
    result = run("export-robot", "--format", "sdf", "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert not (tmp_path / "x").exists()
