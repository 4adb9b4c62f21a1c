"""Muting what C/C++ libraries (the engines, libsndfile's decoders) print straight to
the file descriptors of the process."""

from __future__ import annotations

import ctypes
import os
import sys
from contextlib import contextmanager

_libc = ctypes.CDLL(None)


@contextmanager
def _quiet(fd: int):
    """Silence file descriptor ``fd`` (C-level writes included) for the duration of the block."""
    try:
        saved = os.dup(fd)
    except OSError:  # no such descriptor at all: nothing to silence
        yield
        return
    for stream in (sys.stdout, sys.stderr):  # what Python buffered goes out first
        if stream is not None:
            stream.flush()
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
            _libc.fflush(None)  # drop what C stdio buffered while muted
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def quiet_stderr():
    """Silence file descriptor 2 (C-level writes included) for the duration of the block."""
    return _quiet(2)


def quiet_stdout():
    """Silence file descriptor 1 (C-level writes included) for the duration of the block."""
    return _quiet(1)
