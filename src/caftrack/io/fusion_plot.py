"""Plot CAF's fusion weights over a run, in the style of the paper's Fig. 7.

x = frame number (1-based), y = fusion weight a_j of Eq. (5) in [0, 1]; the gray-image model is
the black line, the gradient-image model the blue line (caf-plus: the correlation filter red, the
colour model green), with a legend. Uses matplotlib's Agg
canvas directly (no ``pyplot``, no global backend switch), so it works headless and does not
disturb other plotting code in the same process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..foundation.atomic import atomic_path
from .track_log import WEIGHT_COLUMNS, LogRow, read_track_log

#: line colour and legend label of each fusion weight (the paper's Fig. 7 colours first)
STYLE = {
    "weight_gray": ("black", "gray-image model"),
    "weight_gradient": ("blue", "gradient-image model"),
    "weight_dcf": ("red", "correlation filter"),
    "weight_color": ("green", "colour model"),
}


def _weights_from(data: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(frames, {column: weights})`` from the inputs :func:`plot_fusion_weights` takes; only
    the weight columns with at least one finite value."""
    if isinstance(data, (str, Path)):
        data = read_track_log(data)
    cols: dict[str, np.ndarray] = {}
    if isinstance(data, Mapping):
        cols = {k: np.asarray(data[k], float).ravel() for k in WEIGHT_COLUMNS if k in data}
        n = len(next(iter(cols.values()))) if cols else 0
        fr = np.asarray(data["frame"], float).ravel() if "frame" in data else np.arange(1, n + 1, dtype=float)
    elif isinstance(data, tuple) and len(data) in (2, 3) and not isinstance(data[0], (LogRow, Mapping)):
        arrs = [np.asarray(a, float).ravel() for a in data]
        if len(arrs) == 2:
            arrs = [np.arange(1, len(arrs[0]) + 1, dtype=float), *arrs]
        fr = arrs[0]
        cols = {"weight_gray": arrs[1], "weight_gradient": arrs[2]}
    else:
        rows = list(data)
        get = (lambda r, k: getattr(r, k)) if rows and isinstance(rows[0], LogRow) else (lambda r, k: r.get(k, np.nan))
        fr = np.asarray([get(r, "frame") for r in rows], float)
        cols = {k: np.asarray([get(r, k) for r in rows], float) for k in WEIGHT_COLUMNS}
    lengths = {len(fr), *(len(v) for v in cols.values())}
    if len(lengths) > 1:
        raise ValueError(f"frames and fusion weights differ in length: {sorted(lengths)}")
    present = {k: v for k, v in cols.items() if np.isfinite(v).any()}
    return fr, present or {k: v for k, v in cols.items() if k in ("weight_gray", "weight_gradient")}


def plot_fusion_weights(
    log_rows_or_arrays: Any,
    out_png: str | Path,
    title: str | None = None,
    *,
    dpi: int = 120,
    figsize: Sequence[float] = (6.0, 3.2),
) -> Path:
    """Plot the fusion weights (two for CAF, four for caf-plus) and save a PNG (written
    atomically). Returns its path.

    ``log_rows_or_arrays`` is any of: a list of :class:`~caftrack.io.track_log.LogRow` (or
    dicts with ``frame`` and ``weight_*`` keys); a path to a track-log CSV; a mapping with
    ``weight_*`` (and optionally ``frame``) arrays; or a tuple ``(weight_gray, weight_gradient)``
    / ``(frames, weight_gray, weight_gradient)``. Weights that are NaN on every frame (the
    classifiers a tracker does not have) are not drawn; NaN on some frames (the first frame,
    where no fusion happened yet) leave gaps.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fr, weights = _weights_from(log_rows_or_arrays)
    fig = Figure(figsize=(float(figsize[0]), float(figsize[1])), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for key, w in weights.items():
        color, label = STYLE[key]
        ax.plot(fr, w, color=color, linewidth=1.2 if len(weights) <= 2 else 0.9, label=label)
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
