"""What a run may ask for is bounded, and odd but valid inputs are read (issue 12, items 7, 10)."""

from __future__ import annotations

import re
import tracemalloc
from pathlib import Path

import numpy as np

from dancebench.cli import main
from dancebench.data import clips
from dancebench.mocap.bvh import read_bvh
from dancebench.run.pipeline import MAX_DURATION_S, DanceInputs, MeterOptions, prepare_dance
from dancebench.sweep.config import MAX_CASES

SHORT = next(c for c in clips() if "05_03" in c.name)


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
    return err


def with_frame_time(tmp_path: Path, seconds: float) -> Path:
    text = SHORT.read_text()
    out = tmp_path / f"frame-time-{seconds:g}.bvh"
    out.write_text(re.sub(r"Frame Time:\s*\S+", f"Frame Time: {seconds:.9g}", text, count=1))
    return out


def test_a_clip_longer_than_the_limit_is_refused_naming_it(tmp_path, capsys):
    slow = with_frame_time(tmp_path, 1000.0)
    tracemalloc.start()
    code = main(["run", "--mocap", str(slow), "--bpm", "0.01", "--out", str(tmp_path / "r"),
                 "--quiet"])  # fmt: skip
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert code == 2
    err = one_line_error(capsys)
    assert "MAX_DURATION_S" in err and f"{MAX_DURATION_S:g} s" in err and "--fps" in err
    assert peak < 200e6  # refused before any trajectory was built
    assert not (tmp_path / "r").exists()


def test_a_low_fps_is_refused_naming_the_option(tmp_path, capsys):
    assert main(["run", "--mocap", str(SHORT), "--fps", "0.01", "--bpm", "0.05", "--out",
                 str(tmp_path / "r"), "--quiet"]) == 2  # fmt: skip
    assert "from --fps" in one_line_error(capsys)


def test_a_clip_just_within_the_limit_is_accepted(tmp_path):
    frames = len(read_bvh(SHORT).motion)
    path = with_frame_time(tmp_path, 0.98 * MAX_DURATION_S / frames)
    # a quarter-beat (the finest metrical class) longer than a frame
    # the paper's dance: the bound is the pipeline's (the refined dance takes ~1 min here)
    dance = prepare_dance(DanceInputs(path, meter=MeterOptions(bpm=0.8), dance="paper"),
                          with_table=False)
    assert 0.9 * MAX_DURATION_S < dance.trajectory.times[-1] <= MAX_DURATION_S


def test_seed_ranges_are_counted_not_expanded(tmp_path, capsys):
    tracemalloc.start()
    code = main(["sweep", "--clips", SHORT.stem, "--seeds", "0-1000000000", "--out",
                 str(tmp_path / "s"), "--quiet"])  # fmt: skip
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert code == 2
    err = one_line_error(capsys)
    assert "--seeds" in err and str(MAX_CASES) in err
    assert peak < 50e6  # a list of 10^9 seeds would be gigabytes
    assert not (tmp_path / "s").exists()


def test_the_case_count_is_bounded_across_the_axes(tmp_path, capsys):
    seeds = f"0-{MAX_CASES // 2}"
    assert main(["sweep", "--clips", f"{SHORT.stem},cmu_60_05_salsa_lead", "--seeds", seeds,
                 "--out", str(tmp_path / "s"), "--quiet"]) == 2  # fmt: skip
    assert f"at most {MAX_CASES}" in one_line_error(capsys)


def test_a_sweep_toml_mode_list_is_a_one_line_error(tmp_path, capsys):
    toml = tmp_path / "s.toml"
    toml.write_text(f'clips = ["{SHORT.stem}"]\nmode = ["kinematic"]\n')
    assert main(["sweep", "--config", str(toml), "--out", str(tmp_path / "s"), "--quiet"]) == 2
    assert "mode: expected one of" in one_line_error(capsys)


def test_a_byte_order_mark_is_accepted(tmp_path):
    marked = tmp_path / "bom.bvh"
    marked.write_bytes(b"\xef\xbb\xbf" + SHORT.read_bytes())
    a, b = read_bvh(SHORT), read_bvh(marked)
    assert a.names == b.names
    np.testing.assert_array_equal(a.motion, b.motion)


def _nested(depth: int) -> str:
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]  # fmt: skip
    for k in range(1, depth):
        lines += [f"JOINT j{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * depth
    values = " ".join(["0"] * (6 + 3 * (depth - 1)))
    return "\n".join([*lines, "MOTION", "Frames: 2", "Frame Time: 0.01", values, values]) + "\n"


def test_a_deeply_nested_hierarchy_is_one_line_exit_2(tmp_path, capsys):
    deep = tmp_path / "deep.bvh"
    deep.write_text(_nested(1200))
    assert main(["keyposes", "--mocap", str(deep)]) == 2
    err = one_line_error(capsys)
    assert "deep.bvh:" in err and "nested" in err


def test_a_moderately_nested_hierarchy_is_read(tmp_path):
    path = tmp_path / "chain.bvh"
    path.write_text(_nested(200))
    bvh = read_bvh(path)
    assert len(bvh.names) == 201 and bvh.parents[200] == 199


def test_too_many_beats_are_refused_naming_the_limit(tmp_path, capsys):
    frames = len(read_bvh(SHORT).motion)
    path = with_frame_time(tmp_path, 0.98 * MAX_DURATION_S / frames)  # ~58 000 beats at 1000
    assert main(["keyposes", "--mocap", str(path), "--bpm", "1000"]) == 2
    err = one_line_error(capsys)
    assert "MAX_BEATS" in err and "--bpm" in err
