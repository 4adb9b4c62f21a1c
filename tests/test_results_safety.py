"""Never destroy a complete result; refuse what cannot be written, up front (issue 12, items 5,
6 and 10)."""

from __future__ import annotations

import errno
import json
import os
import stat
import tempfile
from pathlib import Path

import pytest

from dancebench import backends, report
from dancebench.cli import main
from dancebench.commands.run import default_out_dir
from dancebench.data import clips

SHORT = next(c for c in clips() if "05_03" in c.name)
QUICK = ["--mocap", str(SHORT), "--backends", "mujoco", "--mode", "kinematic", "--quiet"]


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
    return err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("safety") / "run"
    assert main(["run", *QUICK, "--out", str(out)]) == 0
    return out


def test_an_existing_result_is_refused_without_overwrite(finished, capsys):
    before = (finished / "metrics.json").read_bytes()
    assert main(["run", *QUICK, "--out", str(finished)]) == 2
    assert "--overwrite" in one_line_error(capsys)
    assert (finished / "metrics.json").read_bytes() == before


def test_a_users_files_are_refused_without_overwrite(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "trajectory.csv").write_text("my own\n")
    assert main(["run", *QUICK, "--out", str(mine)]) == 2
    one_line_error(capsys)
    assert [p.name for p in mine.iterdir()] == ["trajectory.csv"]
    assert (mine / "trajectory.csv").read_text() == "my own\n"


# the interrupt: a second whole overwrite (5 s), in the slow set, which CI runs once
@pytest.mark.parametrize("failure", [OSError(errno.ENOSPC, "No space left on device"),
                                     pytest.param(KeyboardInterrupt(),
                                                  marks=pytest.mark.slow)])  # fmt: skip
def test_a_failed_overwrite_keeps_the_old_result(finished, monkeypatch, failure, capsys):
    before = {p.name: p.read_bytes() for p in finished.iterdir() if p.is_file()}

    def fail(*args, **kwargs):
        raise failure

    monkeypatch.setattr(report, "write_report", fail)
    code = main(["run", *QUICK, "--out", str(finished), "--overwrite"])
    assert code == (2 if isinstance(failure, OSError) else 130)
    after = {p.name: p.read_bytes() for p in finished.iterdir() if p.is_file()}
    assert after == before
    assert leftovers(finished.parent) == []  # no partial folder left beside it
    capsys.readouterr()


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_overwrite_replaces_the_whole_folder(finished, tmp_path, capsys):
    import shutil

    from dancebench.common.atomic import register

    out = tmp_path / "again"
    shutil.copytree(finished, out)
    (out / "stale.txt").write_text("from before\n")  # a file an earlier dancebench wrote
    register(out, ["stale.txt"])
    (out / "metrics.json").write_text("{}\n")
    assert main(["run", *QUICK, "--out", str(out), "--overwrite"]) == 0
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "metrics.json").read_text())["inputs"]["mocap"]["name"] == SHORT.name
    assert leftovers(tmp_path) == []
    capsys.readouterr()


def test_default_folders_of_runs_started_in_one_second_differ(tmp_path):
    first = default_out_dir(SHORT, 0, tmp_path)
    second = default_out_dir(SHORT, 0, tmp_path)
    assert first != second and first.is_dir() and second.is_dir()
    assert second.name.startswith(first.name)


def test_an_interrupted_default_run_leaves_no_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_report", interrupt)
    assert main(["run", *QUICK]) == 130
    assert capsys.readouterr().err == "dancebench: interrupted; nothing was written\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["fifo", "symlink", "device"])
@pytest.mark.parametrize("command", [
    ["export-robot", "--format", "urdf", "--out"],
    ["keyposes", "--mocap", str(SHORT), "--json"],
    ["baseline", "--out"],
])  # fmt: skip
def test_writers_refuse_what_is_not_a_regular_file(tmp_path, capsys, kind, command):
    if kind == "device":
        # A device node of our own (as root, a broken writer would replace /dev/full itself);
        # without the right to make one, /dev/full cannot be replaced either.
        target = tmp_path / "full"
        try:
            os.mknod(target, stat.S_IFCHR | 0o666, os.makedev(1, 7))
        except PermissionError:
            target = Path("/dev/full")
    elif kind == "fifo":
        target = tmp_path / "fifo"
        os.mkfifo(target)
    else:
        (tmp_path / "real.json").write_text("keep\n")
        target = tmp_path / "link"
        target.symlink_to(tmp_path / "real.json")
    mode = os.lstat(target).st_mode
    assert main([*command, str(target)]) == 2
    assert "not a regular file" in one_line_error(capsys) or kind == "symlink"
    assert os.lstat(target).st_mode == mode
    if kind == "symlink":
        assert target.is_symlink() and (tmp_path / "real.json").read_text() == "keep\n"


@pytest.mark.parametrize("options", [["--out", ""], ["--mocap", ""], ["--out", " "]])
def test_empty_paths_are_refused(tmp_path, monkeypatch, capsys, options):
    monkeypatch.chdir(tmp_path)
    args = ["run", "--backends", "mujoco", "--mode", "kinematic", "--quiet", *options]
    assert main(args) == 2
    assert "is empty" in one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_out_is_refused_before_any_work(capsys, monkeypatch):
    import dancebench.run.benchmark as benchmark

    def no_work(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(benchmark, "run_benchmark", no_work)
    assert main(["run", *QUICK, "--out", "/proc/dancebench-results"]) == 2
    assert "cannot write under /proc" in one_line_error(capsys)


@pytest.mark.slow  # a long run (see README: the slow set)
def test_sweep_refuses_a_folder_of_another_sweep(tmp_path, capsys):
    out = tmp_path / "sweep"
    base = ["sweep", "--clips", SHORT.stem, "--mode", "kinematic", "--backends", "mujoco",
            "--out", str(out), "--quiet", "--workers", "1"]  # fmt: skip
    assert main([*base, "--seeds", "0"]) == 0
    before = (out / "sweep.json").read_bytes()
    assert main([*base, "--seeds", "0,1"]) == 2
    assert "different sweep" in one_line_error(capsys)
    assert (out / "sweep.json").read_bytes() == before
    assert main([*base, "--seeds", "0", "--retarget", "optimised"]) == 2
    one_line_error(capsys)
    assert main([*base, "--seeds", "0,1", "--overwrite"]) == 0
    assert json.loads((out / "sweep.json").read_text())["definition"]["seeds"] == [0, 1]
    capsys.readouterr()


def test_sweep_refuses_a_folder_that_is_not_a_sweep(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    assert main(["sweep", "--clips", SHORT.stem, "--mode", "kinematic", "--backends", "mujoco",
                 "--out", str(out), "--quiet"]) == 2  # fmt: skip
    assert "notes.txt" in one_line_error(capsys)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_engines_leave_no_urdf_in_the_temp_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for name in ("pybullet", "dart", "mujoco"):
        if backends.available()[name] is None:
            with backends.make(name) as engine:
                assert engine.total_mass() > 5.0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("dancebench-nao-")] == []
