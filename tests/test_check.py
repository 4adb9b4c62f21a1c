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


def _section(out: str, title: str) -> str:
    """``title``'s table in check's output: up to the next blank line or the verdict line."""
    start = out.index(f"{title} (")
    table = out[start:].split("\n\n", 1)[0].splitlines()
    return "\n".join(line for line in table if not line.startswith(("FAILED:", "passed:")))


def test_a_measure_the_run_lacks_is_missing_and_fails(tmp_path, capsys):
    """An engine that failed leaves none of its measures, and a measure recorded as None
    (n/a) is no number either: each is "missing", listed with the worse ones, and the check
    fails, with --allow-better too (counted as unchanged, the failed engine would pass)."""
    two = copy.deepcopy(METRICS)
    two["inputs"]["backends"] = ["dart", "mujoco"]
    two["backends"]["dart"] = copy.deepcopy(METRICS["backends"]["mujoco"])
    golden = baseline_of(tmp_path, two)
    document = copy.deepcopy(two)
    document["backends"]["dart"] = {"status": "failed", "reason": "the engine's process died"}
    document["backends"]["mujoco"]["dynamic"]["balance"]["com_outside_fraction"] = None
    run = run_folder(tmp_path, "failed", document)
    lost = {f"dart.dynamic.{key}" for key in ("pose.eq16_mean_mm.arms", "pose.eq16_mean_mm.legs",
                                              "pose.eq16_mean_mm.total", "self_collisions.frames",
                                              "balance.fell", "balance.com_outside_fraction")}
    lost.add("mujoco.dynamic.balance.com_outside_fraction")
    for extra in ([], ["--allow-better"]):
        assert main(["check", "--baseline", str(golden), "--run", str(run), *extra]) == 1
        out = capsys.readouterr().out
        assert "\nbetter (" not in out and out.splitlines()[-1].startswith("FAILED")
        worse = _section(out, "worse")
        assert worse.startswith(f"worse ({len(lost)}):")
        rows = {line.split()[0]: line.split()[-1] for line in worse.splitlines()[2:]}
        assert rows == {name: "missing" for name in lost}
        assert f"{len(lost)} worse, 0 better" in out
    # the verdict itself, apart from the command's counting
    baseline = extract(two)
    verdicts = {r.name: r.verdict for r in check(baseline, extract(document))}
    assert {n for n, v in verdicts.items() if v != "ok"} == lost
    assert {verdicts[n] for n in lost} == {"missing"}
    # and the same run with dart's numbers back and the fraction a number again passes
    assert main(["check", "--baseline", str(golden),
                 "--run", str(run_folder(tmp_path, "whole", two))]) == 0  # fmt: skip


@pytest.mark.parametrize("sign", [1, -1])  # worse, better
def test_tolerance_sets_the_allowed_relative_change(golden, tmp_path, capsys, sign):
    """``--tolerance`` is the relative tolerance: a change of 8 % passes at 0.1 and fails at
    0.05 and 0.02; one of 3 % passes at the default 0.05 and fails at 0.02. eq16 total is
    400 mm, so every one of these is far above its 0.5 mm floor, and the hand-made baseline
    has no measured spread that could allow it instead."""
    name = "mujoco.dynamic.pose.eq16_mean_mm.total"
    stored = json.loads(golden.read_text())["measures"][name]
    assert stored["value"] == 400.0 and not stored.get("spread")
    eight = run_folder(tmp_path, "eight", changed("pose.eq16_mean_mm.total", 1 + sign * 0.08))
    three = run_folder(tmp_path, "three", changed("pose.eq16_mean_mm.total", 1 + sign * 0.03))
    cases = [(eight, ["--tolerance", "0.1"], 0), (eight, ["--tolerance", "0.05"], 1),
             (eight, ["--tolerance", "0.02"], 1), (eight, [], 1),
             (three, [], 0), (three, ["--tolerance", "0.05"], 0),
             (three, ["--tolerance", "0.02"], 1)]  # fmt: skip
    for run, extra, status in cases:
        capsys.readouterr()
        assert main(["check", "--baseline", str(golden), "--run", str(run), *extra]) == status, (
            run.name, extra)
        out = capsys.readouterr().out
        relative = float(extra[1]) if extra else 0.05
        assert f"tolerance {relative:g} relative" in out
        if status:
            (line,) = [row for row in out.splitlines() if row.startswith(name)]
            allowed = float(line.split()[-2])  # the table's "allowed" column
            assert allowed == pytest.approx(relative * 400.0)
            assert line.split()[-1] == ("regressed" if sign > 0 else "improved")
