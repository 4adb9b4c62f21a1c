"""``--overwrite`` never deletes what dancebench did not write (issue 25).

Every writing command is pointed at real folders and files a user could have: a folder with
their files, a git repository, the working directory and its parent, a symlink to a user
folder, a results folder with a file the user added, a file that is not dancebench's, the home
folder. Each is refused with exit 2 and one line naming it, with and without ``--overwrite``,
and every byte there is the same afterwards (checksums of the whole tree). A real result (or
file) of dancebench's is still replaced with ``--overwrite``.

HOME is a temporary folder for the whole module: a regression cannot reach the real one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from dancebench.cli import main
from dancebench.common import ownership
from dancebench.common.atomic import folder_replacing, write_output
from dancebench.common.ownership import MARKER
from dancebench.data import clips

SHORT = next(c for c in clips() if "05_03" in c.name)
QUICK = ["--mocap", str(SHORT), "--backends", "mujoco", "--mode", "kinematic", "--quiet"]


@pytest.fixture(autouse=True)
def temporary_home(tmp_path_factory, monkeypatch) -> Path:
    home = tmp_path_factory.mktemp("home")
    (home / ".gitconfig").write_text("[user]\n\tname = Someone\n\temail = s@example.org\n")
    (home / "thesis.tex").write_text("\\chapter{One}\n")
    monkeypatch.setenv("HOME", str(home))
    return home


def tree_digest(path: Path) -> dict[str, str]:
    """Every file and link under ``path`` (or ``path`` itself) -> sha256 of its bytes (or the
    link's target)."""
    path = Path(path)
    if path.is_symlink():
        return {".": "link:" + os.readlink(path), **tree_digest(path.resolve())}
    if path.is_file():
        return {".": hashlib.sha256(path.read_bytes()).hexdigest()}
    out = {}
    for root, dirs, files in os.walk(path):
        for name in files + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
            full = Path(root) / name
            rel = full.relative_to(path).as_posix()
            out[rel] = ("link:" + os.readlink(full) if full.is_symlink()
                        else hashlib.sha256(full.read_bytes()).hexdigest())  # fmt: skip
    return out


def refused(capsys, argv: list[str], named: str) -> str:
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
    assert named in err, (named, err)
    return err


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("real") / "run"
    assert main(["run", *QUICK, "--out", str(out)]) == 0
    return out


@pytest.fixture
def user_places(tmp_path, run_dir) -> dict[str, Path]:
    """The places a user could point a writer at by mistake."""
    places = {}
    files = tmp_path / "files"
    (files / "notes").mkdir(parents=True)
    (files / "notes" / "ideas.md").write_text("mine\n")
    (files / ".hidden").write_text("also mine\n")
    places["user files"] = files
    hidden = tmp_path / "hidden_only"
    hidden.mkdir()
    (hidden / ".env").write_text("SECRET=1\n")
    places["hidden files"] = hidden
    repo = tmp_path / "repo"
    (repo / "thesis").mkdir(parents=True)
    (repo / "thesis" / "chapter1.tex").write_text("\\section{Intro}\n")
    if shutil.which("git"):
        env = {**os.environ, "GIT_AUTHOR_NAME": "a", "GIT_AUTHOR_EMAIL": "a@b",
               "GIT_COMMITTER_NAME": "a", "GIT_COMMITTER_EMAIL": "a@b"}  # fmt: skip
        subprocess.run(["git", "init", "-q"], cwd=repo, check=True, env=env)
        subprocess.run(["git", "add", "."], cwd=repo, check=True, env=env)
        subprocess.run(["git", "commit", "-qm", "one"], cwd=repo, check=True, env=env)
    else:  # a repository's layout, as far as a writer can tell
        (repo / ".git").mkdir()
        (repo / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    places["git repository"] = repo
    link = tmp_path / "link_to_files"
    link.symlink_to(files)
    places["symlink to a user folder"] = link
    extra = tmp_path / "result_plus_notebook"
    shutil.copytree(run_dir, extra)
    (extra / "analysis.ipynb").write_text("{}\n")
    places["result with a user file"] = extra
    forged = tmp_path / "result_plus_git"
    shutil.copytree(run_dir, forged)
    (forged / ".git").mkdir()
    marker = json.loads((forged / MARKER).read_text())
    (forged / MARKER).write_text(json.dumps({**marker, "files": marker["files"] + [".git"]}))
    places["result with .git listed in its marker"] = forged
    plain = tmp_path / "plain.json"
    plain.write_text('{"mine": true}\n')
    places["a file not dancebench's"] = plain
    return places


def writers(run_dir: Path) -> dict[str, list[str]]:
    """Each writing command, its output option last (the path follows)."""
    return {
        "run": ["run", *QUICK, "--out"],
        "sensitivity": ["sensitivity", "--mocap", str(SHORT), "--backends", "mujoco",
                        "--quiet", "--out"],
        "sweep": ["sweep", "--clips", SHORT.stem, "--seeds", "0", "--backends", "mujoco",
                  "--mode", "kinematic", "--quiet", "--out"],
        "baseline": ["baseline", "--run", str(run_dir), "--out"],
        "export-robot": ["export-robot", "--format", "urdf", "--out"],
        "keyposes": ["keyposes", "--mocap", str(SHORT), "--json"],
        "video": ["video", str(run_dir), "--size", "160x64", "--quiet", "--out"],
    }  # fmt: skip


COMMANDS = ("run", "sensitivity", "sweep", "baseline", "export-robot", "keyposes", "video")
PLACES = ("user files", "hidden files", "git repository", "symlink to a user folder",
          "result with a user file", "result with .git listed in its marker",
          "a file not dancebench's")  # fmt: skip


@pytest.mark.parametrize("overwrite", [False, True], ids=["plain", "overwrite"])
@pytest.mark.parametrize("command", COMMANDS)
def test_every_writer_refuses_every_user_place(command, overwrite, user_places, run_dir,
                                               tmp_path, capsys):  # fmt: skip
    before = {name: tree_digest(path) for name, path in user_places.items()}
    run_before = tree_digest(run_dir)
    for name in PLACES:
        target = user_places[name]
        argv = [*writers(run_dir)[command], str(target)]
        refused(capsys, argv + (["--overwrite"] if overwrite else []), str(target))
    after = {name: tree_digest(path) for name, path in user_places.items()}
    assert after == before
    assert tree_digest(run_dir) == run_before
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []


@pytest.mark.parametrize("command", ("run", "sensitivity", "sweep"))
@pytest.mark.parametrize("where", ["cwd", "parent of cwd", "home", "root", "symlink to home"])
def test_folder_writers_refuse_the_places_a_user_lives_in(command, where, run_dir, tmp_path,
                                                          monkeypatch, capsys,
                                                          temporary_home):  # fmt: skip
    work = tmp_path / "project" / "work"
    work.mkdir(parents=True)
    (work / "draft.txt").write_text("draft\n")
    monkeypatch.chdir(work)
    link = tmp_path / "home_link"
    link.symlink_to(temporary_home)
    target = {"cwd": ".", "parent of cwd": "..", "home": str(temporary_home), "root": "/",
              "symlink to home": str(link)}[where]  # fmt: skip
    watched = [tmp_path / "project", temporary_home]
    before = [tree_digest(p) for p in watched]
    for extra in ([], ["--overwrite"]):
        err = refused(capsys, [*writers(run_dir)[command], target, *extra], target)
        reason = {"cwd": "the working directory", "parent of cwd": "contains the working",
                  "home": "the home folder", "root": "the root folder",
                  "symlink to home": "the home folder"}[where]  # fmt: skip
        assert reason in err
    assert [tree_digest(p) for p in watched] == before


def test_a_mount_point_is_refused(run_dir, capsys):
    mounts = [m for m in ("/proc", "/sys", "/dev") if os.path.ismount(m)]
    assert mounts, "this machine has none of /proc, /sys, /dev mounted"
    refused(capsys, [*writers(run_dir)["run"], mounts[0], "--overwrite"], "a mount point")


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_a_real_result_is_still_replaced_with_overwrite(run_dir, tmp_path, capsys):
    out = tmp_path / "again"
    shutil.copytree(run_dir, out)
    (out / "metrics.json").write_text("{}\n")  # dancebench's file, whatever it holds
    refused(capsys, [*writers(run_dir)["run"], str(out)], "--overwrite")
    assert main([*writers(run_dir)["run"], str(out), "--overwrite"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["inputs"]["mocap"]["name"] == SHORT.name
    assert ownership.foreign_entry(out) is None
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    capsys.readouterr()


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_a_result_reached_through_a_symlink_is_written_through_it(run_dir, tmp_path, capsys):
    real = tmp_path / "real"
    shutil.copytree(run_dir, real)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert main([*writers(run_dir)["run"], str(link), "--overwrite"]) == 0
    assert link.is_symlink() and (real / "metrics.json").is_file()
    assert ownership.foreign_entry(real) is None
    capsys.readouterr()


# keyposes: a whole key-pose run (10 s): in the slow set, which CI runs once
@pytest.mark.parametrize("command", ("baseline", "export-robot",
                                     pytest.param("keyposes", marks=pytest.mark.slow)))
def test_a_file_of_dancebench_is_replaced_only_with_overwrite(command, run_dir, tmp_path,
                                                              capsys):  # fmt: skip
    out = tmp_path / "out.json"
    argv = [*writers(run_dir)[command], str(out)]
    assert main(argv) == 0
    capsys.readouterr()  # what the first write said (keyposes' warnings are on stderr)
    assert ownership.is_dancebench_file(out)
    first = out.read_bytes()
    refused(capsys, argv, "--overwrite")
    assert out.read_bytes() == first
    assert main([*argv, "--overwrite"]) == 0
    assert ownership.is_dancebench_file(out)
    capsys.readouterr()


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_a_video_rendered_into_a_run_stays_part_of_the_result(run_dir, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(run_dir, out)
    argv = ["video", str(out), "--size", "160x64", "--quiet"]
    assert main(argv) == 0
    video = out / "dance.mp4"
    assert ownership.is_dancebench_file(video)
    assert ownership.foreign_entry(out) is None  # listed in the run's marker
    refused(capsys, argv, "--overwrite")
    assert main([*argv, "--overwrite"]) == 0
    assert main([*writers(run_dir)["run"], str(out), "--overwrite"]) == 0  # still a result
    capsys.readouterr()


def test_an_mp4_that_is_not_dancebench_is_never_replaced(run_dir, tmp_path, capsys):
    out = tmp_path / "holiday.mp4"
    out.write_bytes(b"\x00\x00\x00\x18ftypisom" + bytes(64))  # an MP4's opening, no signature
    before = out.read_bytes()
    refused(capsys, [*writers(run_dir)["video"], str(out), "--overwrite"], str(out))
    assert out.read_bytes() == before


@pytest.mark.slow  # a long run: in the slow set CI runs once
def test_sweep_resumes_only_its_own_folder(run_dir, tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = [*writers(run_dir)["sweep"], str(out)]
    assert main(argv) == 0
    assert ownership.foreign_entry(out) is None  # root and case folders all listed
    assert main(argv) == 0  # resumed: nothing to run, still its own
    case = next(p for p in out.iterdir() if p.is_dir())
    (case / "my_notes.txt").write_text("notes\n")
    before = tree_digest(out)
    err = refused(capsys, [*argv, "--overwrite"], "my_notes.txt")
    assert str(out) in err
    assert tree_digest(out) == before
    capsys.readouterr()


def test_a_run_on_a_folder_another_run_has_reserved_is_refused(tmp_path, capsys):
    from dancebench.common.atomic import reserved_folder

    out = tmp_path / "busy"
    with reserved_folder(out, kind="run") as run_id:
        assert json.loads((out / MARKER).read_text())["state"] == "reserved"
        refused(capsys, ["run", *QUICK, "--out", str(out)], "another dancebench run")
        assert run_id
    assert out.is_dir()  # the block ended without a result: left to the caller
    capsys.readouterr()


def test_a_failed_run_gives_its_reservation_back(tmp_path):
    from dancebench.common.atomic import reserved_folder

    out = tmp_path / "never"
    with pytest.raises(RuntimeError), reserved_folder(out, kind="run"):
        raise RuntimeError("the engine crashed")
    assert not out.exists()


def test_a_user_file_put_in_during_the_run_stops_the_replacement(run_dir, tmp_path):
    out = tmp_path / "target"
    shutil.copytree(run_dir, out)
    with pytest.raises(ownership.OutputRefused, match="notes.txt"):
        with folder_replacing(out, overwrite=True) as staging:
            (staging / "metrics.json").write_text("{}\n")
            (out / "notes.txt").write_text("written while the run ran\n")
    assert (out / "notes.txt").read_text() == "written while the run ran\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_write_output_refuses_an_unsigned_file(tmp_path):
    path = tmp_path / "model.urdf"
    path.write_text("<robot name='mine'/>\n")
    with pytest.raises(ownership.OutputRefused, match="not written by dancebench"):
        write_output(path, "<robot/>", option="--out", overwrite=True)
    assert path.read_text() == "<robot name='mine'/>\n"


def test_signatures_are_read_from_content_not_names(tmp_path):
    signed = tmp_path / "a.json"
    signed.write_text(json.dumps(ownership.signed_document({"x": 1})))
    assert ownership.is_dancebench_file(signed)
    forged = tmp_path / "b.json"
    forged.write_text(json.dumps({"x": 1, "note": "written by dancebench"}))
    assert not ownership.is_dancebench_file(forged)
    xml = tmp_path / "c.xml"
    xml.write_text(ownership.signed_xml('<?xml version="1.0"?>\n<robot/>\n'))
    assert ownership.is_dancebench_file(xml)
    assert xml.read_text().startswith('<?xml version="1.0"?>\n<!-- written by dancebench ')
    plain = tmp_path / "d.xml"
    plain.write_text("<robot/>\n")
    assert not ownership.is_dancebench_file(plain)
