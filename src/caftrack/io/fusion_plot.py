"""Plot CAF's fusion weights over a run, in the style of the paper's Fig. 7.

x = frame number (1-based), y = fusion weight a_j of Eq. (5) in [0, 1]; the gray-image model is
the black line, the gradient-image model the blue line, with a legend. Uses matplotlib's Agg
canvas directly (no ``pyplot``, no global backend switch), so it works headless and does not
disturb other plotting code in the same process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..atomic import atomic_path
from .track_log import LogRow, read_track_log


def _weights_from(data: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(frames, weight_gray, weight_gradient)`` from the inputs :func:`plot_fusion_weights` takes."""
    if isinstance(data, (str, Path)):
        data = read_track_log(data)
    if isinstance(data, Mapping):
        wg = np.asarray(data["weight_gray"], float).ravel()
        wd = np.asarray(data["weight_gradient"], float).ravel()
        fr = np.asarray(data["frame"], float).ravel() if "frame" in data else np.arange(1, len(wg) + 1, dtype=float)
    elif isinstance(data, tuple) and len(data) in (2, 3) and not isinstance(data[0], (LogRow, Mapping)):
        arrs = [np.asarray(a, float).ravel() for a in data]
        if len(arrs) == 2:
            wg, wd = arrs
            fr = np.arange(1, len(wg) + 1, dtype=float)
        else:
            fr, wg, wd = arrs
    else:
        rows = list(data)
        get = (lambda r, k: getattr(r, k)) if rows and isinstance(rows[0], LogRow) else (lambda r, k: r.get(k, np.nan))
        fr = np.asarray([get(r, "frame") for r in rows], float)
        wg = np.asarray([get(r, "weight_gray") for r in rows], float)
        wd = np.asarray([get(r, "weight_gradient") for r in rows], float)
    if not (len(fr) == len(wg) == len(wd)):
        raise ValueError(f"frames, weight_gray and weight_gradient differ in length: {len(fr)}, {len(wg)}, {len(wd)}")
    return fr, wg, wd


def plot_fusion_weights(
    log_rows_or_arrays: Any,
    out_png: str | Path,
    title: str | None = None,
    *,
    dpi: int = 120,
    figsize: Sequence[float] = (6.0, 3.2),
) -> Path:
    """Plot the two fusion weights and save a PNG (written atomically). Returns its path.

    ``log_rows_or_arrays`` is any of: a list of :class:`~caftrack.io.track_log.LogRow` (or
    dicts with ``frame``, ``weight_gray``, ``weight_gradient``); a path to a track-log CSV; a
    mapping with ``weight_gray``, ``weight_gradient`` (and optionally ``frame``) arrays; or a
    tuple ``(weight_gray, weight_gradient)`` / ``(frames, weight_gray, weight_gradient)``.
    NaN weights (the first frame, where no fusion happened yet) leave gaps.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fr, wg, wd = _weights_from(log_rows_or_arrays)
    fig = Figure(figsize=(float(figsize[0]), float(figsize[1])), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(fr, wg, color="black", linewidth=1.2, label="gray-image model")
    ax.plot(fr, wd, color="blue", linewidth=1.2, label="gradient-image model")
    ax.set_ylim(0.0, 1.0)
    if len(fr):
        lo, hi = float(np.nanmin(fr)), float(np.nanmax(fr))
        ax.set_xlim(lo, hi if hi > lo else lo + 1)
    ax.set_xlabel("frame")
    ax.set_ylabel("fusion weight")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(loc="upper right", fontsize=8, frameon=True)
    if title:
        ax.set_title(title)
    fig.tight_layout()

    out = Path(out_png)
    with atomic_path(out, mkdir=True) as tmp:
        fig.savefig(tmp, format="png")
    return out
