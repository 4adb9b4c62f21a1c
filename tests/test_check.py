"""`dancebench check` / `baseline` on hand-made metrics documents (no engine needed): the
golden baseline fails on a change in either direction, `--allow-better` only on worse, and a
corrupt or foreign file is one line and exit 2 (exit 1 is reserved for "changed")."""

from __future__ import annotations

import copy
import json

import pytest
from golden_files import baseline_of, run_folder

from dancebench.cli import main
from dancebench.run.baseline import check, extract

METRICS = {
    "inputs": {"mocap": {"path": "hand-made"}, "seed": 0, "variability": 1.0,
               "backends": ["mujoco"], "modes": ["dynamic"]},  # fmt: skip
    "meter": {"bpm": 120.0},
    "versions": {"dancebench": "test"},
    "keyposes": [{"adapted": {"arms": 10.0, "legs": 20.0, "total": 30.0}}],
    "trajectory": {"limit_violations": []},
    "backends": {
        "mujoco": {
            "dynamic": {
                "pose": {"eq16_mean_mm": {"arms": 100.0, "legs": 50.0, "total": 400.0}},
                "self_collisions": {"frames": 40},
                "balance": {"fell": False, "com_outside_fraction": 0.2},
            }
        }
    },
}


@pytest.fixture
def golden(tmp_path):
    return baseline_of(tmp_path, METRICS)


def changed(path: str, factor: float) -> dict:
    document = copy.deepcopy(METRICS)
    section = document["backends"]["mujoco"]["dynamic"]
    keys = path.split(".")
    for key in keys[:-1]:
        section = section[key]
    section[keys[-1]] *= factor
    return document


def test_the_same_run_passes(golden, tmp_path, capsys):
    assert main(["check", "--baseline", str(golden),
                 "--run", str(run_folder(tmp_path, "same", METRICS))]) == 0  # fmt: skip
    assert capsys.readouterr().out.startswith("passed")


@pytest.mark.parametrize("path", ["pose.eq16_mean_mm.total", "self_collisions.frames",
                                  "balance.com_outside_fraction"])  # fmt: skip
def test_a_better_number_fails_by_default_and_passes_with_allow_better(golden, tmp_path, capsys,
                                                                       path):  # fmt: skip
    better = run_folder(tmp_path, "better", changed(path, 0.5))
    assert main(["check", "--baseline", str(golden), "--run", str(better)]) == 1
    out = capsys.readouterr().out
    assert "better (1):" in out and "worse" not in out.split("better (1):")[0]
    assert f"mujoco.dynamic.{path}" in out.split("better (1):")[1]
    assert main(["check", "--baseline", str(golden), "--run", str(better), "--allow-better"]) == 0


def test_a_worse_number_fails_either_way_listed_apart_from_better_ones(golden, tmp_path, capsys):
    document = changed("pose.eq16_mean_mm.total", 2.0)
    document["backends"]["mujoco"]["dynamic"]["self_collisions"]["frames"] = 10
    worse = run_folder(tmp_path, "worse", document)
    for extra in ([], ["--allow-better"]):
        assert main(["check", "--baseline", str(golden), "--run", str(worse), *extra]) == 1
        out = capsys.readouterr().out
        worse_part, better_part = out.split("better (1):")
        assert "worse (1):" in worse_part and "eq16_mean_mm.total" in worse_part
        assert "self_collisions.frames" in better_part and "eq16" not in better_part


def test_within_tolerance_passes(golden, tmp_path):
    near = run_folder(tmp_path, "near", changed("pose.eq16_mean_mm.total", 1.04))
    assert main(["check", "--baseline", str(golden), "--run", str(near)]) == 0


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_measured_value_fails(golden, tmp_path, value):
    # dancebench writes no NaN into metrics.json (null instead): one there is a corrupt file
    # (exit 2, naming the field); a non-finite value of a run just made regresses
    document = copy.deepcopy(METRICS)
    document["backends"]["mujoco"]["dynamic"]["pose"]["eq16_mean_mm"]["arms"] = value
    bad = run_folder(tmp_path, "nan", document)
    assert main(["check", "--baseline", str(golden), "--run", str(bad), "--allow-better"]) == 2
    rows = check({"x_mm": {"value": 1.0, "better": "higher"}}, {"x_mm": {"value": value}})
    assert rows[0].verdict == "regressed"


def test_a_fall_is_worse_and_no_fall_better():
    rows = check({"fell": {"value": False, "better": "false"}}, {"fell": {"value": True}})
    assert rows[0].verdict == "regressed"
    rows = check({"fell": {"value": True, "better": "false"}}, {"fell": {"value": False}})
    assert rows[0].verdict == "improved"


def test_the_tolerance_floor_and_direction_are_per_measure():
    baseline = extract(METRICS)
    assert baseline["mujoco.dynamic.pose.eq16_mean_mm.total"] == {"value": 400.0,
                                                                  "better": "lower"}  # fmt: skip
    current = copy.deepcopy(baseline)
    current["mujoco.dynamic.self_collisions.frames"]["value"] = 42  # 2 frames: the floor
    assert {r.verdict for r in check(baseline, current)} == {"ok"}
    current["mujoco.dynamic.self_collisions.frames"]["value"] = 43
    (row,) = [r for r in check(baseline, current) if r.verdict != "ok"]
    assert row.verdict == "regressed" and row.change == 3


CORRUPT = {
    "latin1": "{\"schema\": 1, \"n\u00e9\": 1}".encode("latin-1"),
    "utf16": json.dumps({"schema": 1}).encode("utf-16"),
    "empty_object": b"{}",
    "empty_list": b"[]",
    "not_json": b"schema: 1",
    "empty_file": b"",
}


@pytest.mark.parametrize("name", sorted(CORRUPT))
def test_a_corrupt_baseline_is_one_line_and_exit_2(tmp_path, capsys, name):
    path = tmp_path / f"{name}.json"
    path.write_bytes(CORRUPT[name])
    run = run_folder(tmp_path, "run", METRICS)
    assert main(["check", "--baseline", str(path), "--run", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1 and path.name in err


@pytest.mark.parametrize(
    "document",
    [*(CORRUPT[k] for k in sorted(CORRUPT)),
     *(json.dumps({k: v for k, v in METRICS.items() if k != drop}).encode()
       for drop in ("backends", "trajectory", "inputs")),
     json.dumps({**METRICS, "trajectory": {}}).encode(),
     json.dumps({**METRICS, "inputs": {"seed": 0}}).encode()],
)  # fmt: skip
def test_a_corrupt_or_foreign_run_is_one_line_and_exit_2(golden, tmp_path, capsys, document):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_bytes(document)
    out = tmp_path / "new_baseline.json"
    for command in (["check", "--baseline", str(golden)], ["baseline", "--out", str(out)]):
        capsys.readouterr()
        status = main([*command, "--run", str(run)])
        err = capsys.readouterr().err
        assert status == 2, (command, err)
        assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
        assert "metrics" in err
    assert not out.exists()
