"""Whether a baseline and a run can be compared: the same dance of the same clip.

A baseline's ``made_from`` (:func:`dancebench.run.baseline.made_from`) records the clip (by
its SHA-256), the dance, the robot, the seed, the variability and every other option of the
run. :func:`differences` lists the fields in which two of them differ: comparing such runs
measures the difference of inputs, not a regression, so ``dancebench check`` refuses it
(exit 2) unless ``--force``. :func:`version_changes` lists the packages whose versions differ:
numbers may move with an engine or numpy version, so ``check`` warns, and compares.
"""

from __future__ import annotations

#: Options (``made_from.inputs``) that are the same field under another name above, or that
#: do not decide the numbers.
_NOT_OPTIONS = {"mocap", "seed", "variability", "dance", "robot"}


def _file(record) -> object:
    """A file by its content: its SHA-256, else its name."""
    if isinstance(record, dict):
        return record.get("sha256") or record.get("name") or record.get("path")
    return record


def identity(made: dict) -> dict:
    """The fields of a ``made_from`` that decide a run's numbers, by name: ``clip``,
    ``dance``, ``robot``, ``seed``, ``variability``, ``backends``, ``modes`` and each other
    option (``options.<name>``). A baseline written before ``inputs`` was recorded gives the
    fields it has."""
    out = {
        "clip": _file(made.get("mocap")),
        "dance": made.get("dance", "paper"),
        "robot": made.get("robot", "nao"),
        "seed": made.get("seed"),
        "variability": made.get("variability"),
        "backends": list(made.get("backends") or []),
        "modes": list(made.get("modes") or []),
    }
    for name, value in sorted((made.get("inputs") or {}).items()):
        if name not in _NOT_OPTIONS and name not in out:
            out[f"options.{name}"] = _file(value)
    return out


def _shown(value) -> str:
    if isinstance(value, str) and len(value) == 64:  # a SHA-256
        return value[:12]
    if isinstance(value, list):
        return ",".join(map(str, value)) or "none"
    return "none" if value is None else str(value)


def differences(baseline: dict, run: dict) -> list[str]:
    """``"field (baseline X, run Y)"`` for each field of :func:`identity` in which the two
    ``made_from`` differ; an option only one of them records is compared only if the other
    records ``inputs`` at all (an older baseline)."""
    a, b = identity(baseline), identity(run)
    both_full = "inputs" in baseline and "inputs" in run
    out = []
    for name in sorted(a.keys() | b.keys(), key=lambda k: (k.startswith("options."), k)):
        if name.startswith("options.") and not both_full:
            continue
        if a.get(name) != b.get(name):
            out.append(f"{name} (baseline {_shown(a.get(name))}, run {_shown(b.get(name))})")
    return out


def version_changes(baseline: dict, run: dict) -> list[str]:
    """``"package X -> Y"`` for each package whose recorded version differs."""
    a, b = baseline.get("versions") or {}, run.get("versions") or {}
    return [f"{name} {a.get(name)} -> {b.get(name)}" for name in sorted(a.keys() | b.keys())
            if name != "dancebench" and a.get(name) != b.get(name)]  # fmt: skip


__all__ = ["differences", "identity", "version_changes"]
