"""`--bpm-range` and `--meter-from` (issue 23): the tempo a user knows, and a partner's meter.

Checked through the CLI (what a user types) and on the bundled salsa partners, two separate
captures of one couple dance: the follow's meter laid over the lead's clip must be the meter
estimated from the follow, and the lead's own estimate must agree with it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dancebench.cli import main
from dancebench.common.errors import DanceBenchError
from dancebench.data import DATA_DIR
from dancebench.meter.beat_level import relation
from dancebench.meter.tempo import estimate_meter, meter_from_clip
from dancebench.mocap.load import load_motion
from dancebench.run.inputs import parse_bpm_range

LEAD = DATA_DIR / "cmu_60_05_salsa_lead.bvh"
FOLLOW = DATA_DIR / "cmu_61_05_salsa_follow.bvh"


def keyposes_meter(tmp_path, *options) -> dict:
    out = tmp_path / "table.json"
    assert main(["keyposes", "--dance", "paper", *options, "--json", str(out),
                 "--overwrite"]) == 0  # fmt: skip
    return json.loads(out.read_text())["meter"]


def test_the_partners_estimated_independently_agree_within_3_percent():
    lead = estimate_meter(load_motion(LEAD, trim_frames="auto"))
    follow = estimate_meter(load_motion(FOLLOW, trim_frames="auto"))
    assert lead.bpm == pytest.approx(follow.bpm, rel=0.03)
    assert min(lead.confidence, follow.confidence) >= 0.5


def test_meter_from_a_partner_is_the_partners_meter_over_this_clip(tmp_path, capsys):
    follow = estimate_meter(load_motion(FOLLOW, trim_frames="auto"))
    meter = keyposes_meter(tmp_path, "--meter-from", str(FOLLOW), "--mocap", str(LEAD))
    capsys.readouterr()
    assert meter["source"] == "clip" and meter["from_clip"] == str(FOLLOW)
    assert meter["bpm"] == pytest.approx(follow.bpm, rel=1e-12)
    assert meter["confidence"] == pytest.approx(follow.confidence, rel=1e-12)
    # the follow's own beats, wherever both clips have frames (one time origin)
    lead = load_motion(LEAD, trim_frames="auto")
    beats = np.asarray(meter["beat_times"])
    assert beats[0] >= lead.times[0] - 1e-9 and beats[-1] <= lead.times[-1] + 1e-9
    shared = follow.beat_times[(follow.beat_times >= beats[0] - 1e-9)
                               & (follow.beat_times <= beats[-1] + 1e-9)]  # fmt: skip
    np.testing.assert_allclose(beats[: shared.size], shared, atol=1e-9)
    assert [c["bpm"] for c in meter["candidates"]] == [c.bpm for c in follow.candidates]
    direct = meter_from_clip(load_motion(FOLLOW, trim_frames="auto"), lead)
    np.testing.assert_allclose(direct.beat_times, beats, atol=1e-12)


def test_a_bpm_range_moves_the_estimate_to_the_level_inside_it(tmp_path, capsys):
    free = keyposes_meter(tmp_path)
    slow = keyposes_meter(tmp_path, "--bpm-range", "60-120")
    capsys.readouterr()
    assert not 60 <= free["bpm"] <= 120  # the lead's estimate: its beat, 166 bpm
    assert 60 <= slow["bpm"] <= 120
    assert relation(slow["bpm"], free["bpm"]) in ("1/2", "2/3", "3/4")
    assert all(60 <= c["bpm"] <= 120 for c in slow["candidates"])
    # the candidates carry their evidence, named as documented
    first = slow["candidates"][0]
    assert set(first) == {"bpm", "probability", "score", "relation", "made_from", "evidence"}
    assert first["relation"] == "1" and "landing_lock" in first["evidence"]
    assert sum(c["probability"] for c in slow["candidates"]) <= 1 + 1e-12


@pytest.mark.parametrize("text", ["fast", "120", "200-100", "0-100", "-5-100", "nan-200",
                                  "60-2000"])  # fmt: skip
def test_a_bad_bpm_range_is_refused(text):
    with pytest.raises(DanceBenchError, match="--bpm-range"):
        parse_bpm_range(text)


@pytest.mark.parametrize(
    "options, message",
    [
        (["--bpm-range", "200-100"], "--bpm-range"),
        (["--bpm-range", "60-120", "--bpm", "100"], "--bpm-range"),
        (["--meter-from", "/no/such/partner.bvh"], "partner.bvh"),
        (["--meter-from", str(FOLLOW), "--bpm", "100"], "not allowed with"),
    ],
)
def test_meter_option_errors_are_one_line_and_write_nothing(tmp_path, capsys, options, message):
    out = tmp_path / "table.json"
    try:
        status = main(["keyposes", *options, "--json", str(out)])
    except SystemExit as exit_:  # argparse's own refusals (exclusive options)
        status = exit_.code
    assert status == 2
    error = capsys.readouterr().err
    assert error.startswith("dancebench: error:") and message in error, error
    assert error.count("\n") == 1
    assert not out.exists()


def test_a_malformed_partner_clip_is_named(tmp_path, capsys):
    bad = tmp_path / "partner.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    out = tmp_path / "table.json"
    assert main(["keyposes", "--meter-from", str(bad), "--json", str(out)]) == 2
    error = capsys.readouterr().err
    assert "--meter-from" in error and "partner.bvh" in error and error.count("\n") == 1
    assert not out.exists()


def test_a_sweep_takes_both_options_from_the_command_line_and_its_toml(tmp_path):
    from dancebench.cli import build_parser
    from dancebench.sweep.config import sweep_definition

    def definition(*options):
        return sweep_definition(build_parser().parse_args(["sweep", *options]))

    toml = tmp_path / "sweep.toml"
    partner = tmp_path / "partner.bvh"
    partner.write_text(FOLLOW.read_text())
    toml.write_text('bpm_range = "60-120"\nclips = ["cmu_05_03_modern_dance_cc", '
                    '{path = "cmu_60_05_salsa_lead", meter_from = "partner.bvh"}]\n')  # fmt: skip
    first, second = definition("--config", str(toml), "--backends", "mujoco").clips
    assert first.meter.bpm_range == (60.0, 120.0) and first.meter.meter_from is None
    assert second.meter.meter_from == str(partner.resolve())
    cli = definition("--bpm-range", "150-220", "--clips", "cmu_60_05_salsa_lead").clips[0]
    assert cli.meter.bpm_range == (150.0, 220.0)
    toml.write_text('bpm_range = "fast"\n')
    with pytest.raises(DanceBenchError, match=r"sweep.toml: bpm_range: --bpm-range"):
        definition("--config", str(toml))
