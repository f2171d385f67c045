"""What native code (libjpeg, FFmpeg inside OpenCV) prints on file descriptor 2 while a call runs.

Some libraries report a failure only as a line on stderr and return as if nothing happened: libjpeg
decodes a corrupt JPEG with "Corrupt JPEG data" and gray rows; OpenCV's FFmpeg writer prints "Failed to
write frame" when the disk is full and goes on. :func:`captured_stderr` points fd 2 at a temporary
file for the duration of a ``with`` block and gives back what was written there, so the caller can
turn it into an error that names the file. One temporary file per process is reused (a few
microseconds a call); a process without fd 2 captures nothing.
"""

from __future__ import annotations

import os
import sys
import tempfile
from contextlib import contextmanager
from typing import Iterator

_sink: list = []  # (pid, temporary file)


@contextmanager
def captured_stderr(limit: int = 4096) -> Iterator[list[bytes]]:
    """``with captured_stderr() as out:`` runs the block with fd 2 redirected; afterwards
    ``out[0]`` holds the first ``limit`` bytes written to it (``b""`` if none)."""
    out = [b""]
    try:
        saved = os.dup(2)
    except OSError:
        yield out
        return
    if not _sink or _sink[0][0] != os.getpid():
        _sink[:] = [(os.getpid(), tempfile.TemporaryFile())]
    sink = _sink[0][1]
    sink.seek(0)
    sink.truncate()
    try:
        sys.stderr.flush()
        os.dup2(sink.fileno(), 2)
        yield out
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        sink.seek(0)
        out[0] = sink.read(limit)


__all__ = ["captured_stderr"]
