"""Score a run folder and lay it out like the paper's evaluation (Section IV.B).

* Table 1 (precision at 20 px) and Table 2 (success AUC): rows Overall + the 11 OTB attributes
  in the paper's order (IV OPR SV OCC DEF MB FM IPR OV BC LR) with the number of sequences per
  attribute, one column per tracker, each cell ``score/rank`` and the best in bold, exactly the
  paper's layout ("the best result is shown in bold, and the ranking is shown after '/'").
  Ranks are competition ranks ("1224") on the scores as printed (3 decimals), which is how the
  paper's ties read (Table 1 Overall: MIL and MTT both 0.475/8, next 0.471/10; Table 2 MB: CAF
  and OAB both 0.363/2). Every tied best is bold. A row whose attribute has no sequence in the
  covered set is ``-``.
* OTB-style success and precision plots, overall and per attribute (Figs. 4-5, toolkit
  ``perfPlot``), via :mod:`caftrack.bench.plots`.
* A per-sequence table (AUC and precision at 20 px, per tracker), mean frames/s per tracker
  (per-sequence ``frames / sum of per-frame seconds``, averaged over sequences, as the OTB
  benchmark reports speed), mean and std over seeds where there are several, and the fusion
  weight curves of Fig. 7 for chosen sequences (from ``<Seq>.frames.csv``).

Scores follow the official toolkit v1.0 rules (:mod:`caftrack.bench.scoring`). Published
results (``--published DIR``: one sub-folder per tracker) are scored on the same sequences
the run covers, so all columns compare like with like.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence as Seq

import numpy as np

from ..errors import AnnotationError, CaftrackError, DatasetError
from ..io.atomic import atomic_write_text
from .datasets import ATTRIBUTE_NAMES, ATTRIBUTES
from .runner import (
    frames_log_path,
    job_dir,
    list_seeds,
    read_manifest,
    results_path,
    times_path,
)
from .scoring import TrackerScore, score_sequence

ROWS = ("Overall",) + ATTRIBUTES
NDIGITS = 3


# ----------------------------------------------------------------------------- ranking


def rank_scores(scores: Seq[float], ndigits: int = NDIGITS) -> list[int | None]:
    """Competition ranks (higher is better; ties share the best rank, the next rank skips).

    Scores are compared as printed (rounded to ``ndigits``); NaN gets ``None``.
    ``rank_scores([0.5, 0.7, 0.5, 0.4]) == [2, 1, 2, 4]``.
    """
    vals = [None if (s is None or math.isnan(s)) else round(float(s), ndigits) for s in scores]
    out: list[int | None] = []
    for v in vals:
        out.append(None if v is None else 1 + sum(1 for w in vals if w is not None and w > v))
    return out


def format_row(scores: Seq[float], markdown: bool = True, ndigits: int = NDIGITS) -> list[str]:
    """``score/rank`` cells; rank-1 cells bold (``**0.637/1**``) in Markdown; NaN -> ``-``."""
    ranks = rank_scores(scores, ndigits)
    cells = []
    for s, r in zip(scores, ranks):
        if r is None:
            cells.append("-")
            continue
        cell = f"{float(s):.{ndigits}f}/{r}"
        cells.append(f"**{cell}**" if (markdown and r == 1) else cell)
    return cells


# ----------------------------------------------------------------------------- data


@dataclass
class Column:
    """One tracker column: its scores (seed 0 / published), per-seed scores, speed."""

    name: str
    source: str  # "run" or the published folder
    score: TrackerScore
    seed_scores: dict[int, TrackerScore] = field(default_factory=dict)
    fps: float = float("nan")

    def value(self, metric: str, row: str) -> tuple[float, int]:
        c = self.score.overall() if row == "Overall" else self.score.attribute(row)
        return (c.auc if metric == "auc" else c.precision20), c.n_sequences


@dataclass
class Report:
    columns: list[Column]
    sequences: list[str]
    attributes: dict[str, frozenset[str]]
    notes: list[str]

    def counts(self) -> dict[str, int]:
        n = {"Overall": len(self.sequences)}
        for a in ATTRIBUTES:
            n[a] = sum(a in self.attributes.get(s, ()) for s in self.sequences)
        return n

    def table(self, metric: str) -> list[tuple[str, int, list[float]]]:
        """``[(row, n_sequences, [score per column])]``; NaN where the row has no sequence."""
        out = []
        counts = self.counts()
        for row in ROWS:
            vals = [c.value(metric, row)[0] if counts[row] else float("nan") for c in self.columns]
            out.append((row, counts[row], vals))
        return out


def _ground_truth(names, manifest, root, annotations):
    """``name -> (n, 4)`` 0-based ground truth of the OPE frames, from ``root`` or ``annotations``."""
    from .datasets import load_otb_sequence
    from .scoring import _toolkit_ground_truth

    gts = {}
    root = Path(root) if root else (Path(manifest["root"]) if manifest.get("root") else None)
    ann = Path(annotations) if annotations else (Path(manifest["annotations"]) if manifest.get("annotations") else None)
    for n in names:
        err = None
        if root is not None and root.is_dir():
            try:
                gts[n] = load_otb_sequence(root, n, attributes=None, annotations=ann).ground_truth
                continue
            except CaftrackError as exc:
                err = exc
        if ann is not None and (ann / f"{n}.txt").is_file():
            gts[n] = _toolkit_ground_truth(ann, n)
            continue
        raise DatasetError(f"no ground truth for sequence {n}: {err or 'pass --root or --annotations'}")
    return gts


def _score(tracker: str, folder: Path, gts, attrs, seed: int | None = None) -> TrackerScore:
    from ..io.results import read_boxes

    scores = {}
    for n, gt in gts.items():
        path = folder / f"{n}.txt"
        try:
            scores[n] = score_sequence(n, read_boxes(path), gt)
        except CaftrackError as exc:  # name the tracker, seed folder and file, not only the sequence
            text = str(exc)
            who = f"tracker {tracker}" + (f", seed {seed}" if seed is not None else "")
            raise AnnotationError(f"{who}: {text if str(path) in text else f'{path}: {text}'}") from None
    return TrackerScore(tracker, scores, {n: attrs.get(n, frozenset()) for n in gts})


def _fps(runs: Path, tracker: str, names) -> float:
    vals = []
    for n in names:
        p = times_path(runs, tracker, n, 0)
        if not p.is_file():
            continue
        secs = [float(x) for x in p.read_text().split()]
        if secs and sum(secs) > 0:
            vals.append(len(secs) / sum(secs))
    return float(np.mean(vals)) if vals else float("nan")


def run_trackers(runs: Path) -> list[str]:
    """Tracker folders of ``runs`` (those holding seed-0 results), manifest order first."""
    manifest = read_manifest(runs)
    found = [d.name for d in sorted(Path(runs).iterdir()) if d.is_dir() and 0 in list_seeds(runs, d.name)]
    order = [t for t in manifest.get("trackers", []) if t in found]
    return order + [t for t in found if t not in order]


def build_report(
    runs: str | os.PathLike,
    published: Iterable[str | os.PathLike] = (),
    annotations: str | os.PathLike | None = None,
    root: str | os.PathLike | None = None,
) -> Report:
    """Score every tracker of ``runs`` (and each tracker folder in each ``published`` dir) on
    the sequences every run tracker has seed-0 results for."""
    runs = Path(runs)
    if not runs.is_dir():
        raise DatasetError(f"run folder {runs} not found")
    manifest = read_manifest(runs)
    trackers = run_trackers(runs)
    if not trackers:
        raise DatasetError(f"no tracker results in {runs}")
    notes = []
    seq_meta = manifest.get("sequences", {})
    names = list(seq_meta) or sorted(
        {p.name[:-4] for p in (runs / trackers[0]).glob("*.txt") if p.name.count(".") == 1}
    )
    covered = [n for n in names if all(results_path(runs, t, n, 0).is_file() for t in trackers)]
    dropped = [n for n in names if n not in covered]
    if dropped:
        notes.append(f"left out (not finished by every tracker): {', '.join(dropped)}")
    if not covered:
        raise DatasetError(f"no sequence in {runs} has results from every tracker")
    attrs = {n: frozenset(seq_meta.get(n, {}).get("attributes", ())) for n in covered}
    if not seq_meta:
        from .datasets import attributes_table

        table = attributes_table("otb2013")
        attrs = {n: table.get(n, frozenset()) for n in covered}
        notes.append("no manifest.json: OTB-2013 attribute flags used")
    gts = _ground_truth(covered, manifest, root, annotations)
    columns = []
    for t in trackers:
        col = Column(t, "run", _score(t, job_dir(runs, t, 0), gts, attrs, 0), fps=_fps(runs, t, covered))
        for k in list_seeds(runs, t):
            if all(results_path(runs, t, n, k).is_file() for n in covered):
                col.seed_scores[k] = col.score if k == 0 else _score(t, job_dir(runs, t, k), gts, attrs, k)
        columns.append(col)
    taken = set(trackers)
    for pub in published:
        pub = Path(pub)
        if not pub.is_dir():
            raise DatasetError(f"published results folder {pub} not found")
        for d in sorted(p for p in pub.iterdir() if p.is_dir()):
            missing = [n for n in covered if not (d / f"{n}.txt").is_file()]
            if missing:
                notes.append(f"published {d.name} left out: no results for {', '.join(missing[:5])}")
                continue
            name = d.name if d.name not in taken else f"{d.name} ({pub.name})"
            taken.add(name)
            columns.append(Column(name, str(pub), _score(name, d, gts, attrs)))
    return Report(columns, covered, attrs, notes)


# ----------------------------------------------------------------------------- output


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def table_markdown(report: Report, metric: str) -> str:
    header = [""] + [c.name for c in report.columns]
    rows = []
    for row, n, vals in report.table(metric):
        label = f"{row} ({n})"
        rows.append([label] + (format_row(vals) if n else ["-"] * len(vals)))
    return _md_table(header, rows)


def table_csv(report: Report, metric: str) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["row", "n_sequences"] + [x for c in report.columns for x in (c.name, f"{c.name} rank")])
    for row, n, vals in report.table(metric):
        ranks = rank_scores(vals) if n else [None] * len(vals)
        cells = []
        for v, r in zip(vals, ranks):
            cells += ["-" if r is None else f"{v:.6f}", "-" if r is None else str(r)]
        w.writerow([row, n] + cells)
    return buf.getvalue()


def per_sequence_rows(report: Report) -> list[list[str]]:
    rows = []
    for n in report.sequences:
        r = [n, ",".join(a for a in ATTRIBUTES if a in report.attributes.get(n, ())) or "-"]
        for c in report.columns:
            s = c.score.sequences[n]
            r += [f"{s.auc:.3f}", f"{s.precision20:.3f}"]
        rows.append(r)
    return rows


def _seed_stats(col: Column, metric: str) -> tuple[float, float, int]:
    vals = [
        (ts.overall().auc if metric == "auc" else ts.overall().precision20) for ts in col.seed_scores.values()
    ]
    return float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0, len(vals)


def write_report(
    report: Report,
    out: str | os.PathLike,
    runs: str | os.PathLike | None = None,
    fusion_seqs: Seq[str] = (),
    plots: bool = True,
) -> Path:
    """Write ``report.md``, ``table1_precision.csv``, ``table2_success.csv``,
    ``per_sequence.csv``, ``speed.csv``, ``plots/*.png`` and ``fusion/*.png`` under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = ["# OTB one-pass evaluation", ""]
    md.append(
        f"{len(report.sequences)} sequences: {', '.join(report.sequences)}. "
        "Scored with the OTB toolkit v1.0 rules; cells are `score/rank`, the best in bold."
    )
    md.append("")
    for note in report.notes:
        md.append(f"- note: {note}")
    if report.notes:
        md.append("")
    md += ["## Table 1. Precision (at 20 px)", "", table_markdown(report, "precision"), ""]
    md += ["## Table 2. Success rate (AUC)", "", table_markdown(report, "auc"), ""]
    atomic_write_text(out / "table1_precision.csv", table_csv(report, "precision"), mkdir=True)
    atomic_write_text(out / "table2_success.csv", table_csv(report, "auc"), mkdir=True)

    # speed and seeds
    md += ["## Speed and seeds", ""]
    header = ["tracker", "mean frames/s", "seeds", "AUC mean", "AUC std", "P@20 mean", "P@20 std"]
    rows, csv_rows = [], [header]
    for c in report.columns:
        fps = "-" if math.isnan(c.fps) else f"{c.fps:.1f}"
        if c.seed_scores:
            am, asd, k = _seed_stats(c, "auc")
            pm, psd, _ = _seed_stats(c, "precision")
            r = [c.name, fps, str(k), f"{am:.3f}", f"{asd:.3f}" if k > 1 else "-", f"{pm:.3f}", f"{psd:.3f}" if k > 1 else "-"]
        else:
            r = [c.name, fps, "-", "-", "-", "-", "-"]
        rows.append(r)
        csv_rows.append(r)
    md += [_md_table(header, rows), ""]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(csv_rows)
    atomic_write_text(out / "speed.csv", buf.getvalue(), mkdir=True)

    # per sequence
    header = ["sequence", "attributes"] + [x for c in report.columns for x in (f"{c.name} AUC", f"{c.name} P@20")]
    prow = per_sequence_rows(report)
    md += ["## Per sequence (AUC, precision at 20 px)", "", _md_table(header, prow), ""]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header] + prow)
    atomic_write_text(out / "per_sequence.csv", buf.getvalue(), mkdir=True)

    if plots:
        from .plots import plot_curves, plot_title

        md += ["## Plots (Figs. 4-5 style)", ""]
        counts = report.counts()
        for row in ROWS:
            if not counts[row]:
                continue
            code = None if row == "Overall" else row
            for kind in ("success", "precision"):
                curves = {}
                for c in report.columns:
                    cv = c.score.overall() if code is None else c.score.attribute(code)
                    curves[c.name] = (
                        (cv.success, cv.auc) if kind == "success" else (cv.precision, cv.precision20)
                    )
                fname = f"plots/{kind}_{row}.png"
                plot_curves(curves, kind, out / fname, plot_title(kind, code, counts[row]))
                md.append(f"![{kind} {row}]({fname})")
        md.append("")

    if fusion_seqs:
        from ..io.fusion_plot import plot_fusion_weights
        from ..io.track_log import read_track_log
        from ..registry import is_caf

        md += ["## Fusion weights (Fig. 7 style)", ""]
        made = 0
        for c in report.columns:
            if c.source != "run" or runs is None or not is_caf(c.name):
                continue
            for s in fusion_seqs:
                p = frames_log_path(Path(runs), c.name, s, 0)
                if not p.is_file():
                    md.append(f"- {c.name} {s}: no per-frame log")
                    continue
                fname = f"fusion/{c.name}_{s}.png"
                plot_fusion_weights(read_track_log(p), out / fname, title=f"{c.name}: fusion weights, {s}")
                md.append(f"![fusion {c.name} {s}]({fname})")
                made += 1
        if not made:
            md.append("- no CAF per-frame logs for the chosen sequences")
        md.append("")
    atomic_write_text(out / "report.md", "\n".join(md) + "\n", mkdir=True)
    return out / "report.md"
