"""The sweep TOML accepts what the command line accepts (issue 27): `seeds = "0-3"` as
`--seeds 0-3`, and a top-level `rig` as `--rig` (a clip's own rig still wins)."""

from __future__ import annotations

import json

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


def test_another_dance_or_rig_is_another_sweep(tmp_path):
    """A --dance paper sweep must not take a refined sweep's folder for its own (it would
    replace the complete cases one by one without --overwrite); the default dance and no
    rig leave the record as older sweep folders have it, so they still resume."""
    from dancebench.sweep.definition import same_definition

    clip = ("--clips", "cmu_05_03_modern_dance_cc.bvh")
    refined = definition(*clip).record()
    assert "dance" not in refined["clips"][0] and "rig" not in refined["clips"][0]
    for other in (("--dance", "paper"), ("--dance", "standing"), ("--rig", "auto")):
        assert not same_definition(refined, definition(*clip, *other).record()), other
    assert same_definition(refined, definition(*clip, "--dance", "refined").record())
    from dancebench.schemas import validate
    from dancebench.sweep.run import sweep_record

    for other in ((), ("--dance", "paper", "--rig", "auto")):  # sweep.json stays valid
        sweep = definition(*clip, *other)
        validate(sweep_record(sweep, sweep.cases()), "sweep_results")
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({"definition": refined}))  # a finished sweep
    from dancebench.sweep.run import check_same_sweep

    check_same_sweep(out, definition(*clip))  # the same sweep: resumed
    with pytest.raises(DanceBenchError, match="holds a different sweep"):
        check_same_sweep(out, definition(*clip, "--dance", "paper"))
