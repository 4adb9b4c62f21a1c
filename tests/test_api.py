"""The Python API (issue 27): README's first `python` block runs as written on an install,
the API gives the CLI's numbers, takes the bundled clips by name, and raises the project's
own errors."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from engines import require

import dancebench
from dancebench.common.errors import ClipNotFound, DanceBenchError, TrajectoryError

ROOT = Path(__file__).resolve().parents[1]
CLIP = "cmu_05_03_modern_dance_cc"


def readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python API\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readmes_first_python_block_runs_as_written(tmp_path):
    require("mujoco")
    done = subprocess.run([sys.executable, "-c", readme_example()], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "frames at" in done.stdout and "bpm, confidence" in done.stdout
    assert (tmp_path / "results" / "api-example" / "report.md").is_file()
    assert (tmp_path / "results" / "api-example" / "metrics.json").is_file()


def test_the_api_makes_the_dance_the_pipeline_makes():
    from dancebench.data import clip_path
    from dancebench.run.pipeline import DanceInputs, prepare_dance

    made = dancebench.make_dance(CLIP, dance="paper", seed=3)
    direct = prepare_dance(DanceInputs(mocap=clip_path(CLIP), dance="paper", seed=3))
    for name, angles in direct.trajectory.angles.items():
        np.testing.assert_array_equal(made.trajectory.angles[name], angles)
    assert made.meter.bpm == direct.meter.bpm


def test_the_replay_takes_the_trajectory_as_the_pipeline_gives_it():
    require("mujoco")
    from dancebench import backends
    from dancebench.backends.replay import play
    from dancebench.robots.nao import JOINT_NAMES

    dance = dancebench.make_dance(CLIP, dance="paper")
    times, angles = dance.trajectory.times, dance.trajectory.angles
    array = np.stack([angles[n] for n in JOINT_NAMES], axis=1)
    with backends.make("mujoco") as engine:
        by_name = play(engine, times, angles, "kinematic")
        by_array = play(engine, times, array, "kinematic")
        np.testing.assert_array_equal(by_name.q, by_array.q)
        with pytest.raises(TrajectoryError, match="no angles for LElbowRoll"):
            play(engine, times, {k: v for k, v in angles.items() if k != "LElbowRoll"},
                 "kinematic")  # fmt: skip
        with pytest.raises(TrajectoryError, match="must be"):
            play(engine, times[:-1], array, "kinematic")


def test_errors_are_the_projects_own_with_one_line_messages():
    with pytest.raises(ClipNotFound, match="no such clip") as caught:
        dancebench.load_clip("no_such_dance")
    assert "\n" not in str(caught.value) and isinstance(caught.value, DanceBenchError)
    with pytest.raises(DanceBenchError, match="expected the dance make_dance"):
        dancebench.play(np.zeros((3, 26)))
    with pytest.raises(DanceBenchError, match="unknown backend"):
        dancebench.play(dancebench.make_dance(CLIP, dance="paper"), backends=["bullet3"])
    with pytest.raises(DanceBenchError, match="bpm"):
        dancebench.make_dance(CLIP, bpm=-1.0)


def test_importing_dancebench_stays_light():
    code = ("import sys, dancebench\n"
            "print(','.join(m for m in ('numpy', 'scipy', 'mujoco') if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == "", done.stdout + done.stderr
