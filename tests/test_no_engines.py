"""Runs in every environment; in tox's `noengines` env it checks the no-engine error path."""

from __future__ import annotations

import importlib.util

import pytest

from dancebench import backends
from dancebench.cli import main
from dancebench.common.errors import BackendNotFound

ENGINE_MODULES = {"pybullet": "pybullet", "mujoco": "mujoco", "dart": "dartpy"}


@pytest.mark.parametrize("name", backends.NAMES)
def test_registry_matches_what_is_installed(name):
    installed = importlib.util.find_spec(ENGINE_MODULES[name]) is not None
    assert (backends.available()[name] is None) == installed
    if not installed:
        with pytest.raises(BackendNotFound, match=rf"pip install 'dancebench\[{name}\]'"):
            backends.make(name)


def test_backends_command_reports_each_engine(capsys):
    assert main(["backends"]) == 0
    out = capsys.readouterr().out
    for name, reason in backends.available().items():
        assert name in out
        assert ("unavailable" in out) or reason is None
