"""`dancebench keyposes`: Table 1 on every bundled clip, its JSON, its options and errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from dancebench.cli import main
from dancebench.data import clips, default_clip
from dancebench.keyposes.synthesis import segment_lengths
from dancebench.keyposes.tga import build_tga
from dancebench.meter.beats import metrical_classes
from dancebench.meter.tempo import estimate_meter
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.load import load_motion
from dancebench.retarget.similarity import keypose_table

CLIPS = clips()


def table(tmp_path, *options):
    out = tmp_path / "table.json"
    assert main(["keyposes", *options, "--json", str(out), "--overwrite"]) == 0
    return out.read_text()


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """The JSON table of every bundled clip, default options."""
    folder = tmp_path_factory.mktemp("tables")
    return {clip.name: json.loads(table(folder, "--mocap", str(clip))) for clip in CLIPS}


def test_every_bundled_clip_is_covered():
    assert len(CLIPS) == 4 and default_clip() in CLIPS


@pytest.mark.parametrize("clip", [c.name for c in CLIPS])
def test_adapted_beats_neutral_on_every_pose_and_non_adapted_on_average(tables, clip):
    rows = tables[clip]["keyposes"]
    assert [r["pose"] for r in rows] == list(range(1, 9))
    for row in rows:
        assert row["adapted"]["total"] < row["neutral"]["total"], row

    def mean(name, group="total"):
        return sum(r[name][group] for r in rows) / len(rows)

    assert mean("adapted") < mean("non_adapted")
    assert mean("adapted", "arms") < mean("non_adapted", "arms")


def test_json_has_exactly_the_documented_fields(tables):
    document = tables[default_clip().name]
    assert set(document) == {"written_by", "schema", "meter", "warnings", "keyposes", "dance",
                             "robot", "trajectory", "refinement"}  # fmt: skip
    assert document["written_by"].startswith("dancebench ") and document["schema"] == 1
    assert all(set(w) == {"kind", "message", "fix"} for w in document["warnings"])
    assert document["dance"] == "refined"
    assert set(document["trajectory"]) == {"legs_motion_ratio", "single_support_kept"}
    assert document["refinement"]["feasible"] is True
    assert set(document["meter"]) == {"source", "bpm", "offset_s", "beats_per_bar", "confidence",
                                      "strength", "runner_up", "candidates", "from_clip",
                                      "beat_times", "bar_positions"}  # fmt: skip
    candidates = document["meter"]["candidates"]
    assert candidates and candidates[0]["bpm"] == document["meter"]["bpm"]
    assert all(set(c) == {"bpm", "probability", "score", "relation", "made_from", "evidence"}
               for c in candidates)  # fmt: skip
    assert document["meter"]["source"] == "estimated"
    assert set(document["meter"]["runner_up"]) == {"bpm", "strength"}
    assert document["meter"]["beats_per_bar"] == 2
    for row in document["keyposes"]:
        assert set(row) == {"pose", "adapted", "neutral", "non_adapted", "optimised", "danced"}
        for name in ("adapted", "neutral", "non_adapted", "optimised", "danced"):
            assert set(row[name]) == {"arms", "legs", "total"}
            assert all(isinstance(v, float) and v >= 0 for v in row[name].values())


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_same_seed_same_table_to_the_last_digit(tmp_path, capsys):
    first = table(tmp_path, "--seed", "4")
    printed = capsys.readouterr().out
    assert table(tmp_path, "--seed", "4") == first
    assert capsys.readouterr().out == printed
    assert table(tmp_path, "--seed", "5") != first


def test_meter_from_bpm_and_from_a_beat_file(tmp_path, capsys):
    by_bpm = json.loads(table(tmp_path, "--bpm", "100", "--offset", "0.25"))
    beat_times = by_bpm["meter"].pop("beat_times")
    positions = by_bpm["meter"].pop("bar_positions")
    assert by_bpm["meter"] == {"source": "bpm", "bpm": 100.0, "offset_s": 0.25,
                               "beats_per_bar": 2, "confidence": 1.0, "strength": None,
                               "runner_up": None, "candidates": [], "from_clip": None}  # fmt: skip
    assert positions[: 4] in ([0, 1, 0, 1], [1, 0, 1, 0]) and len(positions) == len(beat_times)
    np.testing.assert_allclose(np.diff(beat_times), 0.6)
    assert (beat_times[0] - 0.25) % 0.6 == pytest.approx(0.0, abs=1e-9)
    beats = tmp_path / "clip.beats"
    beats.write_text("".join(f"{0.3 + 0.6 * k:.3f}\n" for k in range(20)))
    by_file = json.loads(table(tmp_path, "--beats", str(beats), "--beats-per-bar", "2"))
    assert by_file["meter"]["source"] == "file"
    assert by_file["meter"]["offset_s"] == pytest.approx(0.3)
    assert by_file["meter"]["bpm"] == pytest.approx(100.0)
    capsys.readouterr()


@pytest.mark.parametrize(
    "options, message",
    [
        (["--offset", "0.5"], "--bpm"),
        (["--mocap", "/no/such/clip.bvh"], "clip.bvh"),
        (["--bpm", "-3"], "bpm"),
        (["--beats-per-bar", "0"], "--beats-per-bar"),
        (["--variability", "-1"], "variability"),
    ],
)
def test_user_errors_are_one_line_and_write_nothing(tmp_path, capsys, options, message):
    out = tmp_path / "table.json"
    assert main(["keyposes", *options, "--json", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("dancebench: error:") and message in error
    assert error.count("\n") == 1
    assert not out.exists()


def test_the_console_command_prints_the_table():
    result = subprocess.run(
        [sys.executable, "-m", "dancebench", "keyposes", "--seed", "1"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "estimated" in lines[0]
    end = next(k for k, line in enumerate(lines) if line.split()[:1] == ["mean"]) + 1
    assert [line.split()[0] for line in lines[end - 9:end]] == [*map(str, range(1, 9)), "mean"]
    assert lines[end].startswith("danced against") and "legs motion ratio" in lines[-1]


@pytest.mark.parametrize("clip", CLIPS, ids=[c.name for c in CLIPS])
def test_adaptation_helps_over_seeds_not_just_the_default(clip):
    # Seed 0 is one draw; over 20 seeds the adapted key-poses must beat the non-adapted ones
    # clearly (measured medians of s(adapted) / s(non_adapted), seeds 0-49: 0.81-0.87).
    motion = load_motion(clip, trim_frames="auto")
    body = to_body_frame(body_points(motion))
    classes, n = metrical_classes(estimate_meter(motion), motion.times)
    tga, lengths = build_tga(body, classes, n), segment_lengths(body)
    ratios = []
    for seed in range(20):
        rows = keypose_table(tga, lengths, seed)
        ratios.append(sum(r["adapted"]["total"] for r in rows)
                      / sum(r["non_adapted"]["total"] for r in rows))  # fmt: skip
    assert np.median(ratios) < 0.92, ratios
    assert np.mean(np.array(ratios) < 1.0) >= 0.8, ratios
