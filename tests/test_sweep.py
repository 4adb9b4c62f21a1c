"""`dancebench sweep`: a case folder per dance, the summary, both executors giving the same
metrics, resume after a kill, failures recorded, and bad definitions refused up front.

The sweeps here use the two shortest bundled clips in kinematic mode (a case is ~1-3 s), and
one backend where the test is about the sweep machinery rather than the engines.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dancebench.cli import build_parser, main
from dancebench.report.results_folder import without_timings
from dancebench.sweep.case import case_state
from dancebench.sweep.config import sweep_definition
from dancebench.sweep.local import LocalPool
from dancebench.sweep.run import time_left

pytestmark = pytest.mark.slow  # the slow set: sweeps are many runs end to end

SHORT = "cmu_05_03_modern_dance_cc"  # 216 frames: the quickest case
PIROUETTE = "cmu_05_02_modern_dance_pirouette_cc"
# the paper's dance: its cases differ in what they violate, so the rankings have something to rank
SMALL_SWEEP = ["--clips", f"{SHORT},{PIROUETTE}", "--seeds", "0,1", "--mode", "kinematic",
               "--backends", "pybullet,mujoco,dart", "--dance", "paper"]  # fmt: skip
FOLDERS = [f"{clip}/seed{seed}-var1" for clip in (SHORT, PIROUETTE) for seed in (0, 1)]


def sweep(out: Path, *options: str) -> int:
    return main(["sweep", *options, "--out", str(out), "--quiet"])


def definition(*options: str):
    return sweep_definition(build_parser().parse_args(["sweep", *options]))


def case_metrics(out: Path, folders=FOLDERS) -> dict[str, dict]:
    return {f: without_timings(json.loads((out / f / "metrics.json").read_text())) for f in folders}


def summary_rows(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory) -> Path:
    """2 clips x 2 seeds x 3 backends, kinematic, on 2 local workers."""
    out = tmp_path_factory.mktemp("sweep") / "local"
    assert sweep(out, *SMALL_SWEEP, "--workers", "2") == 0
    return out


def test_one_run_folder_per_case_named_after_its_inputs(local_sweep):
    found = sorted(
        str(p.parent.relative_to(local_sweep)) for p in local_sweep.glob("*/*/metrics.json")
    )
    assert found == sorted(FOLDERS)
    for folder, metrics in case_metrics(local_sweep).items():
        clip, case = folder.split("/")
        assert metrics["inputs"]["mocap"]["name"] == f"{clip}.bvh"
        assert case == f"seed{metrics['inputs']['seed']}-var1"
        assert metrics["inputs"]["backends"] == ["pybullet", "mujoco", "dart"]
        assert metrics["inputs"]["modes"] == ["kinematic"]
        assert all(b["status"] == "ok" for b in metrics["backends"].values()), metrics["backends"]
        for name in ("trajectory.csv", "naoqi.json", "series.npz"):
            assert (local_sweep / folder / name).is_file()
    record = json.loads((local_sweep / "sweep.json").read_text())
    assert [c["folder"] for c in record["cases"]] == FOLDERS  # definition order


def test_summary_has_every_case_and_the_real_worst_ones(local_sweep):
    rows = summary_rows(local_sweep)
    status = {r["case"]: r["value"] for r in rows if r["measure"] == "case.status"}
    assert status == dict.fromkeys(FOLDERS, "finished")
    metrics = case_metrics(local_sweep)
    velocity = {f: m["backends"]["dart"]["kinematic"]["limits_reached"]["velocity_frames"]
                for f, m in metrics.items()}  # fmt: skip
    csv_velocity = {r["case"]: int(r["value"]) for r in rows if r["backend"] == "dart"
                    and r["measure"] == "limits_reached.velocity_frames"}  # fmt: skip
    assert csv_velocity == velocity
    assert len(set(velocity.values())) > 1, "the cases should differ, or the ranking says nothing"
    worst = max(velocity, key=velocity.get)
    markdown = (local_sweep / "summary.md").read_text()
    line = next(x for x in markdown.splitlines() if x.startswith("| frames past a velocity limit")
                and "](" in x)  # the worst-cases table  # fmt: skip
    dart_cell = line.split(" | ")[3]
    assert dart_cell.startswith(f"[{velocity[worst]}: {worst}]({worst}/")
    page = (local_sweep / "summary.html").read_text()
    assert page.count("<img ") == 2  # kinematic mode and the commanded trajectory
    for folder in FOLDERS:
        assert f'href="{folder}/' in page and f"]({folder}/" in markdown


def test_running_again_runs_nothing(local_sweep, capsys):
    stamps = {f: (local_sweep / f / "metrics.json").stat().st_mtime_ns for f in FOLDERS}
    assert main(["sweep", *SMALL_SWEEP, "--out", str(local_sweep)]) == 0
    assert "4 cases, 4 finished before (skipped); nothing to run" in capsys.readouterr().err
    assert {f: (local_sweep / f / "metrics.json").stat().st_mtime_ns for f in FOLDERS} == stamps


def test_a_changed_input_is_not_mistaken_for_finished(local_sweep, tmp_path):
    (case,) = definition("--clips", SHORT, "--seeds", "0", *SMALL_SWEEP[4:]).cases()
    assert case_state(local_sweep, case) == "finished"
    fewer = definition("--clips", SHORT, "--seeds", "0", "--mode", "kinematic",
                       "--backends", "mujoco").cases()[0]  # fmt: skip
    assert fewer.folder == case.folder and case_state(local_sweep, fewer) == "incomplete"
    edited = tmp_path / f"{SHORT}.bvh"  # same name, so same folder; one more byte
    edited.write_bytes(Path(case.inputs.mocap).read_bytes() + b"\n")
    (other,) = definition("--clips", str(edited), "--seeds", "0", *SMALL_SWEEP[4:]).cases()
    assert other.folder == case.folder and other.key != case.key
    assert case_state(local_sweep, other) == "incomplete"


@pytest.mark.slow  # a long run (see README: the slow set)
def test_a_case_playing_its_engines_in_processes_of_their_own_is_the_same(local_sweep, tmp_path):
    options = ["--clips", SHORT, "--seeds", "0", *SMALL_SWEEP[4:]]
    assert sweep(tmp_path / "jobs", *options, "--jobs", "3") == 0
    assert case_metrics(tmp_path / "jobs", FOLDERS[:1]) == case_metrics(local_sweep, FOLDERS[:1])


@pytest.mark.slow  # a long run (see README: the slow set)
def test_ray_and_the_local_pool_give_identical_metrics(local_sweep, tmp_path):
    ray = pytest.importorskip("ray")
    out = tmp_path / "ray"
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        assert sweep(out, *SMALL_SWEEP, "--executor", "ray") == 0
        metrics = case_metrics(out)
        # Resume on Ray too: only the case without its metrics.json runs again.
        (out / FOLDERS[1] / "metrics.json").unlink()
        stamps = {
            f: (out / f / "metrics.json").stat().st_mtime_ns for f in FOLDERS if f != FOLDERS[1]
        }
        assert sweep(out, *SMALL_SWEEP, "--executor", "ray") == 0
        assert {f: (out / f / "metrics.json").stat().st_mtime_ns for f in stamps} == stamps
        assert case_metrics(out) == metrics
        # A task whose worker dies is that task's failure, as in the local pool.
        from dancebench.sweep.ray_ import RayPool

        with RayPool() as pool:
            assert [r[1:] for r in pool.map_unordered(pow, [(2, 10)])] == [(1024, None)]
            ((index, value, error),) = pool.map_unordered(os.abort, [()])
            assert value is None and "Ray: " in error, error
    finally:
        ray.shutdown()
    assert metrics == case_metrics(local_sweep)
    assert (out / "summary.csv").read_bytes() == (local_sweep / "summary.csv").read_bytes()


@pytest.mark.slow  # a long run (see README: the slow set)
def test_a_killed_sweep_run_again_finishes_only_the_missing_cases(tmp_path, capsys):
    out = tmp_path / "killed"
    options = ["--clips", SHORT, "--seeds", "0-2", "--mode", "kinematic", "--backends", "mujoco"]
    folders = [f"{SHORT}/seed{k}-var1" for k in range(3)]
    command = [sys.executable, "-m", "dancebench", "sweep", *options, "--out", str(out),
               "--workers", "1", "--quiet"]  # fmt: skip
    # Its own session, so the kill takes the driver and its worker (one process group).
    driver = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not any((out / f / "metrics.json").exists() for f in folders):
        assert driver.poll() is None, driver.stderr.read().decode()
        assert time.monotonic() < deadline, "no case finished in 120 s"
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    driver.stderr.close()
    finished = {f: (out / f / "metrics.json").stat().st_mtime_ns for f in folders
                if (out / f / "metrics.json").exists()}  # fmt: skip
    assert 1 <= len(finished) < 3 and not (out / "summary.csv").exists()

    assert sweep(out, *options, "--workers", "1") == 0
    assert all((out / f / "metrics.json").exists() for f in folders)
    assert {f: (out / f / "metrics.json").stat().st_mtime_ns for f in finished} == finished
    rows = summary_rows(out)
    assert [r["value"] for r in rows if r["measure"] == "case.status"] == ["finished"] * 3


def test_a_failed_case_is_recorded_and_retried_and_the_others_go_on(tmp_path, capsys):
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nnonsense\n")
    out = tmp_path / "failed"
    options = ["--clips", f"{broken},{SHORT}", "--mode", "kinematic", "--backends", "mujoco"]
    assert sweep(out, *options, "--workers", "2") == 1
    error = json.loads((out / "broken/seed0-var1/error.json").read_text())
    assert error["error"].startswith("MocapFormatError: ") and "expected 'ROOT'" in error["error"]
    assert "Traceback" in error["traceback"]
    assert not (out / "broken/seed0-var1/metrics.json").exists()
    assert (out / f"{SHORT}/seed0-var1/metrics.json").exists()
    status = {r["case"]: r["value"] for r in summary_rows(out) if r["measure"] == "case.status"}
    assert status == {"broken/seed0-var1": "failed", f"{SHORT}/seed0-var1": "finished"}
    markdown = (out / "summary.md").read_text()
    assert "MocapFormatError" in markdown and "](broken/seed0-var1/error.json)" in markdown
    capsys.readouterr()

    assert main(["sweep", *options, "--out", str(out)]) == 1
    assert "1 finished before (skipped), 1 failed before (retried); running 1" in (
        capsys.readouterr().err
    )


def test_a_dead_worker_fails_its_own_task_and_is_replaced():
    with LocalPool(2) as pool:
        assert list(pool.map_unordered(os.abort, [()])) == [
            (0, None, "worker process died (killed by SIGABRT)")
        ]
        results = sorted(pool.map_unordered(int, [("7",), ("x",), ("9",)]))
    assert results[0] == (0, 7, None) and results[2] == (2, 9, None)
    assert results[1][:2] == (1, None) and results[1][2].startswith("ValueError: ")


def test_definition_from_a_toml_file_and_the_command_line(tmp_path):
    own = tmp_path / "mine" / "dance.bvh"
    own.parent.mkdir()
    own.write_bytes((Path(definition("--clips", SHORT).clips[0].mocap)).read_bytes())
    beats = tmp_path / "mine" / "dance.beats"
    beats.write_text("0.5 1\n1.0 2\n1.5 1\n")
    config = tmp_path / "sweep.toml"
    config.write_text(f"""
clips = ["{PIROUETTE}", {{path = "mine/dance.bvh", beats = "mine/dance.beats"}}]
seeds = [0, 1]
variability = [0.5, 1]
backends = ["mujoco"]
mode = "dynamic"
bpm = 120
""")
    swept = definition("--config", str(config), "--seeds", "4")
    assert [c.folder for c in swept.cases()] == [
        f"{PIROUETTE}/seed4-var0.5", f"{PIROUETTE}/seed4-var1", "dance/seed4-var0.5",
        "dance/seed4-var1"]  # fmt: skip
    pirouette, mine = swept.clips
    assert (pirouette.meter.bpm, pirouette.meter.beats) == (120.0, None)
    assert (mine.meter.bpm, mine.meter.beats) == (None, str(beats))  # its own source wins
    assert swept.backends == ("mujoco",) and swept.modes == ("dynamic",)
    assert definition("--config", str(config), "--bpm", "90").clips[0].meter.bpm == 90.0


@pytest.mark.parametrize(
    ("options", "toml", "message"),
    [
        (["--seeds", "-1"], None, "--seeds: seeds are whole numbers >= 0, got -1"),
        (["--seeds", "1.5"], None, "--seeds: '1.5' is not a seed"),
        (["--variability", "0.5,-1"], None, "--variability: variability must be a number >= 0"),
        (["--clips", "nope.bvh"], None, "--clips: nope.bvh: no such motion-capture file"),
        (["--backends", "ode"], None, "--backends: unknown backend 'ode'"),
        (["--backends", "mujoco,"], None, "--backends 'mujoco,': an empty name between commas"),
        (["--address", "auto"], None, "--address is for --executor ray"),
        (["--workers", "0"], None, "--workers must be at least 1"),
        (["--jobs", "0"], None, "--jobs must be at least 1"),
        (["--executor", "ray", "--jobs", "2"], None, "--jobs 2: more than one engine process"),
        (["--bpm", "-3"], None, "--bpm must be a finite positive number"),
        ([], "seed = [1]\n", "unknown key 'seed'"),
        ([], "seeds = ['a']\n", "seeds: seeds are whole numbers >= 0, got 'a'"),
        ([], "clips = [{bpm = 100}]\n", "clips[0].path: a clip table needs a path"),
        ([], "mode = 'fast'\n", "mode: expected one of kinematic, dynamic, both"),
        ([], "clips = [\n", "not valid TOML"),
    ],
)  # fmt: skip
def test_a_bad_definition_is_one_line_exit_2_and_nothing_written(
    tmp_path, capsys, options, toml, message
):
    if toml is None:
        options = ["--clips", SHORT, *options]
    else:
        (tmp_path / "bad.toml").write_text(toml)
        options = [*options, "--config", str(tmp_path / "bad.toml")]
    assert sweep(tmp_path / "out", *options) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error, error
    assert not (tmp_path / "out").exists()


def test_bad_files_are_refused_before_anything_runs(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    clip = Path(definition("--clips", SHORT).clips[0].mocap)
    for folder in ("a", "b"):
        (tmp_path / folder / "x.bvh").write_bytes(clip.read_bytes())
    assert sweep(tmp_path / "out", "--clips", f"{tmp_path}/a/x.bvh,{tmp_path}/b/x.bvh") == 2
    assert "would share the case folder 'x/seed0-var1'" in capsys.readouterr().err
    (tmp_path / "empty.beats").write_text("# no beats\n")
    assert sweep(tmp_path / "out", "--clips", SHORT, "--beats", str(tmp_path / "empty.beats")) == 2
    assert "empty.beats:1: empty beat file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_without_ray_the_ray_executor_says_how_to_install_it(tmp_path):
    # sys.modules["ray"] = None makes `import ray` fail as if it were not installed.
    code = (
        "import sys; sys.modules['ray'] = None; from dancebench.cli import main; "
        f"sys.exit(main(['sweep', '--executor', 'ray', '--out', {str(tmp_path / 'o')!r}]))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "pip install 'dancebench[ray]'" in done.stderr
    assert not (tmp_path / "o").exists()


def test_time_left_is_the_rate_so_far_times_the_cases_left():
    assert time_left(0, 8, 5.0) is None
    assert time_left(2, 8, 10.0) == pytest.approx(30.0)
    assert time_left(8, 8, 40.0) == 0.0


def test_retargeting_options_reach_every_case_from_the_cli_and_the_toml(tmp_path):
    """--retarget/--balance/--repair-collisions (or the TOML keys) decide each case's dance."""
    cli = definition("--clips", "cmu_05_03_modern_dance_cc.bvh", "--dance", "paper",
                     "--retarget", "optimised", "--balance")  # fmt: skip
    assert {(c.inputs.retarget, c.inputs.balance) for c in cli.cases()} == {("optimised", True)}
    toml = tmp_path / "sweep.toml"
    toml.write_text('clips = ["cmu_05_03_modern_dance_cc.bvh"]\nretarget = "optimised"\n'
                    'dance = "paper"\nrepair_collisions = true\n')  # fmt: skip
    from_toml = definition("--config", str(toml))
    assert {(c.inputs.retarget, c.inputs.repair_collisions) for c in from_toml.cases()} == {
        ("optimised", True)
    }
    assert cli.cases()[0].identity != definition("--clips", "cmu_05_03_modern_dance_cc.bvh"
                                                 ).cases()[0].identity  # fmt: skip
    toml.write_text('clips = ["cmu_05_03_modern_dance_cc.bvh"]\nbalance = "yes"\n')
    assert main(["sweep", "--config", str(toml), "--out", str(tmp_path / "x")]) == 2
    assert {c.inputs.dance for c in cli.cases()} == {"paper"}
    assert {c.inputs.dance for c in definition("--clips", "cmu_05_03_modern_dance_cc.bvh"
                                               ).cases()} == {"refined"}  # fmt: skip
    toml.write_text('clips = ["cmu_05_03_modern_dance_cc.bvh"]\ndance = "wild"\n')
    assert main(["sweep", "--config", str(toml), "--out", str(tmp_path / "x")]) == 2
    toml.write_text('clips = ["cmu_05_03_modern_dance_cc.bvh"]\nbalance = true\n')
    assert main(["sweep", "--config", str(toml), "--out", str(tmp_path / "x")]) == 2
