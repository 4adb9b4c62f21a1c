"""Atomic file and folder writes: a reader sees either the old one, the complete new one, or
nothing."""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def refuse_special(path: Path, option: str | None = None) -> None:
    """Raise a one-line error if ``path`` exists and is not a regular file (a device such as
    /dev/full, a FIFO, a symlink, a folder): a writer would replace it with a file."""
    from dancebench.common.errors import DanceBenchError

    path = Path(path)
    if not (path.is_symlink() or path.exists()) or (path.is_file() and not path.is_symlink()):
        return
    kind = ("a symlink" if path.is_symlink() else "a folder" if path.is_dir()
            else "not a regular file (a device, FIFO or socket)")  # fmt: skip
    where = f"{option}: " if option else ""
    raise DanceBenchError(f"{where}{path} is {kind}; refusing to replace it, give a file path")


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    refuse_special(path)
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


@contextmanager
def folder_replacing(target: str | os.PathLike) -> Iterator[Path]:
    """A fresh hidden folder beside ``target`` to write into; when the block ends normally it
    replaces ``target`` as a whole (:func:`replace_folder`). When the block raises (an error,
    a full disk, Ctrl-C) the fresh folder is removed and ``target`` is as it was: a complete
    earlier result is never destroyed by a failed re-run."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial",
                                    dir=target.parent))  # fmt: skip
    try:
        yield staging
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes it private (0700)
        replace_folder(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
