"""`dancebench sensitivity`: every case reaches its engine with its own settings (read back),
the spread and the persisting differences are what the hand-made cases say."""

from __future__ import annotations

import json

import pytest
from engines import require

from dancebench import backends
from dancebench.cli import main
from dancebench.data import clips
from dancebench.run.sensitivity import persisting_differences, settings_cases, spreads

SHORT = next(c for c in clips() if "05_03" in c.name)  # 3.6 s of modern dance


def case(**measures):
    return {"status": "ok", "measures": measures}


def test_spread_and_persisting_differences_of_hand_made_cases():
    slip = "balance.foot_slip_max_mm.left"
    cases = {
        # a: 30-40 mm, b: 2-5 mm -> persists (gap 25 mm); c: 4-35 mm overlaps both
        "a": {"x": case(**{slip: 30.0}), "y": case(**{slip: 40.0})},
        "b": {"x": case(**{slip: 2.0}), "y": case(**{slip: 5.0})},
        "c": {"x": case(**{slip: 4.0}), "y": case(**{slip: 35.0})},
    }
    spread = spreads(cases)[slip]
    assert spread["a"] == {"min": 30.0, "max": 40.0, "spread": 10.0}
    assert spread["c"]["spread"] == 31.0
    (only,) = persisting_differences(cases)
    assert only == {"measure": slip, "engines": ["a", "b"], "higher": "a", "gap": 25.0}


def test_a_gap_under_the_noise_floor_does_not_persist():
    slip = "balance.foot_slip_max_mm.left"
    cases = {"a": {"x": case(**{slip: 3.0})}, "b": {"x": case(**{slip: 2.5})}}
    assert persisting_differences(cases) == []  # 0.5 mm < the 1 mm floor


def test_every_engine_has_the_three_timesteps_and_its_alternatives():
    for name in backends.NAMES:
        cases = settings_cases(name)
        assert {dt for _, dt, _ in cases} == {0.5e-3, 1e-3, 2e-3}
        assert cases[0] == ("protocol", 1e-3, {})
        assert any(options for _, _, options in cases), name


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_the_command_plays_every_case_with_its_settings(tmp_path, capsys):
    require("mujoco")
    out = tmp_path / "sens"
    assert main(["sensitivity", "--mocap", str(SHORT), "--backends", "mujoco", "--out",
                 str(out), "--quiet", "--jobs", "1"]) == 0  # fmt: skip
    document = json.loads((out / "sensitivity.json").read_text())
    played = document["cases"]["mujoco"]
    assert list(played) == [name for name, _, _ in settings_cases("mujoco")]
    for entry in played.values():
        assert entry["status"] == "ok", entry["reason"]
        # what the engine read back, not what was asked for
        assert entry["settings"]["timestep_s"] == pytest.approx(entry["timestep_s"])
        assert entry["settings"]["options"] == entry["options"]
    assert played["elliptic_cone"]["settings"]["cone"] == "mjCONE_ELLIPTIC"
    assert played["protocol"]["settings"]["cone"] == "mjCONE_PYRAMIDAL"
    assert played["dt_2ms"]["settings"]["timestep_s"] == 2e-3
    report = (out / "sensitivity.md").read_text()
    assert "| balance.foot_slip_max_mm.left |" in report and "spread" in report
    assert "persist" in report


def test_kinematic_mode_is_refused(tmp_path, capsys):
    assert main(["sensitivity", "--mode", "kinematic", "--out", str(tmp_path / "x")]) == 2
    assert "dynamic" in capsys.readouterr().err


def test_pybullet_s_other_solver_is_an_alternative_of_every_robot():
    """NAO and OP3 run the sequential impulse: Dantzig is their alternative; G1 runs Dantzig,
    a direct solver with no iteration count to raise: the sequential impulse is its."""
    for robot, other, gone in (("nao", "dantzig_mlcp", None), ("op3", "dantzig_mlcp", None),
                               ("g1", "sequential_impulse", "solver_iterations_200")):  # fmt: skip
        cases = {name: options for name, _, options in settings_cases("pybullet", robot)}
        assert cases[other] == {"solver": "dantzig" if other == "dantzig_mlcp" else "si"}
        assert gone not in cases and "erp_0.8" in cases


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_the_command_plays_another_robot_s_dance_on_that_robot(tmp_path):
    require("pybullet")
    out = tmp_path / "sens"
    assert main(["sensitivity", "--robot", "g1", "--mocap", str(SHORT), "--backends",
                 "pybullet", "--out", str(out), "--quiet", "--jobs", "1"]) == 0  # fmt: skip
    document = json.loads((out / "sensitivity.json").read_text())
    played = document["cases"]["pybullet"]
    assert list(played) == [name for name, _, _ in settings_cases("pybullet", "g1")]
    for entry in played.values():
        assert entry["status"] == "ok", entry["reason"]
        assert entry["settings"]["options"] == entry["options"]
    assert played["protocol"]["settings"]["solver"].startswith("MLCP, Dantzig")
    assert played["sequential_impulse"]["settings"]["solver"] == "sequential impulse"
    assert document["inputs"]["robot"] == "g1"
