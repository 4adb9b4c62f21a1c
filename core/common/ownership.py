"""What dancebench may replace: only what it wrote itself, and never a place a user lives in.

A tool that cleans an output folder must not cost a user the work that was there when they
pointed it at the wrong one (``--out $HOME --overwrite`` once deleted a home folder). The rule,
used by every writer through :mod:`dancebench.common.atomic`:

- **A result knows it is one.** Every folder dancebench writes (a run's results, a sweep, a
  sensitivity study) carries :data:`MARKER`, a JSON file with the schema, the kind of result,
  a run id and the list of the files it wrote. A folder is a *dancebench result* when it has a
  readable marker and nothing in it that the marker (or a nested result's own marker) does not
  list, nor any ``.git``. Leftovers of dancebench's own atomic writes (``.<name>.<random>.
  partial`` / ``.old`` folders, ``.part`` files) count as its own.
- **A file knows it is one.** Every single file a command writes for the user (a baseline, the
  key-poses JSON, a robot model, a video) carries a signature in its content: a
  ``"written_by": "dancebench ..."`` field first in a JSON object, an XML comment
  ``<!-- written by dancebench ... -->`` in its first lines, MP4 metadata ``comment=written by
  dancebench ...`` in its ``moov`` box.
- An existing result or file is replaced only with ``--overwrite``, and only if it is
  dancebench's; anything else is refused, naming it and one thing in it dancebench did not
  write.
- Refused always, marker or not: ``/``, the home folder (``$HOME`` and the account's), the
  working directory or any folder that contains it or the home folder, a mount point, and a
  symlink that resolves to any of these.

Every refusal is one line (:class:`OutputRefused`, exit 2) and touches nothing.
"""

from __future__ import annotations

import json
import os
import re
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from dancebench.common.errors import DanceBenchError

#: the marker file every dancebench results folder carries
MARKER = ".dancebench-result"
MARKER_SCHEMA = 1
#: kinds of results folder
KINDS = ("run", "sweep", "sensitivity")
#: the phrase a signed file carries (JSON: the value of its first field ``written_by``)
SIGNATURE = "written by dancebench"
#: the largest marker or JSON file read to decide ownership [bytes]
_READ_CAP = 64 * 1024 * 1024
# Names of dancebench's own atomic-write leftovers: tempfile.mkdtemp/mkstemp's 8 random
# characters between ".<name>." and the suffix (atomic.py), and the video's part file.
_LEFTOVER = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.(partial|old|part)$|^\..+\.part\.mp4$")


class OutputRefused(DanceBenchError):
    """An output path that dancebench will not write to or replace (one line, exit 2)."""


def version() -> str:
    from dancebench import __version__

    return __version__


def signature() -> str:
    """``written by dancebench <version>``: what a signed file carries."""
    return f"{SIGNATURE} {version()}"


def signed_document(document: dict) -> dict:
    """``document`` with ``written_by`` as its first field (JSON files a user keeps)."""
    return {"written_by": f"dancebench {version()}",
            **{k: v for k, v in document.items() if k != "written_by"}}  # fmt: skip


def signed_xml(text: str) -> str:
    """XML ``text`` with the signature comment after its declaration (or first)."""
    comment = f"<!-- {signature()} -->\n"
    if text.startswith("<?xml"):
        end = text.index("?>") + 2
        return text[:end] + "\n" + comment + text[end:].lstrip("\n")
    return comment + text


def mp4_metadata_args() -> list[str]:
    """ffmpeg output arguments that sign an MP4."""
    return ["-metadata", f"comment={signature()}"]


# --- protected places -------------------------------------------------------------------


def _homes() -> list[Path]:
    homes = []
    for home in (os.environ.get("HOME"), _account_home()):
        if home:
            homes.append(Path(home).resolve())
    return homes


def _account_home() -> str | None:
    try:
        import pwd

        return pwd.getpwuid(os.getuid()).pw_dir
    except (ImportError, KeyError):
        return None


def protected_reason(path: Path) -> str | None:
    """Why ``path`` (followed through symlinks) may never be replaced, or None."""
    real = Path(path).resolve()
    if real == Path(real.anchor):
        return "the root folder"
    for home in _homes():
        if real == home:
            return "the home folder"
        if home.is_relative_to(real):
            return f"a folder that contains the home folder {home}"
    cwd = Path.cwd().resolve()
    if real == cwd:
        return "the working directory"
    if cwd.is_relative_to(real):
        return "a folder that contains the working directory"
    if real.is_dir() and os.path.ismount(real):
        return "a mount point"
    return None


def shown(path: Path) -> str:
    """``path`` as a message names it: a symlink with what it resolves to."""
    return f"{path} (-> {Path(path).resolve()})" if Path(path).is_symlink() else f"{path}"


def refuse_protected(path: Path, option: str) -> None:
    reason = protected_reason(path)
    if reason is not None:
        raise OutputRefused(f"{option}: {shown(path)} is {reason}; dancebench never writes into or "
                            "replaces it, give a new folder")  # fmt: skip


# --- markers ----------------------------------------------------------------------------


def new_run_id() -> str:
    return uuid.uuid4().hex


def marker_document(kind: str, run_id: str, state: str, files: list[str]) -> dict:
    """The marker: ``{"dancebench_result": schema, "kind", "run_id", "state", "written_utc",
    "pid", "files"}``; ``state`` is ``reserved`` (a run under way holds the name),
    ``open`` (a sweep that is still being added to) or ``complete``."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of result {kind!r}")
    return {"dancebench_result": MARKER_SCHEMA, "kind": kind, "run_id": run_id, "state": state,
            "written_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "pid": os.getpid(), "files": sorted(files)}  # fmt: skip


def marker_text(document: dict) -> str:
    return json.dumps(document, indent=2) + "\n"


def read_marker(folder: Path) -> dict | None:
    """The marker of ``folder``, or None if it has none that dancebench could have written."""
    path = Path(folder) / MARKER
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > _READ_CAP:
            return None
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(document, dict) and document.get("dancebench_result") == MARKER_SCHEMA
            and document.get("kind") in KINDS and isinstance(document.get("files"), list)
            and all(isinstance(f, str) for f in document["files"])):  # fmt: skip
        return None
    return document


def files_under(folder: Path) -> list[str]:
    """Every file under ``folder`` (relative POSIX paths), the marker excluded."""
    out = []
    for root, _dirs, names in os.walk(folder):
        for name in names:
            rel = (Path(root) / name).relative_to(folder).as_posix()
            if rel != MARKER:
                out.append(rel)
    return sorted(out)


def foreign_entry(folder: Path) -> str | None:
    """The first thing in ``folder`` (relative path) that makes it not a dancebench result,
    or None if it is one (see the module docstring)."""
    folder = Path(folder)
    marker = read_marker(folder)
    if marker is None:
        entries = sorted(os.listdir(folder))
        git = [e for e in entries if e == ".git"]
        return (git or [e for e in entries if e != MARKER] or [MARKER])[0]
    listed = set(marker["files"])
    listed_dirs = {p.rsplit("/", k)[0] for p in listed for k in range(1, p.count("/") + 1)}
    return _foreign_in(folder, folder, listed, listed_dirs)


def _foreign_in(top: Path, here: Path, listed: set, listed_dirs: set) -> str | None:
    for entry in sorted(os.scandir(here), key=lambda e: e.name):
        rel = Path(entry.path).relative_to(top).as_posix()
        if entry.name == ".git":
            return rel
        if here == top and entry.name == MARKER:
            continue
        if _LEFTOVER.match(entry.name):
            continue
        if entry.is_symlink():
            return rel  # dancebench writes no links
        if entry.is_dir():
            if rel in listed_dirs:
                inner = _foreign_in(top, Path(entry.path), listed, listed_dirs)
            else:
                inner = _nested_foreign(top, Path(entry.path))
            if inner is not None:
                return inner
        elif rel not in listed:
            return rel
    return None


def _nested_foreign(top: Path, folder: Path) -> str | None:
    """For a subfolder the marker does not list: None if it is a nested dancebench result (a
    sweep's case) or a folder that holds only such (a sweep's ``<clip>/``, at least one)."""
    rel = folder.relative_to(top).as_posix()
    if read_marker(folder) is not None:
        inner = foreign_entry(folder)
        return None if inner is None else f"{rel}/{inner}"
    held = 0
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        if _LEFTOVER.match(entry.name):
            continue
        if entry.name == ".git" or entry.is_symlink() or not entry.is_dir():
            return f"{rel}/{entry.name}"
        inner = _nested_foreign(top, Path(entry.path))
        if inner is not None:
            return inner
        held += 1
    return None if held else rel


# --- signed files -----------------------------------------------------------------------


def is_dancebench_file(path: Path) -> bool:
    """True if the regular file ``path`` carries dancebench's signature (see the module
    docstring)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
            if head[4:8] == b"ftyp":
                return _mp4_signed(handle)
            if head.lstrip()[:1] == b"{":
                if os.fstat(handle.fileno()).st_size > _READ_CAP:
                    return False
                handle.seek(0)
                document = json.loads(handle.read().decode("utf-8"))
                return isinstance(document, dict) and str(
                    document.get("written_by", "")).startswith("dancebench ")  # fmt: skip
            return head.lstrip()[:1] == b"<" and f"<!-- {SIGNATURE} ".encode() in head
    except (OSError, ValueError):
        return False


def _mp4_boxes(handle, end: int) -> Iterator[tuple[bytes, int, int]]:
    """(type, payload start, payload end) of the ISO-BMFF boxes from here to ``end``."""
    while handle.tell() + 8 <= end:
        start = handle.tell()
        header = handle.read(8)
        size, kind = int.from_bytes(header[:4], "big"), header[4:8]
        payload = start + 8
        if size == 1:
            size, payload = int.from_bytes(handle.read(8), "big"), start + 16
        elif size == 0:
            size = end - start
        if size < payload - start or start + size > end:
            return
        yield kind, payload, start + size
        handle.seek(start + size)


def _mp4_signed(handle) -> bool:
    end = os.fstat(handle.fileno()).st_size
    handle.seek(0)
    for kind, payload, stop in _mp4_boxes(handle, end):
        if kind == b"moov" and stop - payload <= _READ_CAP:
            handle.seek(payload)
            return SIGNATURE.encode() in handle.read(stop - payload)
    return False


# --- the rule ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FolderState:
    """What is at an output folder's place: ``missing``, ``empty`` or ``result`` (a
    dancebench result, its ``marker`` given)."""

    path: Path
    state: str
    marker: dict | None = None


def inspect_folder(path: Path, option: str) -> FolderState:
    """The state of the output folder ``path`` (symlinks followed); raises
    :class:`OutputRefused` for a protected place, a file, or a folder that is not a
    dancebench result (naming one thing in it that dancebench did not write)."""
    path = Path(path)
    refuse_protected(path, option)
    real = path.resolve() if path.is_symlink() else path
    if not real.exists():
        return FolderState(real, "missing")
    if not real.is_dir():
        raise OutputRefused(f"{option}: {shown(path)} is a file, not a folder")
    try:
        if not any(os.scandir(real)):
            return FolderState(real, "empty")
        foreign = foreign_entry(real)
    except OSError as error:
        raise OutputRefused(f"{option}: cannot read {shown(path)} ({error.strerror})") from None
    if foreign is not None:
        raise OutputRefused(f"{option}: {shown(path)} is not a dancebench result: it holds "
                            f"{foreign}, which dancebench did not write; refusing to write into or "
                            "replace it (with or without --overwrite), give another "
                            "folder")  # fmt: skip
    return FolderState(real, "result", read_marker(real))


def check_output_folder(path: Path, option: str, overwrite: bool,
                        kind: str | None = None) -> FolderState:  # fmt: skip
    """``path`` as a results folder to (re)place: missing, empty, or a dancebench result of
    ``kind`` given ``overwrite``; anything else raises :class:`OutputRefused`."""
    state = inspect_folder(path, option)
    if state.state != "result":
        return state
    marker = state.marker or {}
    name, found = shown(path), marker.get("kind")
    if marker.get("state") == "reserved" and not overwrite:
        raise OutputRefused(f"{option}: {name} is being written by another dancebench run "
                            f"(pid {marker.get('pid')}, reserved {marker.get('written_utc')});"
                            " give another folder, or --overwrite if that run is dead")  # fmt: skip
    if not overwrite:
        raise OutputRefused(f"{option}: {name} holds a dancebench {found} result; "
                            "give --overwrite to replace it, or another folder")  # fmt: skip
    if kind is not None and marker.get("kind") != kind and marker.get("state") != "reserved":
        raise OutputRefused(f"{option}: {name} holds a dancebench {found} result, "
                            f"not a {kind} one; give another folder")  # fmt: skip
    return state


def check_resumable_folder(path: Path, option: str, kind: str) -> FolderState:
    """``path`` as a folder that is added to over time (a sweep): missing, empty, or a
    dancebench result of ``kind``; anything else raises :class:`OutputRefused`."""
    state = inspect_folder(path, option)
    found = (state.marker or {}).get("kind")
    if state.state == "result" and found != kind:
        raise OutputRefused(f"{option}: {shown(path)} holds a dancebench {found} result, not a "
                            f"{kind}; give another folder")  # fmt: skip
    return state


def check_output_file(path: Path, option: str, overwrite: bool) -> Path:
    """``path`` as a file to write: refused if it is not a regular file (a folder, a
    symlink, a device, a FIFO), or exists and either ``overwrite`` is off or it does not carry
    dancebench's signature."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = ("a symlink" if path.is_symlink() else "a folder" if path.is_dir()
                else "not a regular file (a device, FIFO or socket)")  # fmt: skip
        raise OutputRefused(f"{option}: {shown(path)} is {kind}; refusing to replace it, give a "
                            "file path")  # fmt: skip
    if not path.exists():
        return path
    if not is_dancebench_file(path):
        raise OutputRefused(f"{option}: {shown(path)} exists and was not written by dancebench; "
                            "refusing to replace it (with or without --overwrite), give "
                            "another path")  # fmt: skip
    if not overwrite:
        raise OutputRefused(f"{option}: {shown(path)} exists (written by dancebench); give "
                            "--overwrite to replace it, or another path")  # fmt: skip
    return path
