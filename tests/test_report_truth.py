"""What the report tells a reader at a glance: which dance, what the refinement cost, the
warnings, numbers that agree with their words, and the timing ratio over completed engines."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from dancebench.cli import main
from dancebench.data import clips
from dancebench.report import write_report
from dancebench.report.animation import LINKS, POINTS, animation_data, payload
from dancebench.report.dance_words import dance_sentence, danced_column, similarity_sentence
from dancebench.report.headline import percent
from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.labels import robot_points
from dancebench.run.benchmark import covered, failed_engine_s, wall_over_step
from dancebench.run.warnings import (
    MIN_CLASS_FRAMES,
    MIN_METER_CONFIDENCE,
    class_frame_warnings,
    meter_warnings,
)

SHORT = next(c for c in clips() if "05_03" in c.name)


def _row(pose, adapted, optimised=None, danced=None):
    row = {"pose": pose, "adapted": dict(zip(("arms", "legs", "total"), adapted, strict=True)),
           "neutral": {"arms": 900.0, "legs": 900.0, "total": 9000.0},
           "non_adapted": {"arms": 800.0, "legs": 800.0, "total": 8000.0}}  # fmt: skip
    if optimised:
        row["optimised"] = dict(zip(("arms", "legs", "total"), optimised, strict=True))
    if danced:
        row["danced"] = dict(zip(("arms", "legs", "total"), danced, strict=True))
    return row


def test_the_dance_is_named_from_the_options_with_or_without_inputs_dance():
    paper = {"retarget": "analytic", "balance": False, "repair_collisions": False}
    assert "the paper's dance" in dance_sentence(paper)
    assert "no refinement" in dance_sentence(paper)
    refined = {"retarget": "optimised", "balance": True, "repair_collisions": False}
    text = dance_sentence(refined)
    assert "the refined dance" in text and "optimised" in text and "balance-safe" in text
    assert "self-colliding poses moved" in text  # balance implies the repair
    # issue 13's field decides the name when present
    assert "the paper's dance" in dance_sentence({**refined, "dance": "paper"})
    assert "the refined dance" in dance_sentence({**paper, "dance": "refined"})
    # the refined dance records retarget "analytic" but is never the unrefined paper method
    default = dance_sentence({**paper, "dance": "refined"}, "stepping")
    assert "no refinement" not in default and "lifts and lands" in default and "5 mm" in default
    # ... and where it fell back to standing, the report says so, not that it stepped
    fallen = dance_sentence({**paper, "dance": "refined"}, "standing")
    assert "fallen back to standing" in fallen and "soles flat" in fallen
    assert "lifts and lands" not in fallen
    standing = dance_sentence({**paper, "dance": "standing"}, "refined")
    assert "the standing dance" in standing and "soles flat" in standing and "10 mm" in standing


def test_the_similarity_given_up_is_worked_out_from_table_1():
    rows = [_row(1, (100, 200, 1000), (80, 150, 700), (90, 400, 1500)),
            _row(2, (120, 220, 1200), (70, 160, 800), (110, 420, 1700))]  # fmt: skip
    inputs = {"retarget": "optimised", "balance": True}
    assert danced_column(rows, inputs) == "danced"
    text = similarity_sentence(rows, inputs)
    # total: paper mean 1100, danced mean 1600: +500 mm (+45 %), given up
    assert "total 1100 → 1600 mm (+45 %)" in text and "gives up 500 mm" in text
    assert "legs 210 → 410 mm (+95 %)" in text
    # without the danced column (today's metrics): the optimised angles are what is danced
    old = [{k: v for k, v in r.items() if k != "danced"} for r in rows]
    assert danced_column(old, {"retarget": "optimised"}) == "optimised"
    gained = similarity_sentence(old, {"retarget": "optimised"})
    assert "total 1100 → 750 mm (-32 %)" in gained and "gains 350 mm" in gained
    # balance without a danced column: said, not invented (the optimised angles are not what
    # was danced once the legs were made balance-safe)
    assert danced_column(old, {"retarget": "optimised", "balance": True}) is None
    said = similarity_sentence(old, {"retarget": "optimised", "balance": True})
    assert "no danced column" in said and "gains" not in said and "1100 mm" in said


def test_percentages_never_contradict_their_counts():
    assert percent(3 / 720) == "0.42 %"  # not "0 %" for 3 frames
    assert percent(0.0) == "0 %" and percent(1.0) == "100 %"
    assert percent(0.995) == "99.5 %"  # not "100 %" for a share short of it
    assert percent(0.5) == "50 %" and percent(None) == "n/a"


def test_warnings_thresholds():
    assert meter_warnings(MIN_METER_CONFIDENCE, "estimated") == []
    low = meter_warnings(0.12, "estimated")
    assert len(low) == 1 and "0.12" in low[0]["message"]
    for option in ("--audio", "--beats", "--bpm"):
        assert option in low[0]["fix"]
    assert class_frame_warnings([MIN_CLASS_FRAMES] * 8) == []
    thin = class_frame_warnings([9, 9, 4, 9, 2, 9, 9, 9])
    assert len(thin) == 1 and "2 of 8" in thin[0]["message"] and "fewest 2" in thin[0]["message"]
    assert "longer clip" in thin[0]["fix"]


@pytest.mark.slow  # a whole run (7 s): in the slow set, which CI runs once
def test_a_short_clip_warns_in_the_terminal_and_the_json(tmp_path, capsys):
    out = tmp_path / "table.json"
    assert main(["keyposes", "--mocap", str(SHORT), "--json", str(out)]) == 0
    printed = capsys.readouterr()
    document = json.loads(out.read_text())
    kinds = [w["kind"] for w in document["warnings"]]
    assert "few_class_frames" in kinds  # 3.6 s at ~94 bpm: 2-3 frames per class
    # warnings go to stderr (issue 27), the table to stdout
    assert "warning: " in printed.err and "longer clip" in printed.err
    assert "warning: " not in printed.out and "eq. 16" in printed.out
    # the same clip played three times over (a longer dance) has enough frames per class
    text = SHORT.read_text()
    header, motion = text.split("MOTION", 1)
    lines = motion.strip().splitlines()
    frames = lines[2:]
    longer = tmp_path / "longer.bvh"
    longer.write_text(header + "MOTION\nFrames: " + str(3 * len(frames)) + "\n" + lines[1]
                      + "\n" + "\n".join(frames * 3) + "\n")  # fmt: skip
    assert main(["keyposes", "--mocap", str(longer), "--json", str(out), "--overwrite"]) == 0
    capsys.readouterr()
    assert "few_class_frames" not in [w["kind"] for w in json.loads(out.read_text())["warnings"]]


def test_timing_ratio_is_over_the_engines_that_completed():
    assert covered([(0, 2), (1, 4), (6, 7)]) == pytest.approx(5.0)
    ok = {"status": "ok"}
    bad = {"status": "failed"}
    # sequential: a ran 0-1 s, b (failed) 1-3 s: 2 s of only-failed time
    assert failed_engine_s({"a": (0, 1), "b": (1, 3)}, {"a": ok, "b": bad}) == pytest.approx(2)
    # in parallel, b's time under a's does not count twice
    assert failed_engine_s({"a": (0, 2), "b": (1, 4)}, {"a": ok, "b": bad}) == pytest.approx(2)
    assert failed_engine_s({"a": (0, 2), "b": (1, 4)}, {"a": ok, "b": ok}) == 0
    timings = {"wall_s": 10.0, "engine_step_s": 4.0, "failed_engine_s": 2.0}
    assert wall_over_step(timings) == pytest.approx(2.0)  # (10 - 2) / 4, not 10 / 4
    assert wall_over_step({**timings, "engine_step_s": 0.0}) is None


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("truth") / "run"
    assert main(["run", "--mocap", str(SHORT), "--backends", "mujoco", "--out", str(out),
                 "--quiet", "--jobs", "1"]) == 0  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    with np.load(out / "series.npz") as data:
        series = {k: data[k] for k in data.files}
    return out, metrics, series


def test_warnings_and_the_dance_are_at_the_top_of_the_report(run):
    out, metrics, _ = run
    assert [w["kind"] for w in metrics["warnings"]] == ["few_class_frames"]
    markdown = (out / "report.md").read_text()
    top = markdown.split("## Can NAO dance it?")[0]
    assert "**Warning**:" in top and "--beats" in top and "longer clip" in top
    assert metrics["inputs"]["dance"] == "refined"  # the default
    assert "**Danced: the refined dance" in top
    stepped = metrics["refinement"]["method"] == "stepping"
    assert stepped == bool(metrics["trajectory"]["steps"])
    assert ("lifts and lands" in top) == stepped and ("fallen back" in top) == (not stepped)
    # eq. 16 explained once, in plain words, before any table uses it
    first = markdown.index("eq. 16")
    assert "**Pose error** (eq. 16 of the paper)" in markdown[first - 20 : first + 30]
    assert "far more than arms + legs" in markdown[: markdown.index("| measure |")]
    assert "checks the engines' models and their self-collision detection" in markdown


def test_a_refined_run_with_a_danced_column_says_what_it_cost(run, tmp_path):
    _, metrics, series = run
    refined = copy.deepcopy(metrics)
    refined["inputs"].update(dance="refined")
    for row in refined["keyposes"]:
        row["danced"] = {g: 2 * row["adapted"][g] for g in ("arms", "legs", "total")}
    refined["trajectory"]["legs_motion_ratio"] = 0.25
    refined["trajectory"]["single_support_kept"] = False
    refined["refinement"]["method"] = "standing"  # the stepping dance fell back
    refined["trajectory"]["steps"] = None
    write_report(refined, series, tmp_path)
    markdown = (tmp_path / "report.md").read_text()
    top = markdown.split("## Watch NAO dance")[0]
    assert "**Danced: the refined dance, fallen back to standing**" in top
    assert "soles flat" in top
    assert "(+100 %)" in top and "gives up" in top  # twice the paper's error in each group
    assert "The legs move 25 % as much" in top and "not kept" in top
    assert "| pose |" in markdown and "danced total |" in markdown  # Table 1's danced column


def test_the_view_shows_nao_s_own_kinematics(run):
    _, metrics, series = run
    animation = animation_data(metrics, series)
    commanded = animation.panels[0]
    assert commanded.name == "commanded" and [p.name for p in animation.panels[1:]] == ["mujoco"]
    k = 10
    t = animation.times[k]
    index = int(np.searchsorted(series["times"], t + 1e-9) - 1)
    q = series["q_commanded"][index]
    labels = robot_points(dict(zip(JOINT_NAMES, q[:, None], strict=True)))
    drawn = commanded.points[k]
    # same shape as NAO's forward kinematics (the stand only translates it)
    for a, b in (("HEAD", "LHIP"), ("LSH", "RKNEE"), ("LELB", "RANK")):
        want = np.linalg.norm(labels[a][0] - labels[b][0])
        got = np.linalg.norm(drawn[POINTS.index(a)] - drawn[POINTS.index(b)])
        assert got == pytest.approx(want, abs=1e-9)
    assert drawn[:, 2].min() > -1e-3  # stood on the floor: no point below it
    data = payload(animation)
    assert data["frames"] == len(animation.times) and data["links"] == list(LINKS)
    fell = metrics["backends"]["mujoco"]["dynamic"]["balance"]
    assert data["panels"][1]["fall_s"] == (fell["fall_time_s"] if fell["fell"] else None)
    # colliding links of the commanded dance, as mujoco's kinematic mode found them
    hit = metrics["backends"]["mujoco"]["kinematic"]["self_collisions"]["frames"]
    assert (commanded.colliding != 0).any() == bool(hit)


def test_a_servo_overshoot_is_said_as_one():
    from dancebench.report.verdict import backend_sentence

    dynamic = {"frames": 400, "frames_measured": 300, "pose": None,
               "limits_reached": {"position_frames": 3, "position_worst_joint": "RShoulderPitch",
                                  "position_worst_rad": 0.0157, "velocity_frames": 20,
                                  "velocity_overshoot_frames": 12},
               "self_collisions": {"frames": 0},
               "balance": {"fell": True, "fall_time_s": 3.0}}  # fmt: skip
    text = backend_sentence("mujoco", {"status": "ok", "dynamic": dynamic}, 4.0)
    assert "overshoot a velocity limit the command stays within in 12 of 300 frames (4 %)" in text
    # the count and the share agree (3 of 300 frames is 1 %, never "0 % of frames")
    assert "in 3 of 300 frames (1 %) while upright (worst RShoulderPitch, 0.0157 rad" in text


def test_a_dance_that_stands_with_still_legs_says_so(run):
    """Standing is not dancing with the legs: below half the paper's leg motion the verdict
    says the legs barely move; above it, it does not."""
    from dancebench.report.verdict import overall

    _, metrics, _ = run
    standing = copy.deepcopy(metrics)
    for result in standing["backends"].values():
        if isinstance(result.get("dynamic"), dict):
            result["dynamic"]["balance"]["fell"] = False
            result["dynamic"]["self_collisions"]["frames"] = 0
    standing["inputs"]["dance"] = "standing"
    standing["trajectory"]["steps"] = None  # the standing dance plans none
    standing["trajectory"]["legs_motion_ratio"] = 0.02
    assert "legs move only 2 % as much" in overall(standing)
    standing["trajectory"]["legs_motion_ratio"] = 0.8
    assert "legs move only" not in overall(standing)


def test_a_margin_far_outside_reads_outside_with_its_count_not_metres():
    from dancebench.report.headline import margin_text

    assert margin_text(12.345, 0.0, 100) == "12.3 mm"
    assert margin_text(-40.0, 0.1, 100) == "-40.0 mm"  # on the feet's scale: a distance
    assert margin_text(-46_000.0, 0.37, 1400) == "outside, in 518 of 1400 samples"
    assert margin_text(-365_000.0, 0.5, None) == "outside, 50 % of the time"
    assert margin_text(None, None, 10) == "n/a"


def test_a_stand_that_turns_on_the_spot_says_so():
    from dancebench.report.verdict import backend_sentence

    def result(turn):
        return {"status": "ok", "reason": None, "dynamic": {
            "balance": {"fell": False, "fall_time_s": None, "com_margin_min_mm": 20.0,
                        "yaw_drift_deg": turn},
            "frames": 100, "frames_measured": 100, "self_collisions": {"frames": 0}}}

    turned = backend_sentence("mujoco", result(-42.0), 14.0)
    assert "stays upright" in turned and "turns 42.0 deg right" in turned
    assert "turns" not in backend_sentence("mujoco", result(3.0), 14.0)
    assert "turns 6.00 deg left" in backend_sentence("mujoco", result(6.0), 14.0)


def test_the_papers_own_dance_gives_up_nothing_and_is_not_compared_with_itself():
    from dancebench.report.dance_words import legs_sentence

    same = {"arms": 100.0, "legs": 900.0, "total": 1800.0}
    rows = [{"adapted": same, "danced": same}] * 8
    text = similarity_sentence(rows, {"dance": "paper"})
    assert "gives up" not in text and "The key-poses danced are the paper's" in text
    assert legs_sentence({"legs_motion_ratio": 1.0}, "paper") is None
    said = legs_sentence({"legs_motion_ratio": 0.21}, "refined")
    assert "21 %" in said
    moved = {"arms": 110.0, "legs": 1200.0, "total": 2100.0}
    refined = similarity_sentence([{"adapted": same, "danced": moved}] * 8, {"dance": "refined"})
    assert "gives up 300 mm" in refined


def test_a_run_reports_one_wall_time(tmp_path, capsys):
    # the terminal, report.md and metrics.json: the same wall time (issue 27)
    from dancebench.report.headline import fmt

    out = tmp_path / "run"
    assert main(["run", "--mocap", str(SHORT), "--dance", "paper", "--backends", "mujoco",
                 "--mode", "dynamic", "--out", str(out), "-q"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    timings = json.loads((out / "metrics.json").read_text())["timings"]
    wall = timings["wall_s"]
    assert timings["wall_includes_report"] is True and timings["report_s"] < wall
    assert f"wall {wall:.1f} s" in printed
    report = (out / "report.md").read_text()
    assert f"Wall time {fmt(wall, 's')} (the whole command" in report
