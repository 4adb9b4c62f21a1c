"""A fallen robot is a result, not an engine failure (issue 27): an engine whose NAO has
fallen and then flails past the divergence speed reports "ok, fell at t", measured up to the
stop; one that stops while NAO is up has failed. Both on a real MuJoCo (a fault injected)."""

from __future__ import annotations

import pytest
from engine_faults import FlailingMuJoCo
from engines import require

from dancebench import backends
from dancebench.data import default_clip
from dancebench.report.verdict import backend_sentence
from dancebench.run.benchmark import run_benchmark
from dancebench.run.outcome import stopped_after_fall
from dancebench.run.pipeline import DanceInputs


def test_the_rule():
    fell = {"balance": {"fell": True, "fall_time_s": 0.4}}
    up = {"balance": {"fell": False, "fall_time_s": None}}
    assert stopped_after_fall(None, fell, 1.0) is None  # did not stop early
    assert stopped_after_fall("x at 296 rad/s", up, 1.0) is None  # stopped while up: failed
    assert stopped_after_fall("x at 296 rad/s", {}, 1.0) is None  # kinematic: no balance
    assert stopped_after_fall("x at 296 rad/s", fell, 0.8) == {"at_s": 0.8,
                                                              "reason": "x at 296 rad/s"}


@pytest.fixture
def flailing(monkeypatch):
    require("mujoco")
    monkeypatch.setitem(backends._classes, "flailing", FlailingMuJoCo)
    return FlailingMuJoCo


def paper_dance():
    # the paper's method as printed makes NAO fall at once
    return run_benchmark(DanceInputs(mocap=default_clip(), dance="paper"), ["flailing"],
                         ["dynamic"]).metrics  # fmt: skip


def test_an_engine_that_stops_after_the_fall_is_ok(flailing):
    metrics = paper_dance()
    result = metrics["backends"]["flailing"]
    assert result["status"] == "ok", result.get("reason")
    dynamic = result["dynamic"]
    balance = dynamic["balance"]
    assert balance["fell"] and balance["fall_time_s"] is not None
    assert "296 rad/s" in dynamic["stop_reason"]
    assert dynamic["stopped_after_fall_s"] >= balance["fall_time_s"]
    words = backend_sentence("flailing", result, 14.0)
    assert "falls at" in words and "not an engine failure" in words


def test_an_engine_that_stops_while_nao_is_up_has_failed(flailing, monkeypatch):
    monkeypatch.setattr(FlailingMuJoCo, "below", 10.0)  # "diverges" 0.05 s in, standing
    result = paper_dance()["backends"]["flailing"]
    assert result["status"] == "failed" and "296 rad/s" in result["reason"]
