"""Reading input files once, so pipes, FIFOs and process substitution work.

A command often looks at an input twice: to tell what it is (a log, an FRF, a drive
file) and then to read it, and it hashes what it reads. A regular file can be opened
again; a pipe (``piezoid info <(cat log.csv)``), a FIFO or a character device cannot:
the second open finds it empty or waits for a writer forever. Every reader of an input
therefore goes through :func:`input_bytes`: a file that is not a regular file is read
to its end once and its bytes are kept for the rest of the process.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

__all__ = ["input_bytes", "input_head", "input_sha256", "input_text", "is_stream"]

#: Bytes of inputs that cannot be read twice, by the path as given.
_STREAMS: dict[str, bytes] = {}


def is_stream(path: str | Path) -> bool:
    """True for an input that can be read only once (a pipe, a FIFO, a device, a socket)."""
    key = os.fspath(path)
    if key in _STREAMS:
        return True
    try:
        mode = os.stat(key).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def input_bytes(path: str | Path) -> bytes:
    """The whole content of an input file, read once for a pipe or a FIFO.

    Raises the usual :class:`OSError` subclasses (``FileNotFoundError``,
    ``IsADirectoryError``, ...) for the caller to name.
    """
    key = os.fspath(path)
    if key in _STREAMS:
        return _STREAMS[key]
    stream = is_stream(key)
    with open(key, "rb") as fh:
        data = fh.read()
    if stream:
        _STREAMS[key] = data
    return data


def input_head(path: str | Path, size: int = 1 << 16) -> bytes:
    """The first ``size`` bytes of an input (all of a stream is read and kept)."""
    key = os.fspath(path)
    if key in _STREAMS or is_stream(key):
        return input_bytes(key)[:size]
    with open(key, "rb") as fh:
        return fh.read(size)


def input_text(path: str | Path, encoding: str = "utf-8") -> str:
    """The content of an input as text (``UnicodeDecodeError`` when it is not)."""
    return input_bytes(path).decode(encoding)


def input_sha256(path: str | Path) -> str:
    """SHA-256 of an input's content (hex)."""
    return hashlib.sha256(input_bytes(path)).hexdigest()
