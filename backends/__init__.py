"""Registry of physics backends.

Each engine lives in its own module (``pybullet_``, ``mujoco_``, ``dart_``), the only place
that imports it. A backend whose engine cannot be imported is kept in :data:`unavailable` with
the reason, so asking for it says what is missing and how to fix it.
"""

from __future__ import annotations

import importlib

from dancebench.common.errors import BackendNotFound

from .base import Backend

#: backend name -> (module, class name, pip extra)
_REGISTRY = {
    "pybullet": ("pybullet_", "PyBulletBackend", "pybullet"),
    "mujoco": ("mujoco_", "MuJoCoBackend", "mujoco"),
    "dart": ("dart_", "DartBackend", "dart"),
}

NAMES: tuple[str, ...] = tuple(_REGISTRY)

_classes: dict[str, type[Backend]] = {}
unavailable: dict[str, str] = {}

for _name, (_module, _cls, _extra) in _REGISTRY.items():
    try:
        _classes[_name] = getattr(importlib.import_module(f"{__name__}.{_module}"), _cls)
    except ImportError as error:  # the engine (or one of its libraries) is missing
        unavailable[_name] = f"{type(error).__name__}: {error}"


def available() -> dict[str, str | None]:
    """``{backend name: None if it can load, else the reason it cannot}``."""
    return {name: unavailable.get(name) for name in NAMES}


def backend_class(name: str) -> type[Backend]:
    """The class of backend ``name``; raises :class:`BackendNotFound` with the fix."""
    if name in _classes:
        return _classes[name]
    ok = ", ".join(n for n in NAMES if n in _classes) or "none"
    if name in _REGISTRY:
        extra = _REGISTRY[name][2]
        raise BackendNotFound(
            f"backend {name!r} is unavailable ({unavailable[name]}); available: {ok}; "
            f"fix: pip install 'dancebench[{extra}]'"
        )
    raise BackendNotFound(
        f"unknown backend {name!r}; known: {', '.join(NAMES)}; available: {ok}; "
        "install all engines with: pip install 'dancebench[all]'"
    )


def extra(name: str) -> str:
    """The pip extra of ``dancebench`` that installs backend ``name``'s engine."""
    return _REGISTRY[name][2]


def make(name: str, **kwargs) -> Backend:
    """A new backend instance (``kwargs`` go to its constructor, e.g. ``timestep``)."""
    return backend_class(name)(**kwargs)


__all__ = ["NAMES", "Backend", "available", "backend_class", "extra", "make", "unavailable"]
