"""Static tools can follow ``dancebench`` to its files (issue 27): src/dancebench is a symlink to
the design card's core/, whose ``backends`` and ``robots`` are symlinks to backends/ and
robots/, so every ``dancebench.X`` is the folder src/dancebench/X on disk, and the editable
install is a plain path entry (src/) rather than setuptools' import-hook finder, which type
checkers, IDEs and code browsers cannot read. These fail if the layout goes back to one they
cannot follow, or if a tool walking the tree starts to see a file twice through the links."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
#: Each symlink of the layout and what it holds (relative: a clone anywhere works).
LINKS = {"src/dancebench": "../core", "core/backends": "../backends", "core/robots": "../robots"}
#: The design card's folder of each part of the package.
FOLDERS = {"dancebench": ROOT / "core", "dancebench.backends": ROOT / "backends",
           "dancebench.robots": ROOT / "robots"}  # fmt: skip


def _walk(folder: Path):
    """The folders under ``folder`` and their Python files, through no symlink."""
    for here, dirs, files in os.walk(folder):  # followlinks=False
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        yield Path(here), sorted(f for f in files if f.endswith(".py"))


def source_modules() -> dict[str, Path]:
    """Every module of the package, by its import name: the real file in the card's folders."""
    found = {}
    for package, folder in FOLDERS.items():
        for here, files in _walk(folder):
            parts = here.relative_to(folder).parts
            for name in files:
                dotted = ".".join((package, *parts, name.removesuffix(".py")))
                found[dotted.removesuffix(".__init__")] = here / name
    return found


def source_packages() -> dict[str, Path]:
    """Every folder holding Python files, by its import name."""
    found = {}
    for package, folder in FOLDERS.items():
        for here, files in _walk(folder):
            if files:
                found[".".join((package, *here.relative_to(folder).parts))] = here
    return found


@pytest.fixture(scope="module")
def editable() -> metadata.Distribution:
    """The installed distribution, when it is this checkout's editable install."""
    for dist in metadata.distributions(name="dancebench"):  # not a stray egg-info in a folder
        direct = json.loads(dist.read_text("direct_url.json") or "{}")
        if direct.get("dir_info", {}).get("editable") and direct.get("url") == ROOT.as_uri():
            return dist
    pytest.fail("dancebench is not installed editable from this checkout: the suite runs on\n"
                "README's install, `pip install -e \".[all,test]\"` (tox: package = editable)")


def test_the_symlinks_hold_the_design_cards_folders():
    for link, target in LINKS.items():
        assert (ROOT / link).is_symlink(), f"{link} is not a symlink"
        assert os.readlink(ROOT / link) == target, f"{link} -> {os.readlink(ROOT / link)}"
    for folder in FOLDERS.values():  # the files themselves stay in the card's folders
        assert folder.is_dir() and not folder.is_symlink()
    # the install's path entry makes only `dancebench` importable (not core, tests, setup, ...)
    assert [n for n in os.listdir(SRC) if not n.endswith(".egg-info")] == ["dancebench"]


def test_every_package_is_a_regular_package_at_its_import_name_on_disk():
    packages = source_packages()
    assert {"dancebench.refine", "dancebench.backends", "dancebench.robots.nao"} <= set(packages)
    for name, folder in packages.items():
        # no namespace package: the build's find_packages would leave it out of the wheel
        assert (folder / "__init__.py").is_file(), f"{folder} has no __init__.py"
        on_disk = SRC.joinpath(*name.split("."))
        assert on_disk.resolve() == folder.resolve(), f"{name}: {on_disk} is not {folder}"


def test_the_editable_install_is_a_plain_path_entry(editable):
    import dancebench

    files = [str(f) for f in editable.files or ()]
    assert not [f for f in files if "finder" in f], f"an import-hook finder is installed: {files}"
    (pth,) = [f for f in editable.files or () if str(f).endswith(".pth")]
    lines = [line for line in Path(editable.locate_file(pth)).read_text().splitlines() if line]
    assert lines == [str(SRC)], lines
    assert Path(dancebench.__file__) == SRC / "dancebench" / "__init__.py"


def test_mypy_finds_every_module_through_the_install_alone(editable, tmp_path, monkeypatch):
    """mypy's own module finder, away from the root (it searches the current folder first),
    resolves every module of the package to its real file."""
    import sys

    from mypy.build import default_data_dir
    from mypy.modulefinder import FindModuleCache, compute_search_paths
    from mypy.options import Options

    monkeypatch.chdir(tmp_path)
    options = Options()
    options.python_executable = sys.executable
    finder = FindModuleCache(compute_search_paths([], options, default_data_dir()), None, options)
    wrong = {}
    for name, path in source_modules().items():
        found = finder.find_module(name)
        if not isinstance(found, str) or Path(found).resolve() != path.resolve():
            wrong[name] = found
    assert not wrong, wrong


def test_tools_that_walk_the_tree_see_each_file_once():
    for folder in FOLDERS.values():  # neither os.walk nor pathlib follows the links
        assert not [p for p in folder.rglob("*.py") if p.resolve() != p]
    ruff = shutil.which("ruff")
    assert ruff is not None, "ruff (the test extra) is not installed"
    shown = subprocess.run([ruff, "check", "--show-files", "."], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()  # fmt: skip
    files = [Path(p) for p in shown if p.endswith(".py")]
    real = [p.resolve() for p in files]
    assert len(set(real)) == len(real), "ruff sees a file twice"
    assert set(source_modules().values()) <= set(real)
    assert not [p for p in files if Path(os.path.relpath(p, ROOT)).parts[0] == "src"]
