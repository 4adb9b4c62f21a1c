"""What a result was made from: input checksums and the versions of everything involved."""

from __future__ import annotations

import hashlib
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_record(path: str | Path | None) -> dict | None:
    """``{"path", "name", "sha256", "bytes"}`` of an input file (None for no file)."""
    if path is None:
        return None
    from dancebench.data import DATA_DIR

    path = Path(path)
    # A bundled clip is named as such, so results do not depend on where dancebench lives.
    shown = f"bundled:{path.name}" if path.resolve().parent == Path(DATA_DIR).resolve() else (
        str(path))
    return {"path": shown, "name": path.name, "sha256": sha256(path),
            "bytes": path.stat().st_size}  # fmt: skip


def package_version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def versions() -> dict:
    """Versions of Python, dancebench and the numeric packages and engines installed."""
    packages = ("dancebench", "numpy", "scipy", "matplotlib", "pybullet", "mujoco", "dartpy",
                "mink", "librosa")
    return {"python": platform.python_version(), **{p: package_version(p) for p in packages}}
