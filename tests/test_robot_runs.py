"""Whole runs of OP3 and G1 in every engine (slow set): the results folder of another robot,
the issue's targets in every engine, and a sweep over robots."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
from standing_balance import largest_turning, least_foot_share

from dancebench import schemas
from dancebench.humanoid import solve as solving
from dancebench.robots.registry import robot

pytestmark = pytest.mark.slow


def _run(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "dancebench", *args], capture_output=True,
                          text=True, timeout=timeout)  # fmt: skip


@pytest.fixture(scope="module")
def op3_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("op3") / "run"
    done = _run("run", "--robot", "op3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def test_an_op3_run_is_a_complete_results_folder_of_op3(op3_run):
    metrics = json.loads((op3_run / "metrics.json").read_text())
    schemas.validate(metrics, "metrics")
    assert metrics["inputs"]["robot"] == "op3"
    assert metrics["refinement"]["method"] == "stepping"  # OP3 steps (dancebench.stepping)
    model = robot("op3")
    header = next(csv.reader((op3_run / "trajectory.csv").open()))
    assert header == ["time_s", *model.joint_names]
    assert not (op3_run / "naoqi.json").exists()  # a real NAO's file, not OP3's
    report = (op3_run / "report.md").read_text()
    assert "Robotis OP3" in report and "Can Robotis OP3 dance it?" in report
    assert "eqs. 6-15" in report  # the report says the analytic retargeting is NAO's
    assert "OP3's analytic" not in report and "(non-adapted)" not in report  # NAO's columns
    for name, block in metrics["backends"].items():
        assert block["status"] == "ok", (name, block["reason"])
        assert block["dynamic"]["frames"] == block["dynamic"]["frames_measured"]


def _upright_clean(metrics: dict) -> None:
    """Every backend's dynamic run: no fall, no self-collision frame, no commanded limit
    frame (the issue's targets but the CoP margin)."""
    for name, block in metrics["backends"].items():
        dynamic = block["dynamic"]
        assert not dynamic["balance"]["fell"], name
        assert dynamic["self_collisions"]["frames"] == 0, name
        assert dynamic["limits_commanded"]["position_frames"] == 0, name
        assert dynamic["limits_commanded"]["velocity_frames"] == 0, name


def test_op3_dances_the_salsa_within_every_target_in_every_engine(op3_run):
    metrics = json.loads((op3_run / "metrics.json").read_text())
    _upright_clean(metrics)
    for name, block in metrics["backends"].items():
        assert block["dynamic"]["balance"]["cop_margin_min_mm"] >= 5.0, name
        assert block["kinematic"]["self_collisions"]["frames"] == 0, name
    rows = metrics["keyposes"]
    assert all(r["danced"]["total"] < r["neutral"]["total"] for r in rows)


def test_op3_steps_the_salsa_at_the_beat_in_every_engine(op3_run):
    """The stepping dance in three engines: every planned touchdown found at the sole's
    contact, on time and in place; the soles do not slip or turn on the floor."""
    metrics = json.loads((op3_run / "metrics.json").read_text())
    planned = metrics["trajectory"]["steps"]["list"]
    assert len(planned) > 20  # the salsa lead steps on most of its beats
    assert metrics["refinement"]["feasible"] is True
    for name, block in metrics["backends"].items():
        steps, balance = block["dynamic"]["steps"], block["dynamic"]["balance"]
        assert steps["touchdowns"] == len(planned), name
        assert steps["timing_error_ms_max"] <= 40.0, name
        assert steps["placement_error_mm_max"] <= 3.0, name
        assert max(balance["foot_slip_max_mm"].values()) <= 3.0, name
        assert abs(balance["yaw_drift_deg"]) <= 3.0, name


@pytest.mark.parametrize("clip", ["cmu_05_03_modern_dance_cc",
                                  "cmu_05_02_modern_dance_pirouette_cc"])  # fmt: skip
def test_g1_dances_a_modern_dance_within_every_target_in_every_engine(clip, tmp_path):
    """G1 on the modern dances (95 bpm; the pirouette): upright, collision- and limit-free,
    the CoP at least 5 mm inside in every engine, every key-pose closer than its neutral pose.
    What the solve claims of the transitions holds on the 100 Hz trajectory, computed by
    other code (the kinematic balance; the momentum module): its ZMP margin, each foot's
    share of the weight (it binds on both) and the vertical moment the feet must hold."""
    import numpy as np

    out = tmp_path / "g1"
    done = _run("run", "--robot", "g1", "--mocap", clip, "--mode", "dynamic", "--out", str(out))
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    schemas.validate(metrics, "metrics")
    _upright_clean(metrics)
    assert set(metrics["backends"]) == {"pybullet", "mujoco", "dart"}
    for name, block in metrics["backends"].items():
        assert block["dynamic"]["balance"]["cop_margin_min_mm"] >= 5.0, name
    assert all(r["danced"]["total"] < r["neutral"]["total"] for r in metrics["keyposes"])
    refinement = metrics["refinement"]
    assert metrics["kinematic_balance"]["zmp_outside_fraction"] == 0.0
    assert (metrics["kinematic_balance"]["zmp_margin_min_mm"]
            > refinement["zmp_margin_min_mm"] - 2.5)  # fmt: skip
    model = robot("g1")
    rows = list(csv.reader((out / "trajectory.csv").open()))
    data = np.array(rows[1:], dtype=float)
    times, angles = data[:, 0], dict(zip(rows[0][1:], data[:, 1:].T, strict=True))
    share = least_foot_share(times, angles, model)
    assert share > solving.FOOT_SHARE - 0.03, share
    assert abs(share - refinement["foot_share_min"]) < 0.03
    assert refinement["foot_share_min"] < solving.FOOT_SHARE + 0.01  # it binds on both
    # the solve's turning is its transitions' at their shortest spacing: the trajectory asks
    # no more, and about as much (0.7-0.95 of it on the clips and variants)
    turning = largest_turning(times, angles, model)
    assert turning <= 1.05 * refinement["turning_limit_Nm"], turning
    assert 0.7 * refinement["turning_max_Nm"] < turning < 1.05 * refinement["turning_max_Nm"]


def test_a_sweep_over_robots_compares_them_side_by_side(tmp_path):
    out = tmp_path / "sweep"
    done = _run("sweep", "--clips", "cmu_05_03_modern_dance_cc", "--robot", "nao,op3",
                "--backends", "mujoco", "--mode", "dynamic", "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (out / "cmu_05_03_modern_dance_cc" / "seed0-var1" / "metrics.json").exists()
    op3 = json.loads((out / "cmu_05_03_modern_dance_cc" / "op3" / "seed0-var1"
                      / "metrics.json").read_text())  # fmt: skip
    assert op3["inputs"]["robot"] == "op3"
    summary = (out / "summary.md").read_text()
    table = summary.split("## Robots side by side", 1)[1].split("##", 1)[0]
    assert "| nao | 1 |" in table and "| op3 | 1 |" in table
    definition = json.loads((out / "sweep.json").read_text())
    assert definition["definition"]["robots"] == ["nao", "op3"]


def test_a_robot_s_run_is_checked_against_its_own_baseline_only(op3_run, tmp_path):
    from pathlib import Path

    nao_baseline = Path(__file__).parent.parent / "results" / "baseline.json"
    done = _run("check", "--baseline", str(nao_baseline), "--run", str(op3_run))
    assert done.returncode == 2 and "robot (baseline nao, run op3)" in done.stderr
    own = tmp_path / "op3.json"
    assert _run("baseline", "--run", str(op3_run), "--out", str(own)).returncode == 0
    done = _run("check", "--baseline", str(own), "--run", str(op3_run))
    assert done.returncode == 0 and "0 worse, 0 better" in done.stdout, done.stdout + done.stderr
