"""Atomic file and folder writes: a reader sees either the old one, the complete new one, or
nothing; and what may be replaced at all (:mod:`dancebench.common.ownership`, applied here for
every writer: results folders, sweeps, single files a user keeps)."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from dancebench.common import ownership
from dancebench.common.ownership import MARKER, OutputRefused


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):  # would replace a device
        raise OutputRefused(f"{path} is not a regular file; refusing to replace it")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file private (0600); give it the permissions a plain open() would.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        if error.filename is None or error.filename == tmp:  # a full disk names no file
            raise OSError(error.errno, error.strerror or str(error), str(path)) from error
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`write_bytes`)."""
    return write_bytes(path, text.encode("utf-8"))


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system cannot."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    error = ctypes.get_errno()
    if error in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):  # old kernel, or file system
        return False
    raise OSError(error, os.strerror(error), str(b))


def replace_folder(new: Path, target: Path) -> None:
    """Put the complete folder ``new`` at ``target`` (same file system), removing what was
    there: a reader sees the old folder or the new one, never a mixture."""
    try:
        os.rename(new, target)  # target missing, or an empty folder
        return
    except OSError as error:
        if error.errno not in (errno.ENOTEMPTY, errno.EEXIST):
            raise
    if _exchange(new, target):
        shutil.rmtree(new, ignore_errors=True)  # now holds the old folder
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    os.rename(target, old / target.name)
    os.rename(new, target)
    shutil.rmtree(old, ignore_errors=True)


def register(folder: Path, names: list[str]) -> None:
    """Add ``names`` (paths relative to ``folder``) to the file list of ``folder``'s marker,
    if it is a dancebench result (a video rendered into a run's folder stays the run's)."""
    marker = ownership.read_marker(folder)
    if marker is None:
        return
    files = sorted(set(marker["files"]) | set(names))
    if files != marker["files"]:
        write_text(Path(folder) / MARKER, ownership.marker_text({**marker, "files": files}))


def write_into_result(folder: str | os.PathLike, name: str, data: bytes | str,
                      kind: str | None = None) -> Path:  # fmt: skip
    """Write ``folder/name`` atomically and list it in ``folder``'s marker. A folder without
    one gets a marker of ``kind`` (a failed sweep case's folder, made here); without ``kind``
    that is refused: only a dancebench result is written into."""
    folder = Path(folder)
    if isinstance(data, str):
        data = data.encode("utf-8")
    if ownership.read_marker(folder) is None:
        if kind is None or (folder.exists() and any(folder.iterdir())):
            raise OutputRefused(f"{folder} is not a dancebench result; refusing to write "
                                f"{name} into it")  # fmt: skip
        folder.mkdir(parents=True, exist_ok=True)
        write_text(folder / MARKER, ownership.marker_text(ownership.marker_document(
            kind, ownership.new_run_id(), "complete", [])))  # fmt: skip
    path = write_bytes(folder / name, data)
    register(folder, [name])
    return path


def write_output(path: str | os.PathLike, data: bytes | str, *, option: str,
                 overwrite: bool) -> Path:  # fmt: skip
    """Write a file a user keeps (signed by the caller, see
    :mod:`~dancebench.common.ownership`): refused if ``path`` exists and is not dancebench's,
    or exists without ``overwrite``; listed in its folder's marker if that is a result."""
    path = ownership.check_output_file(Path(path), option, overwrite)
    write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)
    register(path.parent, [path.name])
    return path


def publish_output(part: Path, path: str | os.PathLike, *, option: str,
                   overwrite: bool) -> Path:  # fmt: skip
    """Rename the complete file ``part`` (written beside ``path``) to ``path`` under the rule
    of :func:`write_output`; ``part`` is removed if that is refused."""
    path = Path(path)
    try:
        ownership.check_output_file(path, option, overwrite)
        os.replace(part, path)
    except BaseException:
        Path(part).unlink(missing_ok=True)
        raise
    register(path.parent, [path.name])
    return path


def _commit_allowed(target: Path, option: str, overwrite: bool, run_id: str | None) -> None:
    """Re-check ``target`` just before it is replaced: it may have changed during the run (a
    user's file put in, another run's result finished)."""
    state = ownership.inspect_folder(target, option)
    if state.state != "result":
        return
    marker = state.marker or {}
    if marker.get("state") == "reserved" and marker.get("run_id") == run_id:
        return
    ownership.check_output_folder(target, option, overwrite)


@contextmanager
def folder_replacing(target: str | os.PathLike, *, kind: str = "run", overwrite: bool = False,
                     option: str = "--out",
                     run_id: str | None = None) -> Iterator[Path]:  # fmt: skip
    """A fresh hidden folder beside ``target`` to write into; when the block ends normally it
    is marked as a dancebench result of ``kind`` (its marker lists every file in it) and
    replaces ``target`` as a whole (:func:`replace_folder`), if the rule allows: ``target``
    missing, empty, reserved by ``run_id``, or a dancebench result and ``overwrite``.

    When the block raises (an error, a full disk, Ctrl-C) or the rule refuses, the fresh
    folder is removed and ``target`` is as it was: a complete earlier result is never
    destroyed by a failed re-run, and nothing dancebench did not write is ever replaced."""
    target = Path(target)
    if target.is_symlink():  # write through the link: the folder it names is replaced
        target = target.resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial",
                                    dir=target.parent))  # fmt: skip
    try:
        yield staging
        marker = ownership.marker_document(kind, run_id or ownership.new_run_id(), "complete",
                                           ownership.files_under(staging))  # fmt: skip
        write_text(staging / MARKER, ownership.marker_text(marker))
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes it private (0700)
        _commit_allowed(target, option, overwrite, run_id)
        replace_folder(staging, target)
    except OSError as error:
        shutil.rmtree(staging, ignore_errors=True)
        if error.filename is None or str(staging) in str(error.filename):
            # a full disk says neither where (numpy's and matplotlib's writes) nor, when it
            # does, more than a hidden staging folder: say the folder the user asked for
            raise OSError(error.errno, f"{error.strerror or error} (writing the results; "
                          "nothing was written)", str(target)) from error  # fmt: skip
        raise
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


@contextmanager
def reserved_folder(path: str | os.PathLike, *, kind: str, option: str = "--out",
                    overwrite: bool = False) -> Iterator[str]:  # fmt: skip
    """Check the output folder ``path`` before any work (:func:`ownership.check_output_folder`)
    and, if it is missing or empty, hold its name for this run: the folder is made and a
    ``reserved`` marker put in it with ``O_EXCL``, so a second run started on the same
    ``--out`` meanwhile is refused. Yields the run id to give :func:`folder_replacing`. When
    the block raises, the reservation (and a folder made here) is removed again."""
    path = Path(path)
    state = ownership.check_output_folder(path, option, overwrite, kind)
    path = state.path
    run_id = ownership.new_run_id()
    if state.state == "result":  # replaced at the end (overwrite); nothing to hold
        yield run_id
        return
    made = not path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / MARKER, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except FileExistsError:  # another run got there first
        if made:
            with contextlib.suppress(OSError):
                path.rmdir()
        ownership.check_output_folder(path, option, overwrite, kind)  # says why
        raise OutputRefused(f"{option}: {path} was taken by another run meanwhile") from None
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(ownership.marker_text(ownership.marker_document(kind, run_id, "reserved",
                                                                     [])))  # fmt: skip
    try:
        yield run_id
    except BaseException:
        marker = ownership.read_marker(path)
        if marker is not None and marker.get("run_id") == run_id:  # still only our claim
            with contextlib.suppress(OSError):
                (path / MARKER).unlink()
                if made:
                    path.rmdir()
        raise


def open_result_folder(path: str | os.PathLike, *, kind: str, option: str = "--out") -> Path:
    """A results folder that is added to over time (a sweep, resumable): a dancebench result
    of ``kind`` already (returned as it is), or made here, missing or empty, with an ``open``
    marker. Anything else raises :class:`OutputRefused`: a foreign folder, a protected
    place, another kind of result."""
    state = ownership.check_resumable_folder(Path(path), option, kind)
    if state.state == "result":
        return state.path
    state.path.mkdir(parents=True, exist_ok=True)
    try:
        fd = os.open(state.path / MARKER, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except FileExistsError:  # another one opened it meanwhile
        return open_result_folder(path, kind=kind, option=option)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(ownership.marker_text(ownership.marker_document(
            kind, ownership.new_run_id(), "open", [])))  # fmt: skip
    return state.path
