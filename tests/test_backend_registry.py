"""The registry says clearly what is missing, and the other engines keep working."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from dancebench import backends
from dancebench.common.errors import BackendNotFound


def test_unknown_backend_names_the_known_ones():
    with pytest.raises(BackendNotFound) as error:
        backends.make("gazebo")
    message = str(error.value)
    assert "'gazebo'" in message and "pybullet, mujoco, dart" in message
    assert "\n" not in message


@pytest.mark.parametrize("missing", backends.NAMES)
def test_missing_engine_gives_the_fix_and_others_still_work(missing):
    """Run in a fresh interpreter where the engine's import fails, as on a machine without it."""
    module = {"pybullet": "pybullet", "mujoco": "mujoco", "dart": "dartpy"}[missing]
    script = textwrap.dedent(
        f"""
        import sys
        sys.modules[{module!r}] = None  # makes `import {module}` raise ImportError
        from dancebench import backends
        from dancebench.common.errors import BackendNotFound
        assert backends.available()[{missing!r}] is not None
        try:
            backends.make({missing!r})
        except BackendNotFound as error:
            print("ERROR:", error)
        for name, reason in backends.available().items():
            if reason is None:
                with backends.make(name) as engine:
                    engine.set_joint_positions({{"LKneePitch": 0.5}})
                    assert abs(engine.frame_positions()["LSole"][2] + 0.33) < 0.05
                print("OK:", name)
        """
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    error = next(line for line in lines if line.startswith("ERROR:"))
    assert f"backend '{missing}' is unavailable" in error
    assert f"pip install 'dancebench[{backends.extra(missing)}]'" in error
    others = [n for n in backends.NAMES if n != missing]
    assert [line for line in lines if line.startswith("OK:")] == [f"OK: {n}" for n in others]
    assert f"available: {', '.join(others)}" in error


def test_the_test_install_has_every_engine():
    """Tests that play every available engine would silently play fewer on a broken install;
    the test install (README: ``pip install -e ".[all,test]"``) brings all three, so one
    missing here fails, naming why."""
    missing = {name: reason for name, reason in backends.available().items() if reason}
    assert not missing, missing
