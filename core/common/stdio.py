"""Muting what C/C++ libraries (the engines, libsndfile's decoders) print straight to
the file descriptors of the process."""

from __future__ import annotations

import ctypes
import os
from contextlib import contextmanager

_libc = ctypes.CDLL(None)


@contextmanager
def quiet_stderr():
    """Silence file descriptor 2 (C-level writes included) for the duration of the block."""
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
            _libc.fflush(None)  # drop what C stdio buffered while muted
    finally:
        os.dup2(saved, 2)
        os.close(saved)
