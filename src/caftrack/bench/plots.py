"""OTB-style success and precision plots (the paper's Figs. 4-5, the OTB toolkit's ``perfPlot``).

Success plot: x = overlap threshold 0..1, y = success rate; legend ``Name [AUC]``.
Precision plot: x = location error threshold 0..50 px, y = precision; legend ``Name [P@20]``.
Legends are sorted by score, best first (as the toolkit ranks them); titles are
``Success plots of OPE`` / ``Precision plots of OPE`` for all sequences and
``... of OPE - IV (n)`` per attribute. matplotlib's Agg canvas is used directly (no pyplot).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal, Mapping

import numpy as np

from ..foundation.atomic import atomic_path
from .scoring import PRECISION_THRESHOLDS, SUCCESS_THRESHOLDS

_STYLES = [("-", None), ("--", None), ("-.", None), (":", None)]


def plot_curves(
    curves: Mapping[str, tuple[np.ndarray, float]],
    kind: str,
    out_png: str | os.PathLike,
    title: str,
    dpi: int = 110,
) -> Path:
    """One OTB plot. ``curves``: ``name -> (curve, score)``; ``kind``: ``success`` or ``precision``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if kind not in ("success", "precision"):
        raise ValueError(f"kind must be success or precision, got {kind!r}")
    xs = SUCCESS_THRESHOLDS if kind == "success" else PRECISION_THRESHOLDS
    items = [(n, c, s) for n, (c, s) in curves.items() if not math.isnan(s)]
    items.sort(key=lambda t: (-t[2], t[0]))
    outside = len(items) > 10  # a long legend goes beside the axes instead of over the curves
    height = max(4.2, 0.175 * len(items) + 0.5) if outside else 4.2
    fig = Figure(figsize=(7.6 if outside else 5.2, height), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colors = [f"C{i % 10}" for i in range(len(items))]
    for i, (name, curve, score) in enumerate(items):
        ls = _STYLES[(i // 10) % len(_STYLES)][0]
        ax.plot(xs, curve, ls, color=colors[i], linewidth=1.6, label=f"{name} [{score:.3f}]")
    ax.set_xlim(float(xs[0]), float(xs[-1]))
    ax.set_ylim(0.0, 1.0)
    loc: Literal["lower left", "lower right"]
    if kind == "success":
        ax.set_xlabel("Overlap threshold")
        ax.set_ylabel("Success rate")
        loc = "lower left"
    else:
        ax.set_xlabel("Location error threshold")
        ax.set_ylabel("Precision")
        loc = "lower right"
    ax.set_title(title)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if items and outside:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=True, borderaxespad=0.0)
    elif items:
        ax.legend(loc=loc, fontsize=7, frameon=True)
    fig.tight_layout()
    out = Path(out_png)
    with atomic_path(out, mkdir=True) as tmp:
        fig.savefig(tmp, format="png")
    return out


def plot_title(kind: str, code: str | None, n: int) -> str:
    """``Success plots of OPE`` (all sequences) or ``Success plots of OPE - IV (n)``."""
    base = f"{'Success' if kind == 'success' else 'Precision'} plots of OPE"
    return base if code is None else f"{base} - {code} ({n})"
