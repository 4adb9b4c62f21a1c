"""A sweep counts a case whose backend failed as failed, and keeps its definition (issue 12)."""

from __future__ import annotations

import csv
import json

import pytest
from engine_faults import CrashingMuJoCo, InlinePool

from dancebench import backends
from dancebench.cli import main
from dancebench.sweep import run as sweep_run

SHORT = "cmu_05_03_modern_dance_cc"


@pytest.mark.slow  # a long run (see README: the slow set)
def test_a_case_whose_backend_failed_is_a_failed_case(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(backends._classes, "mujoco", CrashingMuJoCo)
    monkeypatch.setattr(sweep_run, "make_pool", lambda *a, **k: InlinePool())
    out = tmp_path / "sweep"
    options = ["sweep", "--clips", SHORT, "--seeds", "0-1", "--mode", "dynamic",
               "--backends", "mujoco", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(options) == 1
    printed = capsys.readouterr().out
    assert "2 failed" in printed and "0 ran" in printed
    with open(out / "summary.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    status = {r["case"]: r["value"] for r in rows if r["measure"] == "case.status"}
    assert status == {f"{SHORT}/seed0-var1": "failed", f"{SHORT}/seed1-var1": "failed"}
    errors = [r["value"] for r in rows if r["measure"] == "case.error"]
    assert len(errors) == 2 and all("simulated engine crash" in e for e in errors)
    markdown = (out / "summary.md").read_text()
    assert "2 failed" in markdown and "simulated engine crash" in markdown
    # the results the case did produce are kept, and a resume retries it
    metrics = json.loads((out / SHORT / "seed0-var1" / "metrics.json").read_text())
    assert metrics["backends"]["mujoco"]["status"] == "failed"
    assert main(options) == 1
    assert "2 failed" in capsys.readouterr().out
