"""Reading the user's input files: regular files only, of bounded size, in one-line errors.

A FIFO, a device or a socket given where a file is expected would block forever or stream
without end (``--baseline /dev/zero`` once grew to 17 GB), so every input is checked to be a
regular file (after symlinks) before it is opened, opened without blocking, and read up to
a cap that is far above anything dancebench or a capture system writes (:data:`CAPS`).
Each error names the option or file and says what the path is instead: "no such file", "is
a folder", "is a FIFO", "is larger than".
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from dancebench.common.errors import DanceBenchError

MIB = 1 << 20
#: the largest file of each kind read [bytes]; each is >= 100x the largest seen in use
CAPS = {
    "json": 256 * MIB,  # metrics.json 32 KiB, a baseline 27 KiB, key-poses ~200 KiB
    "toml": 16 * MIB,  # sweep configurations and rig maps: a few KiB
    "beats": 64 * MIB,  # one line per beat
    "bvh": 2048 * MIB,  # CMU's longest clips are ~10 MiB; 2 GiB is hours at 120 fps
}

_KINDS = (
    (stat.S_ISDIR, "is a folder"),
    (stat.S_ISFIFO, "is a FIFO (named pipe)"),
    (stat.S_ISCHR, "is a character device"),
    (stat.S_ISBLK, "is a block device"),
    (stat.S_ISSOCK, "is a socket"),
)


def _a(what: str) -> str:
    return f"{'an' if what[:1] in 'aeiou' else 'a'} {what}"


def not_a_file(mode: int) -> str:
    """What a path of ``st_mode`` ``mode`` is when it is not a regular file ('' if it is)."""
    for test, words in _KINDS:
        if test(mode):
            return words
    return "" if stat.S_ISREG(mode) else "is not a regular file"


def check_regular(path, what: str, error=DanceBenchError, prefix: str = "") -> Path:
    """``path`` if it names a regular file (a symlink to one is one); otherwise raises
    ``error`` with ``"<prefix><path>: no such <what>"`` or ``"<path>: is a FIFO (named
    pipe), not a <what>"`` and so on."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise error(f"{prefix}{path}: no such {what}") from None
    except OSError as failure:
        raise error(f"{prefix}{path}: cannot read the {what} ({failure.strerror})") from None
    kind = not_a_file(mode)
    if kind:
        raise error(f"{prefix}{path}: {kind}, not {_a(what)}")
    return path


def read_bytes(path, what: str, kind: str, error=DanceBenchError, prefix: str = "") -> bytes:
    """The bytes of the regular file ``path``, at most ``CAPS[kind]`` of them.

    The file is opened without blocking (a FIFO swapped in after the check cannot hang the
    read) and checked again on the open descriptor.

    Raises:
        ``error`` (a :class:`DanceBenchError`): missing, not a regular file, unreadable, or
            larger than the cap; the message names the file and ``what`` it should be.
    """
    path = check_regular(path, what, error, prefix)
    cap = CAPS[kind]
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as failure:
        raise error(f"{prefix}{path}: cannot read the {what} ({failure.strerror})") from None
    try:
        status = os.fstat(fd)
        kind_now = not_a_file(status.st_mode)
        if kind_now:
            raise error(f"{prefix}{path}: {kind_now}, not {_a(what)}")
        chunks, size = [], 0 if status.st_size <= cap else status.st_size
        while size <= cap:
            chunk = os.read(fd, min(cap + 1 - size, 16 * MIB))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as failure:
        raise error(f"{prefix}{path}: cannot read the {what} ({failure.strerror})") from None
    finally:
        os.close(fd)
    if size > cap:
        raise error(f"{prefix}{path}: larger than {cap // MIB} MiB, too large for {_a(what)}")
    return b"".join(chunks)


def read_text(path, what: str, kind: str, error=DanceBenchError, prefix: str = "",
              encoding: str = "utf-8") -> str:  # fmt: skip
    """:func:`read_bytes` decoded; a file that is not text in ``encoding`` raises ``error``
    naming the file and the byte offset."""
    data = read_bytes(path, what, kind, error, prefix)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as failure:
        raise error(f"{prefix}{path}: not {_a(what)}: not UTF-8 text (byte {failure.start})"
                    ) from None  # fmt: skip


def parse_json(text: str, path, what: str, error=DanceBenchError):
    """``text`` parsed as JSON; malformed or absurdly nested JSON (Python's parser recurses
    once per level) raises ``error`` naming the file."""
    import json

    try:
        return json.loads(text)
    except json.JSONDecodeError as failure:
        raise error(f"{path}: not valid JSON ({failure})") from None
    except RecursionError:
        raise error(f"{path}: not {_a(what)}: JSON nested too deep to be one") from None


__all__ = ["CAPS", "check_regular", "not_a_file", "parse_json", "read_bytes", "read_text"]
