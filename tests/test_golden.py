"""The golden check knows what it compares and how much a number may move (issue 26), on
hand-made metrics documents (no engine): a run made from other inputs is refused in one line
naming the fields, other versions are one warning line, a run folder or metrics.json is a
baseline too, and a measured spread widens exactly that measure's tolerance."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from golden_files import baseline_of, run_folder

from dancebench.cli import main
from dancebench.common.roundoff import SIZE, RoundOff
from dancebench.golden.same_inputs import differences, identity, version_changes
from dancebench.golden.spread import with_spread
from dancebench.run.baseline import SPREAD_FACTOR, check, extract, make_baseline

CLIP = {"path": "bundled:clip.bvh", "name": "clip.bvh", "sha256": "a" * 64, "bytes": 10}
INPUTS = {"mocap": CLIP, "beats": None, "audio": None, "audio_offset_s": None, "fps": None,
          "bpm": None, "offset_s": None, "beats_per_bar": 2, "seed": 0, "variability": 1.0,
          "retarget": "analytic", "balance": False, "repair_collisions": False, "rig": None,
          "dance": "refined", "backends": ["mujoco"], "modes": ["dynamic"]}  # fmt: skip
METRICS = {
    "inputs": INPUTS,
    "meter": {"bpm": 120.0},
    "versions": {"dancebench": "test", "numpy": "2.4.6", "mujoco": "4.2.0"},
    "keyposes": [{"adapted": {"arms": 10.0, "legs": 20.0, "total": 30.0}}],
    "trajectory": {"limit_violations": []},
    "backends": {"mujoco": {"dynamic": {
        "pose": {"eq16_mean_mm": {"arms": 100.0, "legs": 50.0, "total": 400.0}},
        "limits_reached": {"velocity_frames": 46},
        "balance": {"fell": False, "com_outside_fraction": 0.2},
    }}},
}  # fmt: skip


def variant(**inputs) -> dict:
    document = copy.deepcopy(METRICS)
    document["inputs"].update(inputs)
    return document


def velocity_frames(document: dict, value) -> dict:
    document = copy.deepcopy(document)
    document["backends"]["mujoco"]["dynamic"]["limits_reached"]["velocity_frames"] = value
    return document


@pytest.fixture
def golden(tmp_path):
    return baseline_of(tmp_path, METRICS)


@pytest.mark.parametrize(("change", "field"), [
    ({"dance": "paper"}, "dance (baseline refined, run paper)"),
    ({"seed": 3}, "seed (baseline 0, run 3)"),
    ({"variability": 0.5}, "variability (baseline 1.0, run 0.5)"),
    ({"mocap": CLIP | {"sha256": "b" * 64}}, "clip (baseline aaaaaaaaaaaa, run bbbbbbbbbbbb)"),
    ({"robot": "op3"}, "robot (baseline nao, run op3)"),
    ({"bpm": 96.0}, "options.bpm (baseline none, run 96.0)"),
    ({"backends": ["mujoco", "dart"]}, "backends (baseline mujoco, run mujoco,dart)"),
])  # fmt: skip
def test_a_run_made_from_other_inputs_is_refused_naming_the_field(golden, tmp_path, capsys,
                                                                  change, field):
    run = run_folder(tmp_path, "other", variant(**change))
    capsys.readouterr()
    assert main(["check", "--baseline", str(golden), "--run", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
    assert field in err and "--force" in err
    # --force compares: the same numbers pass, with one warning line naming the field
    assert main(["check", "--baseline", str(golden), "--run", str(run), "--force"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and err.startswith("warning: ")


def test_the_same_inputs_are_not_a_difference_and_a_moved_clip_is_the_same_clip():
    a = make_baseline(METRICS)["made_from"]
    b = make_baseline(variant(mocap=CLIP | {"path": "/elsewhere/clip.bvh"}))["made_from"]
    assert differences(a, b) == []
    # an older baseline without the options compares what it has
    old = {k: v for k, v in a.items() if k != "inputs"}
    assert differences(old, make_baseline(variant(bpm=96.0))["made_from"]) == []
    assert differences(old, make_baseline(variant(seed=1))["made_from"]) == [
        "seed (baseline 0, run 1)"]
    assert identity(a)["clip"] == "a" * 64


def test_other_versions_are_one_warning_line_and_the_check_still_compares(golden, tmp_path,
                                                                          capsys):
    document = copy.deepcopy(METRICS)
    document["versions"] |= {"mujoco": "4.0.1", "numpy": "2.3.0", "dancebench": "other"}
    run = run_folder(tmp_path, "newer", document)
    capsys.readouterr()
    assert main(["check", "--baseline", str(golden), "--run", str(run)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("warning: versions differ")
    assert "mujoco 4.2.0 -> 4.0.1" in err and "numpy 2.4.6 -> 2.3.0" in err
    assert "dancebench" not in err  # its own version is not the point
    assert version_changes({"versions": {"a": "1"}}, {"versions": {"a": "1"}}) == []
    # and a worse number still fails
    run = run_folder(tmp_path, "worse", velocity_frames(document, 60))
    assert main(["check", "--baseline", str(golden), "--run", str(run)]) == 1


@pytest.mark.parametrize("form", ["folder", "metrics.json"])
def test_two_runs_compare_directly(tmp_path, capsys, form):
    before = run_folder(tmp_path, "before", METRICS)
    baseline = before if form == "folder" else before / "metrics.json"
    same = run_folder(tmp_path, "same", METRICS)
    assert main(["check", "--baseline", str(baseline), "--run", str(same)]) == 0
    worse = run_folder(tmp_path, "worse", velocity_frames(METRICS, 60))
    assert main(["check", "--baseline", str(baseline), "--run", str(worse)]) == 1
    out = capsys.readouterr().out
    assert "limits_reached.velocity_frames" in out and "46" in out and "60" in out
    paper = run_folder(tmp_path, "paper", variant(dance="paper"))
    capsys.readouterr()
    assert main(["check", "--baseline", str(baseline), "--run", str(paper)]) == 2
    assert "dance (baseline refined, run paper)" in capsys.readouterr().err


def test_the_spread_is_the_observed_range_and_widens_only_its_measure():
    baseline = make_baseline(METRICS)
    repeats = [extract(velocity_frames(METRICS, v)) for v in (30, 52)]
    spread, notes = with_spread(baseline, repeats)
    frames = "mujoco.dynamic.limits_reached.velocity_frames"
    assert notes == []
    assert spread["measures"][frames]["spread"] == 52 - 30  # the range, not a deviation
    assert spread["measures"]["mujoco.dynamic.pose.eq16_mean_mm.total"]["spread"] == 0
    measures = spread["measures"]
    # 46 -> 28: beyond 5 % and the 2-frame floor, within the spread of 22
    assert {r.name: r.verdict for r in check(baseline["measures"],
                                             extract(velocity_frames(METRICS, 28)))}[
        frames] == "improved"  # fmt: skip
    rows = {r.name: r for r in check(measures, extract(velocity_frames(METRICS, 28)))}
    assert rows[frames].verdict == "ok" and rows[frames].tolerance == SPREAD_FACTOR * 22 == 66
    # another machine may move it by 3 ranges (SPREAD_FACTOR), no more: 46 + 66 = 112
    verdicts = {v: {r.name: r.verdict for r in check(measures, extract(velocity_frames(
        METRICS, v)))}[frames] for v in (112, 113, 0)}  # fmt: skip
    assert verdicts == {112: "ok", 113: "regressed", 0: "ok"}  # 46 - 0 is within 66 too
    # the spread is the measure's own: another measure keeps its 5 %
    worse = copy.deepcopy(METRICS)
    worse["backends"]["mujoco"]["dynamic"]["pose"]["eq16_mean_mm"]["total"] = 430.0
    assert {r.name: r.verdict for r in check(measures, extract(worse))}[
        "mujoco.dynamic.pose.eq16_mean_mm.total"] == "regressed"


def test_a_flag_seen_to_flip_is_allowed_either_way_and_a_missing_measure_is_named():
    baseline = make_baseline(METRICS)
    fell = copy.deepcopy(METRICS)
    fell["backends"]["mujoco"]["dynamic"]["balance"]["fell"] = True
    name = "mujoco.dynamic.balance.fell"
    steady, _ = with_spread(baseline, [extract(METRICS)])
    assert {r.name: r.verdict for r in check(steady["measures"], extract(fell))}[name] == \
        "regressed"
    flipping, _ = with_spread(baseline, [extract(fell)])
    assert flipping["measures"][name]["spread"] == 1
    assert {r.name: r.verdict for r in check(flipping["measures"], extract(fell))}[name] == "ok"
    lacking = extract(METRICS)
    del lacking["mujoco.dynamic.balance.com_outside_fraction"]
    _, notes = with_spread(baseline, [lacking])
    assert notes == ["mujoco.dynamic.balance.com_outside_fraction: absent in 1 of 1 repeats"]


@pytest.mark.parametrize("spread", [-1, "wide", float("nan"), True])
def test_a_bad_spread_in_a_baseline_is_one_line_and_exit_2(golden, tmp_path, capsys, spread):
    document = json.loads(golden.read_text())
    next(iter(document["measures"].values()))["spread"] = spread
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(document))
    run = run_folder(tmp_path, "run", METRICS)
    capsys.readouterr()
    assert main(["check", "--baseline", str(broken), "--run", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "spread" in err and broken.name in err


@pytest.mark.parametrize("argv", [["--spread", "-1"], ["--spread", "2", "--run", "RUN"]])
def test_impossible_spread_options_are_one_line_and_exit_2(tmp_path, capsys, argv):
    run = run_folder(tmp_path, "run", METRICS)
    out = tmp_path / "b.json"
    argv = [str(run) if a == "RUN" else a for a in argv]
    assert main(["baseline", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--spread" in err and not out.exists()


def test_the_round_off_probe_is_that_small_seeded_and_keeps_the_beats_in_order():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Grid:
        beat_times: np.ndarray
        offset_s: float
        bpm: float

    @dataclass(frozen=True)
    class Poses:
        points: dict

    grid = Grid(np.arange(0.0, 10.0, 0.5), 0.25, 120.0)
    moved = RoundOff(1).meter(grid)
    change = np.abs(moved.beat_times - grid.beat_times)
    assert 0 < change.max() < 10 * SIZE and (np.diff(moved.beat_times) > 0).all()
    assert 0 < abs(moved.bpm / grid.bpm - 1) < 10 * SIZE and moved.offset_s != grid.offset_s
    poses = Poses({"A": np.ones((4, 3)), "B": np.zeros((4, 3))})
    one, again, other = RoundOff(1).keyposes(poses), RoundOff(1).keyposes(poses), \
        RoundOff(2).keyposes(poses)
    assert all(np.array_equal(one.points[k], again.points[k]) for k in "AB")
    assert not np.array_equal(one.points["A"], other.points["A"])
    assert 0 < np.abs(one.points["B"]).max() < 10 * SIZE
    assert not np.array_equal(one.points["A"] - 1, one.points["B"])  # each label its own draw


@pytest.mark.slow  # three short runs in MuJoCo
def test_baseline_spread_end_to_end_on_a_real_clip(tmp_path, capsys):
    """``baseline --spread 2`` on a real clip and engine: the repeats ran (the progress says
    so), every measure has a spread, the file records the probe, and ``check`` of the same
    options passes against it while another dance is refused."""
    from dancebench.data import clips

    short = str(next(c for c in clips() if "05_03" in c.name))
    options = ["--mocap", short, "--backends", "mujoco", "--mode", "dynamic", "--jobs", "1"]
    out = tmp_path / "baseline.json"
    assert main(["baseline", "--out", str(out), "--spread", "2", *options]) == 0
    printed = capsys.readouterr()
    assert "spread: repeat 2 of 2" in printed.err and "2 perturbed repeats" in printed.out
    document = json.loads(out.read_text())
    assert document["made_from"]["spread"] == {"repeats": 2, "size": SIZE}
    assert document["made_from"]["inputs"]["mocap"]["name"] == "cmu_05_03_modern_dance_cc.bvh"
    measures = document["measures"]
    assert all("spread" in m and m["spread"] >= 0 for m in measures.values())
    assert "mujoco.dynamic.pose.eq16_mean_mm.total" in measures
    assert main(["check", "--baseline", str(out), "--quiet", *options]) == 0
    assert "passed:" in capsys.readouterr().out
    assert main(["check", "--baseline", str(out), "--quiet", "--dance", "paper", *options]) == 2
    assert "dance (baseline refined, run paper)" in capsys.readouterr().err
