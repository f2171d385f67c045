"""``index.html``: the report of :mod:`caftrack.bench.report` as one page to look at.

The page is self-contained: inline CSS, no script, no font or file from the network; every image
is a file beside it (``plots/*.png`` and ``fusion/*.png`` as :func:`~caftrack.bench.report.write_report`
names them, ``thumbs/*.jpg``), referenced by a relative path, so the report folder can be
copied, zipped or served as it is. Sections:

* overall success and precision plots (Figs. 4-5 style);
* Table 1 (precision at 20 px) and Table 2 (success AUC), ``score/rank`` cells, the best bold;
* frames/s and the spread over seeds;
* the per-attribute plots;
* per sequence: a thumbnail of the first frame with the ground-truth box the trackers start
  from, one of the last frame with every tracker's final box (colours as in the legend) and the
  ground truth (white), and each tracker's AUC / precision (the best bold);
* the fusion-weight curves (Fig. 7 style) of the CAF trackers of the run, from their
  ``<Seq>.frames.csv`` logs.
"""

from __future__ import annotations

import html
import math
import os
import time
from pathlib import Path
from typing import Sequence as Seq

import numpy as np

from ..foundation.atomic import atomic_path, atomic_write_text
from ..foundation.errors import CaftrackError
from ..io.otb import ATTRIBUTE_NAMES, ATTRIBUTES
from .datasets import Sequence, load_otb_sequence
from .formats import find_results_file
from .layout import data_folders, read_manifest
from .report import (
    NDIGITS,
    ROWS,
    SPEED_HEADER,
    ColumnKind,
    Report,
    caf_logs,
    fusion_file,
    fusion_notes,
    plot_file,
    rank_scores,
    speed_rows,
)
from .scoring import Metric

THUMB_WIDTH = 320

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0 auto; max-width: 1400px;
       padding: 0 24px 48px; color: #1d1d1f; background: #fff; }
h1 { font-size: 26px; margin: 24px 0 4px; } h2 { font-size: 20px; margin: 32px 0 8px; border-bottom: 1px solid #ddd; }
p.meta, p.note { color: #555; margin: 4px 0; } p.note { color: #8a4b00; }
table { border-collapse: collapse; font-size: 13px; margin: 8px 0; }
th, td { border: 1px solid #d0d0d0; padding: 3px 7px; text-align: right; white-space: nowrap; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; } tr:nth-child(even) td { background: #fafafa; }
td strong { color: #000; }
.scroll { overflow-x: auto; }
.plots { display: flex; flex-wrap: wrap; gap: 12px; align-items: flex-start; }
.plots figure { margin: 0; flex: 0 1 600px; } .plots img { width: 100%; height: auto; border: 1px solid #eee; }
.pair { display: flex; gap: 8px; flex: 0 1 604px; } .pair figure { flex: 1 1 0; }
.plots.small figure { flex: 0 1 395px; }
figcaption { font-size: 12px; color: #555; text-align: center; }
.thumb { display: block; border: 1px solid #ccc; }
.legend span { display: inline-block; margin: 2px 10px 2px 0; font-size: 13px; }
.sw { display: inline-block; width: 12px; height: 12px; margin-right: 4px; vertical-align: -1px;
      border: 1px solid #555; }
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _palette(n: int) -> list[tuple[int, int, int]]:
    """``n`` distinct RGB colours (matplotlib's tab10 then tab20b)."""
    from matplotlib import colormaps

    base = [colormaps["tab10"](i)[:3] for i in range(10)] + [colormaps["tab20b"](i)[:3] for i in range(20)]
    out = []
    for i in range(n):
        r, g, b = (int(round(255 * c)) for c in base[i % len(base)])
        out.append((r, g, b))
    return out


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(rgb)


def _img(src: str, alt: str, cls: str | None = None) -> str:
    c = f' class="{cls}"' if cls else ""
    return f'<img src="{_e(src)}" alt="{_e(alt)}"{c}>'


def _score_cells(vals: Seq[float], ndigits: int = NDIGITS) -> list[str]:
    """``score/rank`` cells, rank 1 in bold, NaN as ``-`` (the paper's layout)."""
    out = []
    for v, r in zip(vals, rank_scores(vals, ndigits)):
        if r is None:
            out.append("<td>-</td>")
        else:
            cell = f"{float(v):.{ndigits}f}/{r}"
            out.append(f"<td><strong>{cell}</strong></td>" if r == 1 else f"<td>{cell}</td>")
    return out


def _table(report: Report, metric: Metric) -> str:
    head = "".join(f"<th>{_e(c.name)}</th>" for c in report.columns)
    rows = []
    for row, n, vals in report.table(metric):
        label = "Overall" if row == "Overall" else f'<abbr title="{_e(ATTRIBUTE_NAMES[row])}">{row}</abbr>'
        cells = "".join(_score_cells(vals)) if n else "".join("<td>-</td>" for _ in vals)
        rows.append(f'<tr><td class="l">{label} ({n})</td>{cells}</tr>')
    return f'<div class="scroll"><table><tr><th class="l"></th>{head}</tr>{"".join(rows)}</table></div>'


def _speed_table(report: Report) -> str:
    rows = [f'<tr><td class="l">{_e(r[0])}</td>' + "".join(f"<td>{x}</td>" for x in r[1:]) + "</tr>"
            for c, r in zip(report.columns, speed_rows(report))
            if c.kind is ColumnKind.RUN]  # published results carry no timings and no seeds
    head = "".join(f"<th>{h}</th>" for h in SPEED_HEADER)
    return f'<table><tr><th class="l">tracker</th>{head}</tr>{"".join(rows)}</table>'


def _plot_figure(out: Path, fname: str, caption: str) -> str:
    """A figure linking to its full-size image, or ``""`` when the file is not there."""
    if not (out / fname).is_file():
        return ""
    return f'<figure><a href="{_e(fname)}">{_img(fname, caption)}</a><figcaption>{_e(caption)}</figcaption></figure>'


# ----------------------------------------------------------------------------- sequences


def _load_sequences(names, runs, root, annotations) -> dict[str, Sequence]:
    """``name -> Sequence`` for the names whose frames can be found (thumbnails); others left out."""
    manifest = read_manifest(runs) if runs is not None else {}
    root, ann = data_folders(manifest, root, annotations)
    out: dict[str, Sequence] = {}
    if root is None or not root.is_dir():
        return out
    for n in names:
        try:
            out[n] = load_otb_sequence(root, n, attributes=None, annotations=ann)
        except CaftrackError:
            continue
    return out


def _thumbnail(image: np.ndarray, boxes, out: Path) -> None:
    """BGR ``image`` (``Sequence.read_frame``) scaled to :data:`THUMB_WIDTH` px with ``boxes`` =
    [(0-based box, RGB, width)]."""
    import cv2

    scale = THUMB_WIDTH / image.shape[1]
    small = cv2.resize(image, (THUMB_WIDTH, max(1, int(round(image.shape[0] * scale)))), interpolation=cv2.INTER_AREA)
    for box, rgb, width in boxes:
        if box is None or not np.all(np.isfinite(box)) or box[2] <= 0 or box[3] <= 0:
            continue
        x, y, w, h = (float(v) * scale for v in box)
        cv2.rectangle(small, (int(round(x)), int(round(y))), (int(round(x + w)), int(round(y + h))),
                      (int(rgb[2]), int(rgb[1]), int(rgb[0])), width, lineType=cv2.LINE_AA)
    ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 88])
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
        raise CaftrackError(f"cannot encode thumbnail {out}")
    with atomic_path(out, mkdir=True) as tmp:
        tmp.write_bytes(buf.tobytes())


def _best_cell(v: float, best: float) -> str:
    """A 3-decimal cell, bold when it equals ``best`` as printed."""
    return f"<td><strong>{v:.3f}</strong></td>" if round(v, 3) == round(best, 3) else f"<td>{v:.3f}</td>"


def _sequence_section(report: Report, out: Path, runs, root, annotations, colors) -> str:
    from ..io.results import read_boxes

    seqs = _load_sequences(report.sequences, runs, root, annotations)
    head = "".join(f'<th colspan="2">{_e(c.name)}</th>' for c in report.columns)
    sub = "".join("<th>AUC</th><th>P@20</th>" for _ in report.columns)
    rows = []
    for n in report.sequences:
        attrs = ",".join(a for a in ATTRIBUTES if a in report.attributes.get(n, ())) or "-"
        first = last = '<td class="l">frames not found</td>'
        seq = seqs.get(n)
        if seq is not None:
            try:
                gt_first, gt_last = seq.ground_truth[0], seq.ground_truth[-1]
                f1 = f"thumbs/{n}_first.jpg"
                _thumbnail(seq.read_frame(0), [(gt_first, (255, 255, 255), 2)], out / f1)
                finals = []
                for c, rgb in zip(report.columns, colors):
                    p = find_results_file(c.folder, n)
                    if p is not None:
                        b = read_boxes(p)
                        finals.append((b[-1] if len(b) else None, rgb, 1))
                fl = f"thumbs/{n}_last.jpg"
                _thumbnail(seq.read_frame(len(seq) - 1), [(gt_last, (255, 255, 255), 3)] + finals, out / fl)
                first = f"<td>{_img(f1, f'{n}: first frame, ground truth', cls='thumb')}</td>"
                last = f"<td>{_img(fl, f'{n}: frame {len(seq)}, final boxes', cls='thumb')}</td>"
            except CaftrackError as exc:
                first = last = f'<td class="l">{_e(exc)}</td>'
        aucs = [c.score.sequences[n].auc for c in report.columns]
        precs = [c.score.sequences[n].precision20 for c in report.columns]
        best_a, best_p = np.nanmax(aucs), np.nanmax(precs)
        cells = []
        for auc, prec in zip(aucs, precs):
            cells.append(_best_cell(auc, best_a))
            cells.append(_best_cell(prec, best_p))
        rows.append(f'<tr><td class="l">{_e(n)}</td><td class="l">{attrs}</td>{first}{last}{"".join(cells)}</tr>')
    legend = "".join(
        f'<span><i class="sw" style="background:{_hex(rgb)}"></i>{_e(c.name)}</span>'
        for c, rgb in zip(report.columns, colors)
    )
    legend += '<span><i class="sw" style="background:#fff"></i>ground truth</span>'
    return (
        f'<p class="legend">{legend}</p><div class="scroll"><table>'
        f'<tr><th class="l" rowspan="2">sequence</th><th class="l" rowspan="2">attributes</th>'
        f'<th rowspan="2">first frame (ground truth)</th><th rowspan="2">last frame (final boxes)</th>{head}</tr>'
        f'<tr>{sub}</tr>{"".join(rows)}</table></div>'
    )


def _fusion_section(report: Report, out: Path, runs, fusion_seqs) -> str:
    from ..io.fusion_plot import plot_fusion_weights
    from ..io.track_log import read_track_log

    if runs is None:
        return '<p class="meta">No run folder: no per-frame logs.</p>'
    seqs = list(fusion_seqs) if fusion_seqs else list(report.sequences)
    logs = caf_logs(report, runs)
    figs = []
    for c in report.columns:
        for s in seqs:
            p = logs.get(c.name, {}).get(s)
            if p is None:
                continue
            rows = read_track_log(p)
            if not any(math.isfinite(w) for r in rows for w in r.weights.values()):
                continue
            fname = fusion_file(c.name, s)  # drawn now: a file of an earlier report may be stale
            plot_fusion_weights(rows, out / fname, title=f"{c.name}: fusion weights, {s}")
            figs.append(_plot_figure(out, fname, f"{c.name}, {s}"))
    notes = "".join(f'<p class="note">{_e(n)}</p>' for n in fusion_notes(report, runs, fusion_seqs)) \
        if fusion_seqs else ""
    if not figs:
        return notes + '<p class="meta">No CAF per-frame logs with fusion weights for these sequences.</p>'
    return f'{notes}<div class="plots small">{"".join(figs)}</div>'


# ----------------------------------------------------------------------------- the page


def write_html(
    report: Report,
    out: str | os.PathLike,
    runs: str | os.PathLike | None = None,
    root: str | os.PathLike | None = None,
    annotations: str | os.PathLike | None = None,
    fusion_seqs: Seq[str] = (),
    title: str = "OTB one-pass evaluation",
    plots: bool = True,
) -> Path:
    """Write ``out/index.html`` (and its thumbnails and fusion plots) for ``report``.

    With ``plots`` the success/precision plots are the ones :func:`~caftrack.bench.report.write_report`
    wrote into ``out/plots`` with ``plots=True``; without, the page says they were not drawn (files
    left in ``out/plots`` by an earlier report are not shown). Frames for the thumbnails come
    from ``root`` (default: the run's ``manifest.json``). Returns the page's path.
    """
    from importlib.metadata import PackageNotFoundError, version

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    colors = _palette(len(report.columns))
    try:
        ver = version("caftrack")
    except PackageNotFoundError:  # pragma: no cover
        ver = "?"
    counts = report.counts()
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="meta">{len(report.columns)} trackers on {len(report.sequences)} sequences: '
        f'{_e(", ".join(report.sequences))}. Scored with the OTB toolkit v1.0 rules; cells are '
        f"<code>score/rank</code>, the best in bold. Page made by caftrack {_e(ver)}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}.</p>",
        f'<p class="meta">{_e(report.versions_line())}</p>',
    ]
    parts += [f'<p class="note">note: {_e(n)}</p>' for n in report.notes]

    overall = "" if not plots else _plot_figure(
        out, plot_file("success", "Overall"), "Success plot, all sequences") + _plot_figure(
        out, plot_file("precision", "Overall"), "Precision plot, all sequences")
    parts.append("<h2>Success and precision (Figs. 4-5)</h2>")
    parts.append(f'<div class="plots">{overall}</div>' if overall
                 else '<p class="meta">Plots not drawn (--no-plots).</p>')
    parts += ["<h2>Table 1. Precision (at 20 px)</h2>", _table(report, Metric.PRECISION)]
    parts += ["<h2>Table 2. Success rate (AUC)</h2>", _table(report, Metric.AUC)]
    parts += ["<h2>Speed and seeds</h2>", _speed_table(report)]

    pairs = []
    for row in ROWS[1:]:
        if counts[row] and plots:
            pair = "".join(
                _plot_figure(out, plot_file(kind, row), f"{kind}, {ATTRIBUTE_NAMES[row]} ({counts[row]})")
                for kind in ("success", "precision")
            )
            if pair:
                pairs.append(f'<div class="pair">{pair}</div>')
    parts.append("<h2>Per attribute</h2>")
    parts.append(f'<div class="plots">{"".join(pairs)}</div>' if pairs
                 else '<p class="meta">No per-attribute plots.</p>')
    parts += ["<h2>Per sequence</h2>", _sequence_section(report, out, runs, root, annotations, colors)]
    parts += ["<h2>Fusion weights of the CAF trackers (Fig. 7)</h2>", _fusion_section(report, out, runs, fusion_seqs)]
    parts.append("</body></html>")
    path = out / "index.html"
    atomic_write_text(path, "\n".join(parts) + "\n", mkdir=True)
    return path
