"""Valid dances the bundle does not contain must give a result (issue 12, items 1 and 2)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dancebench import backends
from dancebench.backends.mujoco_ import MuJoCoBackend
from dancebench.backends.replay import SETTLE_S, play
from dancebench.common.balance import smooth
from dancebench.data import clips
from dancebench.measures.recording import measures
from dancebench.robots.nao import JOINT_NAMES
from dancebench.run import benchmark
from dancebench.run.benchmark import run_benchmark
from dancebench.run.pipeline import DanceInputs

SHORT = next(c for c in clips() if "05_03" in c.name)


def _reference_smooth(values: np.ndarray, window: int) -> np.ndarray:
    """A centred moving average over the frames that exist and are finite, by hand:
    frame k averages frames k - (window - 1) + (window - 1) // 2 ... k + (window - 1) // 2."""
    values = np.asarray(values, dtype=float)
    out = np.full(values.shape, np.nan)
    after = (window - 1) // 2
    before = window - 1 - after
    for k in range(len(values)):
        chunk = values[max(0, k - before) : k + after + 1]
        for column in np.ndindex(values.shape[1:]):
            seen = chunk[(slice(None), *column)]
            seen = seen[np.isfinite(seen)]
            if len(seen):
                out[(k, *column)] = seen.mean()
    return out


@pytest.mark.parametrize("length", [1, 2, 3, 4, 7, 30])
@pytest.mark.parametrize("window", [1, 2, 3, 4, 30])
def test_smooth_keeps_every_frame_for_any_signal_length(length, window):
    rng = np.random.default_rng(length * 100 + window)
    values = rng.normal(size=(length, 2, 3))
    values[rng.random(values.shape) < 0.2] = np.nan
    out = smooth(values, window)
    assert out.shape == values.shape
    np.testing.assert_allclose(out, _reference_smooth(values, window), rtol=1e-12, atol=1e-12)


class _ToppledMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend whose torso is thrown onto its back just after the dance starts:
    the robot has fallen by its second sample."""

    name = "toppled"

    def _step(self, n):
        super()._step(n)
        if self.time > SETTLE_S + 0.005:
            half = np.pi / 4  # 90 degrees about x
            self._data.qpos[3:7] = (np.cos(half), np.sin(half), 0.0, 0.0)


def test_balance_measures_of_a_robot_that_falls_at_once():
    times = np.arange(0.0, 1.0, 0.01)
    q = np.zeros((len(times), len(JOINT_NAMES)))
    with _ToppledMuJoCo() as engine:
        recording = play(engine, times, q, "dynamic")
    assert recording.error is None
    balance = measures(recording)["balance"]
    assert balance["fell"] is True
    assert 0.0 < balance["fall_time_s"] <= 0.02


@pytest.mark.slow  # a long run: in the slow set CI runs once
@pytest.mark.parametrize("jobs", [1, 2])
def test_a_robot_that_falls_at_once_keeps_both_modes(monkeypatch, jobs):
    monkeypatch.setitem(backends._classes, "toppled", _ToppledMuJoCo)
    result = run_benchmark(DanceInputs(SHORT), ["toppled", "mujoco"], jobs=jobs)
    per = result.metrics["backends"]["toppled"]
    assert per["status"] == "ok", per["reason"]
    assert per["dynamic"]["balance"]["fell"] is True
    assert per["kinematic"]["frames"] == len(result.series["times"])


@pytest.mark.slow  # a long run: in the slow set CI runs once
@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failure_in_one_mode_keeps_the_other_modes_results(monkeypatch, jobs):
    real = benchmark.measures

    def failing_dynamic(recording, *schedule):
        if recording.mode == "dynamic":
            raise ValueError("injected measures failure")
        return real(recording, *schedule)

    monkeypatch.setattr(benchmark, "measures", failing_dynamic)
    result = run_benchmark(DanceInputs(SHORT), ["mujoco", "pybullet"], jobs=jobs)
    for name in ("mujoco", "pybullet"):
        per = result.metrics["backends"][name]
        assert per["status"] == "failed"
        assert "dynamic" in per["reason"] and "injected measures failure" in per["reason"]
        assert per["kinematic"]["frames"] == len(result.series["times"])
        assert "dynamic" not in per
        assert f"{name}.kinematic.q" in result.series


def _reference_normal_forces(model, data) -> np.ndarray:
    force = np.zeros(6)
    out = []
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        out.append(force[0])
    return np.array(out)


def test_mujoco_sample_reads_excluded_floor_contacts():
    """A sole corner exactly on the floor is a contact MuJoCo excludes (in the gap, no
    constraint rows, efc_address -1); the kinematic replay stands every pose like that."""
    rng = np.random.default_rng(12)
    excluded = 0
    with backends.make("mujoco") as engine:
        model, data = engine._model, engine._data
        for _ in range(120):
            engine.reset({"LAnkleRoll": rng.uniform(-0.3, 0.3),
                          "LAnklePitch": rng.uniform(-0.5, 0.5),
                          "RKneePitch": rng.uniform(0.0, 1.0)})  # fmt: skip
            excluded += int((data.contact.efc_address[: data.ncon] < 0).any())
            sample = engine.sample()
            reference = _reference_normal_forces(model, data)
            np.testing.assert_allclose(sample.contact_forces, reference, atol=1e-9)
    assert excluded > 0  # the case the test is about did occur


def test_mujoco_kinematic_replay_of_a_time_warped_dance():
    """The issue's reproduction: 05_03 on a 100 BPM grid shifted by -5 s."""
    from dancebench.run.pipeline import MeterOptions

    inputs = DanceInputs(SHORT, meter=MeterOptions(bpm=100, offset_s=-5))
    result = run_benchmark(inputs, ["mujoco"], ("kinematic",))
    per = result.metrics["backends"]["mujoco"]
    assert per["status"] == "ok", per["reason"]


@pytest.mark.slow  # a whole run (7 s): in the slow set, which CI runs once
def test_run_exits_1_when_a_backend_failed(tmp_path, monkeypatch, capsys):
    from engine_faults import CrashingMuJoCo

    from dancebench.cli import main

    monkeypatch.setitem(backends._classes, "mujoco", CrashingMuJoCo)
    out = tmp_path / "run"
    assert main(["run", "--mocap", str(SHORT), "--backends", "mujoco", "--mode", "dynamic",
                 "--out", str(out), "--quiet", "--jobs", "1"]) == 1  # fmt: skip
    assert "simulated engine crash" in capsys.readouterr().out
    assert (out / "metrics.json").is_file()  # the results are written all the same
