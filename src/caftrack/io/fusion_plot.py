"""Plot CAF's fusion weights over a run, in the style of the paper's Fig. 7.

x = frame number (1-based), y = fusion weight a_j of Eq. (5) in [0, 1], one line per classifier
of the run (:mod:`caftrack.io.classifier_style`: the gray-image model black and the
gradient-image model blue as in Fig. 7; caf-plus's correlation filter red, colour model green),
with a legend. Uses matplotlib's Agg
canvas directly (no ``pyplot``, no global backend switch), so it works headless and does not
disturb other plotting code in the same process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..foundation.atomic import atomic_path
from .classifier_style import style
from .track_log import WEIGHT_PREFIX, LogRow, read_track_log, weight_names


def _weights_from(data: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(frames, {classifier: weights})`` from the inputs :func:`plot_fusion_weights` takes; only
    the classifiers with at least one finite weight."""
    if isinstance(data, (str, Path)):
        data = read_track_log(data)
    cols: dict[str, np.ndarray] = {}
    if isinstance(data, Mapping):
        cols = {k[len(WEIGHT_PREFIX):]: np.asarray(v, float).ravel() for k, v in data.items()
                if k.startswith(WEIGHT_PREFIX)}
        n = len(next(iter(cols.values()))) if cols else 0
        fr = np.asarray(data["frame"], float).ravel() if "frame" in data else np.arange(1, n + 1, dtype=float)
    elif isinstance(data, tuple) and len(data) in (2, 3) and not isinstance(data[0], (LogRow, Mapping)):
        arrs = [np.asarray(a, float).ravel() for a in data]
        if len(arrs) == 2:
            arrs = [np.arange(1, len(arrs[0]) + 1, dtype=float), *arrs]
        fr = arrs[0]
        cols = {"gray": arrs[1], "gradient": arrs[2]}
    else:
        rows = [r if isinstance(r, LogRow) else LogRow(**_row_args(r)) for r in data]
        fr = np.asarray([r.frame for r in rows], float)
        cols = {n: np.asarray([r.weights.get(n, np.nan) for r in rows], float) for n in weight_names(rows)}
    lengths = {len(fr), *(len(v) for v in cols.values())}
    if len(lengths) > 1:
        raise ValueError(f"frames and fusion weights differ in length: {sorted(lengths)}")
    return fr, {k: v for k, v in cols.items() if np.isfinite(v).any()}


def _row_args(r: Mapping[str, Any]) -> dict[str, Any]:
    """LogRow arguments of a mapping with ``frame`` and ``weight_<name>`` keys (other values unused)."""
    weights = {k[len(WEIGHT_PREFIX):]: float(v) for k, v in r.items() if k.startswith(WEIGHT_PREFIX)}
    return {"frame": int(r.get("frame", 0)), "x": np.nan, "y": np.nan, "w": np.nan, "h": np.nan, "weights": weights}


def plot_fusion_weights(
    log_rows_or_arrays: Any,
    out_png: str | Path,
    title: str | None = None,
    *,
    dpi: int = 120,
    figsize: Sequence[float] = (6.0, 3.2),
) -> Path:
    """Plot the fusion weights (one line per classifier: two for CAF, four for caf-plus) and save a
    PNG (written atomically). Returns its path.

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
    for k, (name, w) in enumerate(weights.items()):
        s = style(name, k)
        ax.plot(fr, w, color=s.line, linewidth=1.2 if len(weights) <= 2 else 0.9, label=s.label)
    ax.set_ylim(0.0, 1.0)
    if len(fr):
        lo, hi = float(np.nanmin(fr)), float(np.nanmax(fr))
        ax.set_xlim(lo, hi if hi > lo else lo + 1)
    ax.set_xlabel("frame")
    ax.set_ylabel("fusion weight")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if weights:
        ax.legend(loc="upper right", fontsize=8, frameon=True)
    if title:
        ax.set_title(title)
    fig.tight_layout()

    out = Path(out_png)
    with atomic_path(out, mkdir=True) as tmp:
        fig.savefig(tmp, format="png")
    return out
