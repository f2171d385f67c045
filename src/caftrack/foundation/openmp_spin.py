"""A shorter busy-wait for PyTorch's OpenMP threads, set before PyTorch loads (speed only).

PyTorch's Linux CPU build runs its parallel operators on GNU OpenMP (libgomp). After each
parallel region libgomp's worker threads spin (busy-wait) for ``GOMP_SPINCOUNT`` iterations before
they sleep: 300,000 when neither ``GOMP_SPINCOUNT`` nor ``OMP_WAIT_POLICY`` is set (the libgomp
manual, "GOMP_SPINCOUNT"; how long that takes depends on the CPU). caf-plus alternates PyTorch's
work (the encoders on the particles, the fine-tunings) with work on other threads (NanoTrack's two
searches run on onnxruntime in two Python threads at once) and with NumPy and OpenCV work, and the
spinning worker holds the core those need: in an isolated timing two searches after one matrix
product took 7.8 ms against 1.6 + 4.0 ms apart (``benchmarks/speed.py``'s header says whether this
setting is in force; docs/caf-plus.md "Speed" has the tracker's numbers with and without it).

:func:`shorten_openmp_spin` sets ``GOMP_SPINCOUNT`` to :data:`SPIN_COUNT` (20,000 spins, a fifteenth
of the default: enough to bridge the Python between the operators of one stage, not the
stages that run elsewhere; 2,000 measured no better, docs/caf-plus.md "Speed"). libgomp reads its
environment once, when it is loaded, i.e. at ``import torch``; importing caftrack does not import
torch, and ``caftrack/__init__.py`` calls this first. It changes no result (the same threads split
the same work), only how long idle threads spin. It does nothing, and says so (``False``):

* when PyTorch is already imported (too late: libgomp has read its environment);
* when the user chose already: ``GOMP_SPINCOUNT`` or ``OMP_WAIT_POLICY`` in the environment;
* when ``CAFTRACK_OPENMP_TUNING=0``.

Child processes (the benchmark's workers, Dask's local workers) inherit the environment. Builds
whose OpenMP is not libgomp (LLVM's libomp on macOS) ignore the variable.
"""

from __future__ import annotations

import os
import sys

#: libgomp's busy-wait iterations after a parallel region (its default is 300,000)
SPIN_COUNT = "20000"

_state: dict[str, bool] = {}


def shorten_openmp_spin() -> bool:
    """Set ``GOMP_SPINCOUNT`` once per process unless too late or chosen (module doc); ``True``
    if this call or an earlier one set it."""
    if "applied" not in _state:
        env = os.environ
        chosen = "GOMP_SPINCOUNT" in env or "OMP_WAIT_POLICY" in env
        off = env.get("CAFTRACK_OPENMP_TUNING", "1") == "0"
        _state["applied"] = not (chosen or off or "torch" in sys.modules)
        if _state["applied"]:
            env["GOMP_SPINCOUNT"] = SPIN_COUNT
    return _state["applied"]


__all__ = ["SPIN_COUNT", "shorten_openmp_spin"]
