"""glibc ``malloc`` settings that keep the tracker's per-frame arrays off ``mmap`` (speed only).

Every frame, CAF allocates and frees arrays of a few MB: 1000 warped 32x32 patches, their
sampling grid, two feature channels, the hidden layers. glibc serves an allocation above its
``mmap`` threshold with a fresh ``mmap`` and gives it back with ``munmap`` on ``free``, so the
pages are zero-filled anew; glibc also moves that threshold and trims the heap as it goes, so
the cost changes from run to run. Measured on the bundled clip (1000 particles): 200 - 600 minor
page faults a frame without these settings, 0 - 50 with them; with ``benchmarks/speed.py`` on
Car4 (2 threads): per-run medians of 14.6 - 19.7 ms per frame in one process without them,
14.2 - 15.4 ms with them. The
same effect is why PyTorch's CPU performance notes recommend jemalloc or tcmalloc.

:func:`keep_frame_buffers` sets ``M_MMAP_THRESHOLD`` to 16 MB (so those arrays come from the heap
and are reused) and ``M_TRIM_THRESHOLD`` to 64 MB (at most that much freed memory is kept
rather than given back). It changes no result, only where memory comes from. It is
process-wide, as ``torch.set_num_threads`` is, and it does nothing:

* off Linux/glibc (``mallopt`` missing);
* when the user chose already: ``MALLOC_MMAP_THRESHOLD_`` or ``MALLOC_TRIM_THRESHOLD_`` in the
  environment, or a preloaded allocator (``LD_PRELOAD``);
* when ``CAFTRACK_MALLOC_TUNING=0``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

#: glibc's mallopt parameter numbers (malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 16 << 20
TRIM_THRESHOLD = 64 << 20

_state: dict[str, bool] = {}


def keep_frame_buffers() -> bool:
    """Apply the settings once per process; ``True`` if they are in force (see the module doc)."""
    if "applied" not in _state:
        _state["applied"] = _apply()
    return _state["applied"]


def _apply() -> bool:
    env = os.environ
    if env.get("CAFTRACK_MALLOC_TUNING", "1") == "0" or not sys.platform.startswith("linux"):
        return False
    if env.get("LD_PRELOAD") or "MALLOC_MMAP_THRESHOLD_" in env or "MALLOC_TRIM_THRESHOLD_" in env:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    # the trim threshold first: setting either one stops glibc's own threshold adjustment
    return mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1 and mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
