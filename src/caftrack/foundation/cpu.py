"""What this CPU can do for caftrack's arithmetic: bfloat16 units, the vector width in force, one line
of features to print beside every speed result, and the ``"auto"`` precision that follows from them.

bfloat16 matrix products are fast only where the CPU multiplies bfloat16 in hardware (AVX-512-BF16 or
AMX, recent server parts); everywhere else (AVX2 laptops and desktops, most x86 machines) PyTorch
emulates them and they are slower than float32 (caf-plus 0.8 on a 2-core AVX2 EPYC: 71 against 28 ms a
frame, issue 27). Two environment variables can hide units the CPU has, and both are honoured here so
that an emulated AVX2 run behaves as a real one would:

* ``ONEDNN_MAX_CPU_ISA`` (oneDNN, which runs PyTorch's bfloat16 and float32 ``linear`` on x86): the
  highest instruction set its kernels may use, e.g. ``AVX2``. Below ``AVX512_CORE_BF16`` oneDNN has no
  bfloat16 instructions and emulates them.
* ``ATEN_CPU_CAPABILITY`` (PyTorch's own vectorised kernels: element-wise operations, ``grid_sample``,
  reductions, sigmoid): ``default``, ``avx2`` or ``avx512``. ``avx2`` or ``default`` caps them below
  AVX-512, and with them every bfloat16 conversion.

onnxruntime (NanoTrack's networks) and OpenCV choose their kernels from the CPU's own flags; no
variable caps them, so an emulated AVX2 run still uses their AVX-512 kernels.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

#: oneDNN's ISA names in increasing order (its ``ONEDNN_MAX_CPU_ISA`` documentation); bfloat16 in
#: hardware from ``AVX512_CORE_BF16`` on
ONEDNN_ISAS: tuple[str, ...] = (
    "SSE41", "AVX", "AVX2", "AVX2_VNNI", "AVX2_VNNI_2", "AVX512_CORE", "AVX512_CORE_VNNI", "AVX512_CORE_BF16",
    "AVX10_1_512", "AVX512_CORE_FP16", "AVX10_1_512_AMX", "AVX512_CORE_AMX", "AVX10_1_512_AMX_FP16",
    "AVX512_CORE_AMX_FP16")
#: the flags of /proc/cpuinfo that :func:`features_line` reports (when present)
REPORTED_FLAGS: tuple[str, ...] = ("sse4_2", "avx", "fma", "avx2", "avx_vnni", "avx512f", "avx512_vnni",
                                   "avx512_bf16", "amx_bf16", "amx_tile", "asimd", "sve", "bf16")

_logger = logging.getLogger("caftrack")
_said: set[str] = set()


def _cpu_has_bfloat16_units() -> bool:
    """The CPU's own answer (PyTorch's cpuinfo): AVX-512-BF16 or AMX tiles."""
    import torch

    cpu = torch.cpu
    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(cpu, name, lambda: False)()) for name in checks)


def capped_below_bfloat16(env: dict[str, str] | os._Environ | None = None) -> str | None:
    """The environment variable (``NAME=value``) that caps the kernels below bfloat16 units, or None."""
    env = os.environ if env is None else env
    onednn = env.get("ONEDNN_MAX_CPU_ISA", env.get("DNNL_MAX_CPU_ISA", "")).strip().upper()
    if onednn and onednn != "ALL" and onednn in ONEDNN_ISAS \
            and ONEDNN_ISAS.index(onednn) < ONEDNN_ISAS.index("AVX512_CORE_BF16"):
        name = "ONEDNN_MAX_CPU_ISA" if "ONEDNN_MAX_CPU_ISA" in env else "DNNL_MAX_CPU_ISA"
        return f"{name}={env[name]}"
    aten = env.get("ATEN_CPU_CAPABILITY", "").strip().lower()
    if aten in ("default", "avx2"):
        return f"ATEN_CPU_CAPABILITY={env['ATEN_CPU_CAPABILITY']}"
    return None


def bfloat16_is_native() -> bool:
    """Whether bfloat16 matrix products run on hardware units here: the CPU has AVX-512-BF16 or AMX
    and neither ``ONEDNN_MAX_CPU_ISA`` nor ``ATEN_CPU_CAPABILITY`` caps the kernels below them."""
    return capped_below_bfloat16() is None and _cpu_has_bfloat16_units()


#: the precisions of the classifiers' matrix products (and of training, ``TrainConfig.precision``)
PRECISIONS: tuple[str, ...] = ("float32", "bfloat16")
#: the tracker's precisions: those, or "auto" = bfloat16 where the CPU multiplies it in hardware
#: (AVX-512-BF16, AMX) and float32 elsewhere (:func:`resolve_precision`)
TRACK_PRECISIONS: tuple[str, ...] = (*PRECISIONS, "auto")


def resolve_precision(value: str) -> str:
    """``"auto"`` -> ``"bfloat16"`` where :func:`bfloat16_is_native`, else ``"float32"``; any other
    value as it is."""
    if value != "auto":
        return value
    return "bfloat16" if bfloat16_is_native() else "float32"


def warn_once(key: str, message: str) -> None:
    """One line on the ``caftrack`` logger (stderr when logging is not configured: no source line),
    once per process and ``key``."""
    if key in _said:
        return
    _said.add(key)
    _logger.warning("caftrack: %s", message)


def _cpuinfo() -> dict[str, str]:
    """The first value of each key of /proc/cpuinfo (Linux; empty elsewhere)."""
    out: dict[str, str] = {}
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return out
    for line in text.splitlines():
        key, _, value = line.partition(":")
        out.setdefault(key.strip(), value.strip())
    return out


def cpu_flags() -> set[str]:
    """The CPU's flags from /proc/cpuinfo (x86 ``flags``, Arm ``Features``; an empty set elsewhere)."""
    info = _cpuinfo()
    return set((info.get("flags") or info.get("Features") or "").split())


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, or the platform's processor string."""
    import platform

    return _cpuinfo().get("model name") or platform.processor() or platform.machine()


def features_line() -> str:
    """One line for every speed result: the CPU, its vector and bfloat16 flags, the caps in force
    and what ``"auto"`` resolves to."""
    flags = cpu_flags()
    have = [f for f in REPORTED_FLAGS if f in flags]
    caps = [f"{k}={os.environ[k]}" for k in ("ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA")
            if k in os.environ]
    return (f"cpu: {cpu_model()}, {os.cpu_count()} logical cores; flags: {' '.join(have) or 'unknown'}; "
            f"caps: {' '.join(caps) or 'none'}; bfloat16 units in use: {'yes' if bfloat16_is_native() else 'no'}"
            f" (precision auto = {resolve_precision('auto')})")


__all__ = ["bfloat16_is_native", "capped_below_bfloat16", "cpu_flags", "features_line", "resolve_precision",
           "warn_once"]
