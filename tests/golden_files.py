"""Run folders and baselines made from hand-made metrics documents, for the tests of
``dancebench check`` and ``baseline`` that need no engine."""

from __future__ import annotations

import json

from dancebench.cli import main


def run_folder(tmp_path, name: str, document: dict):
    """A folder ``name`` under ``tmp_path`` holding ``document`` as its metrics.json."""
    folder = tmp_path / name
    folder.mkdir()
    (folder / "metrics.json").write_text(json.dumps(document))
    return folder


def baseline_of(tmp_path, document: dict):
    """The baseline file ``dancebench baseline --run`` writes of ``document``."""
    out = tmp_path / "baseline.json"
    assert main(["baseline", "--run", str(run_folder(tmp_path, "golden", document)),
                 "--out", str(out)]) == 0  # fmt: skip
    return out
