"""`dancebench run`, `baseline` and `check` end to end on real clips and real engines."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from engine_faults import CrashingMuJoCo

from dancebench import backends
from dancebench.backends.mujoco_ import MuJoCoBackend
from dancebench.cli import main
from dancebench.data import clips, default_clip
from dancebench.report.results_folder import without_timings
from dancebench.run.benchmark import run_benchmark
from dancebench.run.pipeline import DanceInputs

SHORT = next(c for c in clips() if "05_03" in c.name)  # 3.6 s of modern dance
AVAILABLE = [n for n, reason in backends.available().items() if reason is None]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "dancebench", *args], capture_output=True,
                          text=True)  # fmt: skip


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "short"
    assert main(["run", "--mocap", str(SHORT), "--out", str(out), "--quiet"]) == 0
    return out


def test_results_folder_has_everything(short_run):
    names = {p.name for p in short_run.iterdir()}
    assert {"metrics.json", "metrics.csv", "trajectory.csv", "naoqi.json", "play_on_nao.py",
            "series.npz"} <= names  # fmt: skip
    metrics = json.loads((short_run / "metrics.json").read_text())
    assert metrics["inputs"]["mocap"]["name"] == SHORT.name
    assert len(metrics["inputs"]["mocap"]["sha256"]) == 64
    assert metrics["meter"]["source"] == "estimated"
    for name in AVAILABLE:
        result = metrics["backends"][name]
        assert result["status"] in ("ok", "failed"), result
        assert {"kinematic", "dynamic"} <= set(result)
        assert metrics["fairness"]["backends"][name]["timestep_s"] == 0.001
    assert len(metrics["keyposes"]) == 8
    header = (short_run / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and len(header) == 27


def test_naoqi_export_is_playable(short_run):
    dance = json.loads((short_run / "naoqi.json").read_text())
    assert "RHipYawPitch" not in dance["names"] and "LHipYawPitch" in dance["names"]
    assert len(dance["names"]) == len(dance["angleLists"]) == len(dance["timeLists"]) == 25
    for times, angles in zip(dance["timeLists"], dance["angleLists"], strict=True):
        assert len(times) == len(angles) and times[0] > 0
        assert (np.diff(times) > 0).all()  # angleInterpolation needs rising times
    compile((short_run / "play_on_nao.py").read_text(), "play_on_nao.py", "exec")


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_same_inputs_and_seed_give_identical_metrics(short_run, tmp_path):
    again = tmp_path / "again"
    assert main(["run", "--mocap", str(SHORT), "--out", str(again), "--quiet"]) == 0
    first = json.loads((short_run / "metrics.json").read_text())
    second = json.loads((again / "metrics.json").read_text())
    assert json.dumps(without_timings(first)) == json.dumps(without_timings(second))
    assert (short_run / "trajectory.csv").read_bytes() == (again / "trajectory.csv").read_bytes()


def test_kinematic_mode_engines_agree_on_the_salsa():
    # the paper's dance: it self-collides, so the engines have collisions to agree on
    result = run_benchmark(DanceInputs(default_clip(), dance="paper"), AVAILABLE, ("kinematic",))
    agreement = result.metrics["agreement"]["kinematic"]
    assert agreement["agree"], agreement["disagreements"]
    blocks = [result.metrics["backends"][n]["kinematic"] for n in AVAILABLE]
    totals = [b["pose"]["eq16_mean_mm"]["total"] for b in blocks]
    assert max(totals) - min(totals) <= 0.01
    assert len({json.dumps(b["self_collisions"]["pairs"]) for b in blocks}) == 1
    assert len({b["self_collisions"]["frames"] for b in blocks}) == 1
    assert len({json.dumps(b["limits_commanded"]) for b in blocks}) == 1
    assert blocks[0]["self_collisions"]["frames"] > 0  # the salsa does self-collide


class _DivergingMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend whose state blows up half a second into the dance."""

    name = "diverging"

    def _step(self, n):
        if self.time > 0.9:
            self._data.qvel[6:] = 1e6
        super()._step(n)


def test_a_failing_backend_is_recorded_and_the_others_complete(monkeypatch):
    monkeypatch.setitem(backends._classes, "crashing", CrashingMuJoCo)
    monkeypatch.setitem(backends._classes, "diverging", _DivergingMuJoCo)
    result = run_benchmark(DanceInputs(SHORT), ["crashing", "mujoco", "diverging"],
                           ("dynamic",))  # fmt: skip
    per = result.metrics["backends"]
    assert per["crashing"]["status"] == "failed"
    assert "simulated engine crash" in per["crashing"]["reason"]
    assert per["diverging"]["status"] == "failed"
    assert "diverging" in per["diverging"]["reason"]
    assert per["mujoco"]["status"] == "ok"
    mujoco, ticks = per["mujoco"]["dynamic"], len(result.series["times"])
    # the whole dance, or up to 1 s after a fall (this clip falls at once)
    stopped = mujoco["stopped_after_fall_s"]
    assert mujoco["frames"] == (ticks if stopped is None else round(stopped * 100) + 1)
    assert per["crashing"]["dynamic"]["frames"] < ticks


class _KilledMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend whose process is killed half a second into the dance."""

    name = "killed"

    def _step(self, n):
        if self.time > 0.9:
            os.kill(os.getpid(), signal.SIGKILL)
        super()._step(n)


@pytest.mark.slow  # a long run (see README: the slow set)
def test_engines_in_processes_give_the_same_numbers_and_survive_a_crash(monkeypatch):
    monkeypatch.setitem(backends._classes, "killed", _KilledMuJoCo)
    names = [*AVAILABLE, "killed"]
    parallel = run_benchmark(DanceInputs(SHORT), names, jobs=2)
    sequential = run_benchmark(DanceInputs(SHORT), AVAILABLE, jobs=1)
    assert parallel.metrics["backends"]["killed"]["status"] == "failed"
    assert "died" in parallel.metrics["backends"]["killed"]["reason"]
    for name in AVAILABLE:
        assert json.dumps(parallel.metrics["backends"][name]) == json.dumps(
            sequential.metrics["backends"][name]
        )
        np.testing.assert_array_equal(parallel.series[f"{name}.dynamic.q"],
                                      sequential.series[f"{name}.dynamic.q"])  # fmt: skip


def test_an_unavailable_backend_is_reported(monkeypatch):
    monkeypatch.delitem(backends._classes, "dart", raising=False)
    monkeypatch.setitem(backends.unavailable, "dart", "ImportError: no dartpy here")
    result = run_benchmark(DanceInputs(SHORT), ["dart", "mujoco"], ("kinematic",))
    assert result.metrics["backends"]["dart"]["status"] == "unavailable"
    assert "pip install 'dancebench[dart]'" in result.metrics["backends"]["dart"]["reason"]
    assert result.metrics["backends"]["mujoco"]["status"] == "ok"


@pytest.mark.parametrize(
    "args, words",
    [
        (["--backends", "gazebo"], "gazebo"),
        (["--mocap", "/no/such.bvh"], "/no/such.bvh"),
        (["--bpm", "-90"], "--bpm"),
        (["--bpm", "1e9"], "--bpm"),
        (["--fps", "0"], "--fps"),
        (["--seed", "-1"], "--seed"),
        (["--jobs", "0"], "--jobs"),
        (["--mode", "x"], "--mode"),
        (["--seed", "abc"], "--seed"),
        (["--beats", "/no/beats.txt"], "/no/beats.txt"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, words):
    out = tmp_path / "out"
    result = cli("run", *args, "--out", str(out), "--quiet")
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and words in result.stderr
    assert not out.exists()


def test_malformed_bvh_and_beat_file(tmp_path):
    bvh = tmp_path / "broken.bvh"
    bvh.write_text(SHORT.read_text()[:5000])  # truncated inside the hierarchy
    beats = tmp_path / "beats.txt"
    beats.write_text("0.5\n0.2\n")
    for args, name in ((["--mocap", str(bvh)], "broken.bvh"),
                       (["--mocap", str(SHORT), "--beats", str(beats)], "beats.txt")):
        out = tmp_path / f"out-{name}"
        result = cli("run", *args, "--out", str(out), "--quiet")
        assert result.returncode == 2 and name in result.stderr, result.stderr
        assert result.stderr.count("\n") == 1
        assert not out.exists()


@pytest.mark.slow  # a long run (see README: the slow set)
def test_a_killed_run_leaves_no_complete_looking_folder(tmp_path):
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "dancebench", "run", "--out", str(out)],
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    for line in process.stderr:  # wait until the engines are running, then kill it
        if "dynamic" in line:
            break
    time.sleep(0.5)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert not (out / "metrics.json").exists()
    leftovers = list(out.iterdir()) if out.exists() else []
    assert all(not p.name.endswith(".json") for p in leftovers), leftovers


def test_check_passes_on_its_own_baseline_and_fails_on_a_better_one(short_run, tmp_path):
    own = tmp_path / "baseline.json"
    assert main(["baseline", "--run", str(short_run), "--out", str(own)]) == 0
    assert main(["check", "--baseline", str(own), "--run", str(short_run)]) == 0
    document = json.loads(own.read_text())
    for entry in document["measures"].values():  # 10 % better than what the run did
        if entry["better"] == "lower" and isinstance(entry["value"], int | float):
            entry["value"] *= 0.9
        elif entry["better"] == "higher":
            entry["value"] *= 1.1
    better = tmp_path / "better.json"
    better.write_text(json.dumps(document))
    result = cli("check", "--baseline", str(better), "--run", str(short_run))
    assert result.returncode == 1
    assert "regressed" in result.stdout and "keyposes.adapted.total_mean_mm" in result.stdout


def test_an_unwritable_out_is_refused_before_any_work(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    started = time.perf_counter()
    result = cli("run", "--out", str(a_file), "--quiet")
    assert result.returncode == 2 and "is a file, not a folder" in result.stderr
    assert time.perf_counter() - started < 20  # refused up front, not after the engines ran
    result = cli("keyposes", "--json", str(tmp_path))
    assert result.returncode == 2 and "is a folder, not a file" in result.stderr
    assert result.stdout == ""


def test_check_refuses_a_baseline_with_a_bad_value(tmp_path, short_run):
    own = tmp_path / "baseline.json"
    assert main(["baseline", "--run", str(short_run), "--out", str(own)]) == 0
    document = json.loads(own.read_text())
    next(iter(document["measures"].values()))["value"] = "abc"
    own.write_text(json.dumps(document))
    result = cli("check", "--baseline", str(own), "--run", str(short_run))
    assert result.returncode == 2 and "finite number" in result.stderr, result.stderr


def test_check_refuses_a_broken_baseline(tmp_path, short_run):
    broken = tmp_path / "broken.json"
    broken.write_text('{"schema": 1}')
    result = cli("check", "--baseline", str(broken), "--run", str(short_run))
    assert result.returncode == 2 and "broken.json" in result.stderr


def test_series_match_the_metrics(short_run):
    series = np.load(short_run / "series.npz")
    metrics = json.loads((short_run / "metrics.json").read_text())
    assert series["q_commanded"].shape == (metrics["trajectory"]["samples"], 26)
