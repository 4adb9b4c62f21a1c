"""`dancebench rig FILE`, `--rig NAME|FILE.toml` on the commands that load motion, and the
`rig` key of sweep clip tables."""

from __future__ import annotations

import json
from pathlib import Path

import bvh_variants as bv
import numpy as np
import pytest

from dancebench.cli import build_parser, main
from dancebench.common.errors import DanceBenchError
from dancebench.data import default_clip
from dancebench.mocap.rigs import RIG_DIR
from dancebench.run.benchmark import inputs_record
from dancebench.run.pipeline import DanceInputs
from dancebench.sweep.config import sweep_definition

DATA = Path(__file__).parent / "data"
CGSPEED = DATA / "cmu_cgspeed_05_20_modern_dance.bvh"


def test_rig_prints_the_map_the_rig_units_up_axis_frames_dropped_and_height(capsys):
    assert main(["rig", str(CGSPEED)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{CGSPEED}: 38 nodes, 1096 frames at 120 fps"
    assert out[1].startswith("rig: cgspeed_mb (CMU cgspeed Motionbuilder-friendly rig")
    assert "explains 100% of the joints" in out[1]
    assert out[2] == "units: asf (0.0564444 m per unit)"
    assert out[3] == "up axis: +Y (turned to z)"
    assert out[4].startswith("root translation: offset")
    assert out[5].startswith("frames dropped: 1 ")
    assert out[6] == "body height: 1.47 m"
    assert out[out.index("labels:") + 3] == "  LSH    LeftArm"
    assert "  RFOOT  RightToeBase" in out


def test_a_users_own_map_file_overrides_the_choice(tmp_path, capsys):
    own = tmp_path / "mine.toml"
    text = (RIG_DIR / "cgspeed_mb.toml").read_text()
    own.write_text(text.replace('name = "cgspeed_mb"', 'name = "mine"')
                   .replace('LHND = "LeftHand"', 'LHND = "end(LeftHandIndex1)"'))  # fmt: skip
    assert main(["rig", str(CGSPEED), "--rig", str(own)]) == 0
    out = capsys.readouterr().out
    assert f"rig: mine from {own.resolve()}" in out
    assert "  LHND   end(LeftHandIndex1)\n" in out


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["rig", "nowhere.bvh"], "nowhere.bvh: no such motion-capture file"),
        (["rig", str(CGSPEED), "--rig", "nao"], "--rig: unknown rig 'nao'; bundled rigs: "),
        (["rig", str(CGSPEED), "--rig", "missing.toml"], "--rig: missing.toml: no such rig map"),
        (["rig", str(CGSPEED), "--rig", "mixamo"], "rig map mixamo needs nodes it lacks: "),
        (["keyposes", "--rig", "cc_base"], "rig map cc_base needs nodes it lacks: "),
        (["run", "--rig", "nao", "--out", "never"], "--rig: unknown rig 'nao'"),
    ],
)
def test_rig_errors_are_one_line_exit_2(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and words in err and err.count("\n") == 1
    assert not (tmp_path / "never").exists()


@pytest.mark.slow  # a long run (see README: the slow set)
def test_keyposes_with_rig_reads_a_mixamo_file_as_mixamo(tmp_path, capsys):
    clip = bv.rename(bv.end_site_to_joint(bv.read(CGSPEED), "Head", "HeadTop_End"),
                     {"LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2"},
                     "mixamorig:")  # fmt: skip
    path = bv.write(clip, tmp_path / "samba.bvh")
    tables = []
    for rig in (None, "mixamo", "auto"):
        out = tmp_path / f"{rig}.json"
        options = [] if rig is None else ["--rig", rig]
        assert main(["keyposes", "--mocap", str(path), "--bpm", "90", *options,
                     "--json", str(out)]) == 0  # fmt: skip
        tables.append(json.loads(out.read_text())["keyposes"])
    # detected = asked for; the automatic map differs only in MSP, which NAO lacks
    assert tables[0] == tables[1]
    adapted = [[row["adapted"]["total"] for row in t] for t in tables]
    np.testing.assert_allclose(adapted[2], adapted[1], rtol=1e-9)


def test_the_rig_is_part_of_a_runs_recorded_inputs():
    inputs = DanceInputs(mocap=default_clip(), rig="daz_cmu")
    record = inputs_record(inputs, ["mujoco"], ["kinematic"])
    assert record["rig"] == "daz_cmu"
    assert inputs_record(DanceInputs(mocap=default_clip()), [], [])["rig"] is None
    # a map file is recorded by content, so a sweep reruns a case whose map changed
    own = RIG_DIR / "daz_cmu.toml"
    record = inputs_record(DanceInputs(mocap=default_clip(), rig=str(own)), [], [])
    assert record["rig"]["name"] == "daz_cmu.toml" and len(record["rig"]["sha256"]) == 64


def test_sweep_clip_tables_take_a_rig_and_the_command_line_gives_the_rest(tmp_path):
    own = tmp_path / "maps" / "mine.toml"
    own.parent.mkdir()
    own.write_text((RIG_DIR / "daz_cmu.toml").read_text())
    config = tmp_path / "sweep.toml"
    config.write_text(f'clips = [{{path = "{CGSPEED}", rig = "cgspeed_mb"}},\n'
                      f'         {{path = "{default_clip()}", rig = "maps/mine.toml"}},\n'
                      f'         "{DATA / "cmu_daz_05_20_modern_dance.bvh"}"]\n')  # fmt: skip
    args = build_parser().parse_args(["sweep", "--config", str(config), "--rig", "auto"])
    rigs = [clip.rig for clip in sweep_definition(args).clips]
    assert rigs == ["cgspeed_mb", str(own.resolve()), "auto"]
    config.write_text(f'clips = [{{path = "{CGSPEED}", rig = 3}}]\n')
    with pytest.raises(DanceBenchError, match=r"clips\[0\]\.rig: expected a rig name"):
        sweep_definition(build_parser().parse_args(["sweep", "--config", str(config)]))
    config.write_text(f'clips = [{{path = "{CGSPEED}", rig = "nao"}}]\n')
    with pytest.raises(DanceBenchError, match=r"clip cmu_cgspeed_05_20_modern_dance.bvh: "
                       r"--rig: unknown rig 'nao'"):  # fmt: skip
        sweep_definition(build_parser().parse_args(["sweep", "--config", str(config)]))
