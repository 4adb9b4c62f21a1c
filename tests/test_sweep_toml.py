"""The sweep TOML accepts what the command line accepts (issue 27): `seeds = "0-3"` as
`--seeds 0-3`, and a top-level `rig` as `--rig` (a clip's own rig still wins)."""

from __future__ import annotations

import pytest

from dancebench.cli import build_parser
from dancebench.common.errors import DanceBenchError
from dancebench.sweep.config import sweep_definition


def definition(*options):
    return sweep_definition(build_parser().parse_args(["sweep", *options]))


def test_seeds_as_the_command_line_writes_them(tmp_path):
    toml = tmp_path / "sweep.toml"
    toml.write_text('seeds = "0-3,7"\nclips = ["cmu_05_03_modern_dance_cc"]\n')
    from_toml = definition("--config", str(toml))
    from_cli = definition("--seeds", "0-3,7", "--clips", "cmu_05_03_modern_dance_cc")
    assert list(from_toml.seeds) == list(from_cli.seeds) == [0, 1, 2, 3, 7]
    toml.write_text('seeds = "3-1"\n')
    with pytest.raises(DanceBenchError, match=r"sweep.toml: seeds: empty range"):
        definition("--config", str(toml))


def test_a_top_level_rig_applies_to_every_clip_that_names_none(tmp_path):
    toml = tmp_path / "sweep.toml"
    toml.write_text('rig = "auto"\nclips = ["cmu_05_03_modern_dance_cc", '
                    '{path = "cmu_60_05_salsa_lead", rig = "daz_cmu"}]\n')  # fmt: skip
    plain, own = definition("--config", str(toml)).clips
    assert plain.rig == "auto" and own.rig == "daz_cmu"
    # --rig replaces the TOML's top level, not a clip's own
    plain, own = definition("--config", str(toml), "--rig", "cc_base").clips
    assert plain.rig == "cc_base" and own.rig == "daz_cmu"
    toml.write_text("rig = 3\n")
    with pytest.raises(DanceBenchError, match=r"sweep.toml: rig: expected a rig name"):
        definition("--config", str(toml))
