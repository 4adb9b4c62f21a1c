"""The distribution installs one import package, ``dancebench``, and its command runs from a
regular (non-editable) install: the wheel is built, installed into a fresh venv and used."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    try:  # build without downloading a build environment when this one can
        from setuptools import __version__ as setuptools_version

        recent = int(setuptools_version.split(".")[0]) >= 77  # pyproject's build-system
    except ImportError:
        recent = False
    isolation = ["--no-build-isolation"] if recent else []
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *isolation,
                    "-w", str(out), str(ROOT)], check=True, capture_output=True)  # fmt: skip
    (found,) = out.glob("dancebench-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh venv with only the wheel installed (its dependencies come from the test's
    own environment through PYTHONPATH, which processes no .pth file: no editable finder)."""
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    subprocess.run([python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                   check=True, capture_output=True)  # fmt: skip
    return env_dir


def _run(env_dir: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": sysconfig.get_paths()["purelib"]}
    return subprocess.run(args, cwd=env_dir, env=env, capture_output=True, text=True)


def test_the_wheel_holds_only_the_dancebench_package_and_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {name.split("/")[0] for name in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"dancebench"}
    for needed in ("dancebench/backends/mujoco_.py", "dancebench/robots/nao/description.py",
                   "dancebench/data/cmu_60_05_salsa_lead.bvh", "dancebench/data/LICENSE",
                   "dancebench/mocap/rigs/daz_cmu.toml", "dancebench/__main__.py",
                   "dancebench/schemas/metrics.schema.json",
                   "dancebench/schemas/keyposes.schema.json",
                   "dancebench/schemas/sweep_results.schema.json",
                   "dancebench/schemas/sweep_error.schema.json",
                   "dancebench/robots/op3/model.json", "dancebench/robots/op3/LICENSE",
                   "dancebench/robots/g1/model.json", "dancebench/robots/g1/LICENSE"):  # fmt: skip
        assert needed in names
    assert not any(n.startswith(("core/", "backends/", "robots/")) for n in names)


def test_the_wheel_holds_each_source_file_once_as_a_regular_file(wheel):
    """The layout's symlinks (src/dancebench -> core, core/backends -> backends, ...) are
    followed by the build, not stored: each module of the card's folders is in the wheel once."""
    infos = [i for i in zipfile.ZipFile(wheel).infolist() if i.filename.startswith("dancebench/")]
    names = [i.filename for i in infos]
    assert len(names) == len(set(names))
    assert not [i.filename for i in infos if stat.S_ISLNK(i.external_attr >> 16)]
    sources = set()
    for package, folder in (("dancebench", "core"), ("dancebench/backends", "backends"),
                            ("dancebench/robots", "robots")):  # fmt: skip
        for here, _, files in os.walk(ROOT / folder):  # through no symlink
            inside = Path(package, Path(here).relative_to(ROOT / folder))
            sources |= {(inside / f).as_posix() for f in files if f.endswith(".py")}
    assert {n for n in names if n.endswith(".py")} == sources


def test_the_wheel_carries_the_licence_the_types_marker_and_its_metadata(wheel):
    import tomllib

    archive = zipfile.ZipFile(wheel)
    names = archive.namelist()
    assert "dancebench/py.typed" in names
    licences = [n for n in names if ".dist-info/licenses/" in n]
    assert [n.rsplit("/", 1)[-1] for n in licences] == ["LICENSE"]
    assert "Apache License" in archive.read(licences[0]).decode()
    (metadata,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    text = archive.read(metadata).decode()
    assert "License-Expression: Apache-2.0" in text and "License-File: LICENSE" in text
    assert "Classifier: Typing :: Typed" in text
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert any(r.startswith("setuptools>=7") and int(r.split(">=")[1].split(".")[0]) >= 77
               for r in project["build-system"]["requires"])  # fmt: skip
    extras = project["project"]["optional-dependencies"]
    video = {r.split(">=")[0] for r in extras["video"]}
    assert video <= {r.split(">=")[0] for r in extras["all"]}  # `dancebench video` after [all]
    assert any(r.startswith("pillow") for r in project["project"]["dependencies"])


def test_the_citation_cites_the_seed_paper():
    text = (ROOT / "CITATION.cff").read_text()
    for word in ("cff-version:", "Humanized Robot Dancing", "Sousa", "Oliveira", "Reis",
                 "Gouyon", "2011", "license: Apache-2.0"):  # fmt: skip
        assert word in text, word
    assert (ROOT / "CHANGELOG.md").read_text().startswith("# Changelog")


def test_the_installed_wheel_puts_only_dancebench_in_site_packages(installed):
    (record,) = installed.glob("lib/python*/site-packages/dancebench-*.dist-info/RECORD")
    tops = {line.split(",")[0].split("/")[0] for line in record.read_text().splitlines()}
    assert {t for t in tops if not t.endswith(".dist-info") and t != ".."} == {"dancebench"}
    site = record.parent.parent
    for generic in ("core", "backends", "robots"):
        assert not (site / generic).exists()


def test_the_command_and_python_m_run_from_the_installed_wheel(installed):
    version = _run(installed, str(installed / "bin" / "dancebench"), "--version")
    assert version.returncode == 0, version.stderr
    assert version.stdout.startswith("dancebench ")
    where = _run(installed, str(installed / "bin" / "python"), "-c",
                 "import dancebench.backends, dancebench.robots.nao as n; print(n.__file__)")
    assert str(installed) in where.stdout, where.stderr
    listing = _run(installed, str(installed / "bin" / "python"), "-m", "dancebench", "backends")
    assert listing.returncode == 0, listing.stderr
    assert "mujoco" in listing.stdout


def _readme_block_after(heading: str) -> str:
    text = (ROOT / "README.md").read_text()
    after = text.split(heading, 1)[1]
    return after.split("```bash\n", 1)[1].split("\n```", 1)[0].strip()


def test_ci_installs_the_pinned_versions_and_runs_readmes_test_command():
    """Reproducible CI (issue 26): .ci/run installs with constraints.txt and runs exactly
    README's test command; constraints.txt pins the engines and the numeric packages; the
    user's install (the Quick start) stays unpinned."""
    test_command = _readme_block_after("Run the tests:")
    ci = (ROOT / ".ci" / "run").read_text()
    lines = ci.splitlines()
    assert test_command in lines
    # in a subshell: under set -e a failing first pytest of the && list would be passed over
    at = lines.index(test_command)
    assert lines[at - 1].strip() == "(" and lines[at + 1].strip() == ")"
    assert "-c constraints.txt" in test_command
    assert "-c constraints" not in _readme_block_after("## Quick start")
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not an exact pin"
            pins[name.lower().replace("_", "-")] = version
    for name in ("pybullet", "mujoco", "dartpy", "numpy", "scipy", "mink", "librosa",
                 "pytest", "pytest-benchmark", "mypy", "ruff"):
        assert name in pins, f"constraints.txt does not pin {name}"
    # the static checks (issue 27), after the tests in the same venv: ruff on every Python
    # file, mypy on the whole package through that venv's editable install (a path entry)
    static = ci[ci.index(test_command):ci.index("for setting in")]
    assert "ruff check core backends robots tests bench setup.py" in static
    assert "\nmypy -p dancebench\n" in static
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    test_extra = {r.split(">=")[0] for r in project["project"]["optional-dependencies"]["test"]}
    assert {"mypy", "ruff"} <= test_extra and project["tool"]["mypy"]["warn_unused_ignores"]
    # the golden checks with one and two threads, then under OpenBLAS's oldest x86-64 kernel
    # (another CPU's sums); the machine's own kernel in the first two
    assert "for setting in 1 2 prescott" in ci and "OPENBLAS_NUM_THREADS=$threads" in ci
    assert 'if [ "$setting" = prescott ]; then export OPENBLAS_CORETYPE=Prescott; fi' in ci
    assert ci.count("OPENBLAS_CORETYPE=") == 1 and "OPENBLAS_L2_SIZE=" not in ci
    loop = ci[ci.index("for setting in"):]
    assert loop.count("dancebench check") == 3 and loop.rstrip().endswith("done")
