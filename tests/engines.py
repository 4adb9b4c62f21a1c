"""The engines the tests play. The test install (``pip install -e ".[all,test]"``) brings all
three, so a missing one is a broken install and fails the test that needs it, saying so,
instead of skipping it (a skip would pass with the feature untested). The path where an
engine really is absent is tested on its own (tests/test_no_engines.py)."""

from __future__ import annotations

import pytest

from dancebench import backends

INSTALL = 'pip install -e ".[all,test]"'


def require(*names: str) -> None:
    """Fail the calling test unless every engine in ``names`` is available."""
    missing = {n: r for n in names if (r := backends.available().get(n, "unknown")) is not None}
    if missing:
        pytest.fail(f"engine(s) missing for this test: {missing}; install with {INSTALL}")


def first_available(*names: str) -> str:
    """The first of ``names`` that is available; fails the test if none is."""
    for name in names:
        if backends.available().get(name) is None:
            return name
    require(names[0])
    raise AssertionError("unreachable")
