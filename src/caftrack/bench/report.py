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
from enum import Enum
from pathlib import Path
from typing import Iterable
from typing import Sequence as Seq

import numpy as np

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import CaftrackError, DatasetError
from ..io import otb
from ..io.otb import ATTRIBUTES
from .formats import find_results_file
from .job_record import changed_files
from .layout import (
    JobFiles,
    check_sequence_name,
    data_folders,
    format_versions,
    job_dir,
    list_seeds,
    read_manifest,
    result_names,
    run_trackers,
    run_versions,
    tracker_folder,
)
from .robustness import robustness
from .scoring import Metric, TrackerScore, score_folder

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


class ColumnKind(str, Enum):
    """Where a report column's results come from."""

    RUN = "run"  # a tracker of the run folder (with times, seeds, per-frame logs)
    PUBLISHED = "published"  # a tracker folder of a --published folder (results only)


@dataclass
class Column:
    """One tracker column: its scores (seed 0 / published), per-seed scores, speed.

    ``folder`` holds its (seed-0) results files; ``kind`` says whether it is a tracker of the
    run (which has times, seeds and, for CAF, per-frame logs) or published results.
    """

    name: str
    kind: ColumnKind
    folder: Path
    score: TrackerScore
    seed_scores: dict[int, TrackerScore] = field(default_factory=dict)
    fps: float = float("nan")

    def value(self, metric: Metric | str, row: str) -> tuple[float, int]:
        """``(score, n_sequences)`` of ``metric`` on ``row`` (``"Overall"`` or an attribute code)."""
        c = self.score.overall() if row == "Overall" else self.score.attribute(row)
        return c.score(metric), c.n_sequences


@dataclass
class Report:
    columns: list[Column]
    sequences: list[str]
    attributes: dict[str, frozenset[str]]
    notes: list[str]
    #: the distinct versions (caftrack, torch, OpenCV, NumPy) the run's invocations ran with
    #: (:func:`~caftrack.bench.layout.run_versions`); more than one gives a note
    versions: list[dict] = field(default_factory=list)

    def versions_line(self) -> str:
        """``Ran with caftrack 0.1.0, torch 2.13.0, OpenCV 5.1.0, NumPy 2.4.6.`` (each set when the
        run's invocations differ; "versions not recorded" for a run without them)."""
        if not self.versions:
            return "Versions not recorded in the run's manifest."
        return "Ran with " + "; ".join(format_versions(v) for v in self.versions) + "."

    def versions_warning(self) -> str | None:
        """A warning when the run's invocations ran with different versions, else ``None``."""
        if len(self.versions) < 2:
            return None
        return (f"the run's invocations ran with {len(self.versions)} different sets of versions: "
                + "; ".join(format_versions(v) for v in self.versions) + " (scores may not compare)")

    def counts(self) -> dict[str, int]:
        n = {"Overall": len(self.sequences)}
        for a in ATTRIBUTES:
            n[a] = sum(a in self.attributes.get(s, ()) for s in self.sequences)
        return n

    def table(self, metric: Metric | str) -> list[tuple[str, int, list[float]]]:
        """``[(row, n_sequences, [score per column])]``; NaN where the row has no sequence."""
        metric = Metric.of(metric)
        out = []
        counts = self.counts()
        for row in ROWS:
            vals = [c.value(metric, row)[0] if counts[row] else float("nan") for c in self.columns]
            out.append((row, counts[row], vals))
        return out


def ground_truth(names: Iterable[str], root: Path | None, annotations: Path | None) -> dict[str, np.ndarray]:
    """``name -> (n, 4)`` 0-based ground truth of the OPE frames: from the sequence folder under
    ``root`` (:func:`caftrack.io.otb.load_target`, with its annotations fallback), else from the
    toolkit ``annotations`` folder (:func:`caftrack.io.otb.annotation_ground_truth`)."""
    gts = {}
    for n in names:
        err: CaftrackError | str | None = None
        if root is not None and root.is_dir():
            try:
                gts[n] = otb.load_target(root, n, annotations)[1]
                continue
            except CaftrackError as exc:
                err = exc
        if annotations is not None and (annotations / f"{n}.txt").is_file():
            gts[n] = otb.annotation_ground_truth(annotations, n)
            continue
        if err is None:
            said = []
            if root is not None and not root.is_dir():
                said.append(f"the sequences root {root} (from the run's manifest or --root) is not a folder")
            if annotations is not None and not annotations.is_dir():
                said.append(f"the annotations folder {annotations} is not a folder")
            why = "; ".join(said) or "no sequences root or annotations folder is known"
            err = f"{why}: pass --root FOLDER (the sequences) or --annotations FOLDER"
        raise DatasetError(f"no ground truth for sequence {n}: {err}")
    return gts


def _fps(runs: Path, tracker: str, names) -> float:
    vals = []
    for n in names:
        p = JobFiles.of(runs, tracker, n, 0).times
        if not p.is_file():
            continue
        try:
            secs = [float(x) for x in p.read_text(encoding="utf-8").split()]
        except (UnicodeDecodeError, ValueError):
            raise DatasetError(f"{p} is not a list of seconds, one number a line (damaged?): rerun the job "
                               "with caftrack bench") from None
        if secs and sum(secs) > 0:
            vals.append(len(secs) / sum(secs))
    return float(np.mean(vals)) if vals else float("nan")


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
    names = list(seq_meta) or result_names(job_dir(runs, trackers[0], 0))
    covered = [n for n in names if all(find_results_file(job_dir(runs, t, 0), n) for t in trackers)]
    dropped = [n for n in names if n not in covered]
    if dropped:
        notes.append(f"left out (not finished by every tracker): {', '.join(dropped)}")
    if not covered:
        raise DatasetError(f"no sequence in {runs} has results from every tracker")
    if seq_meta:
        attrs = {n: frozenset(seq_meta.get(n, {}).get("attributes", ())) for n in covered}
    else:
        attrs = otb.attribute_flags("otb2013", covered)
        notes.append("no manifest.json: OTB-2013 attribute flags used")
    vers = run_versions(manifest)
    warning = Report([], [], {}, [], vers).versions_warning()
    if warning:
        notes.append(warning)
    gts = ground_truth(covered, *data_folders(manifest, root, annotations))
    columns = []
    for t in trackers:
        for k in list_seeds(runs, t):
            changed = changed_files(job_dir(runs, t, k), covered)
            if changed:
                notes.append(f"{t} seed {k}: {', '.join(changed[:5])}{' ...' if len(changed) > 5 else ''} changed "
                             "after bench wrote them (checksum differs from the job record): scored as they are; "
                             "caftrack bench would rerun them")
        folder = job_dir(runs, t, 0)
        col = Column(t, ColumnKind.RUN, folder, score_folder(folder, gts, attrs, t, seed=0), fps=_fps(runs, t, covered))
        for k in list_seeds(runs, t):
            if all(find_results_file(job_dir(runs, t, k), n) for n in covered):
                col.seed_scores[k] = col.score if k == 0 else score_folder(job_dir(runs, t, k), gts, attrs, t, seed=k)
        columns.append(col)
    taken = set(trackers)
    for pub in published:
        pub = Path(pub)
        if not pub.is_dir():
            raise DatasetError(f"published results folder {pub} not found")
        for d in sorted(p for p in pub.iterdir() if p.is_dir()):
            missing = [n for n in covered if find_results_file(d, n) is None]
            if missing:
                notes.append(f"published {d.name} left out: no results for {', '.join(missing[:5])}")
                continue
            name = d.name if d.name not in taken else f"{d.name} ({pub.name})"
            taken.add(name)
            columns.append(Column(name, ColumnKind.PUBLISHED, d, score_folder(d, gts, attrs, name)))
    return Report(columns, covered, attrs, notes, vers)


# ----------------------------------------------------------------------------- output


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def table_markdown(report: Report, metric: Metric | str) -> str:
    header = [""] + [c.name for c in report.columns]
    rows = []
    for row, n, vals in report.table(metric):
        label = f"{row} ({n})"
        rows.append([label] + (format_row(vals) if n else ["-"] * len(vals)))
    return _md_table(header, rows)


def table_csv(report: Report, metric: Metric | str) -> str:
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


#: the columns of the robustness table after the tracker's name (issue 28: robustness beside the means)
ROBUSTNESS_HEADER = ("below 0.40 AUC", "which (worst first)", "worst three", "failed, held by another column (>= 0.55)")


def robustness_rows(columns: Seq, sequences: Seq[str]) -> list[list[str]]:
    """One row per column: how many of ``sequences`` it ends below 0.40 AUC, which, its worst
    three, and which of its failures another column holds (:mod:`caftrack.bench.robustness`)."""
    per = {c.name: {n: c.score.sequences[n].auc for n in sequences} for c in columns}
    rows = []
    for c in columns:
        r = robustness(per[c.name], [per[o.name] for o in columns if o is not c], names=sequences)
        rows.append([c.name, f"{len(r.failed)} of {r.n}", ", ".join(r.failed) or "-",
                     ", ".join(f"{n} {a:.2f}" for n, a in r.worst) or "-", ", ".join(r.held_by_others) or "-"])
    return rows


def _seed_stats(col: Column, metric: Metric | str) -> tuple[float, float, int]:
    vals = [ts.overall().score(metric) for ts in col.seed_scores.values()]
    return float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0, len(vals)


#: the columns of the speed table after the tracker's name
SPEED_HEADER = ("mean frames/s", "seeds", "AUC mean", "AUC std", "P@20 mean", "P@20 std")


def speed_rows(report: Report) -> list[list[str]]:
    """One speed-table row per column: name, frames/s, seeds, mean and std of AUC and P@20."""
    rows = []
    for c in report.columns:
        fps = "-" if math.isnan(c.fps) else f"{c.fps:.1f}"
        if c.seed_scores:
            am, asd, k = _seed_stats(c, Metric.AUC)
            pm, psd, _ = _seed_stats(c, Metric.PRECISION)
            rows.append([c.name, fps, str(k), f"{am:.3f}", f"{asd:.3f}" if k > 1 else "-",
                         f"{pm:.3f}", f"{psd:.3f}" if k > 1 else "-"])
        else:
            rows.append([c.name, fps, "-", "-", "-", "-", "-"])
    return rows


def plot_file(kind: str, row: str) -> str:
    """The report-relative file of the ``kind`` ("success" / "precision") plot of ``row``."""
    return f"plots/{kind}_{row}.png"


def fusion_file(tracker: str, sequence: str) -> str:
    """The report-relative file of ``tracker``'s fusion-weight plot on ``sequence`` (named after
    the tracker's run folder, :func:`~caftrack.bench.layout.tracker_folder`: never a path)."""
    return f"fusion/{tracker_folder(tracker)}_{check_sequence_name(sequence)}.png"


def caf_logs(report: Report, runs: str | os.PathLike | None) -> dict[str, dict[str, Path]]:
    """``tracker -> {sequence: <Seq>.frames.csv}``: the seed-0 per-frame logs of the report's CAF
    trackers of the run (none without ``runs``)."""
    from ..registry import is_caf

    out: dict[str, dict[str, Path]] = {}
    if runs is None:
        return out
    for c in report.columns:
        if c.kind is ColumnKind.RUN and is_caf(c.name):
            found = sorted(c.folder.glob("*.frames.csv"))
            out[c.name] = {p.name[: -len(".frames.csv")]: p for p in found if not p.name.startswith(".")}
    return out


def fusion_notes(report: Report, runs: str | os.PathLike | None, fusion_seqs: Seq[str]) -> list[str]:
    """What the fusion-weight plots of ``fusion_seqs`` cannot show, one line each: a sequence
    that is not in the run (with the sequences whose CAF logs it has), a CAF tracker without a
    log of a sequence, or a report without CAF trackers of a run."""
    logs = caf_logs(report, runs)
    if not logs:
        return ["no CAF tracker of a run folder in this report: no per-frame logs"]
    have = sorted({s for per in logs.values() for s in per})
    listed = ", ".join(have) if have else "none"
    notes = []
    for s in fusion_seqs:
        if not any(s in per for per in logs.values()):
            where = "is not a sequence of this run" if s not in report.sequences else "has no CAF per-frame log"
            notes.append(f"{s} {where} (CAF per-frame logs in the run: {listed})")
            continue
        notes += [f"{t} {s}: no per-frame log" for t, per in logs.items() if s not in per]
    return notes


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
    md += ["", report.versions_line(), ""]
    for note in report.notes:
        md.append(f"- note: {note}")
    if report.notes:
        md.append("")
    md += ["## Table 1. Precision (at 20 px)", "", table_markdown(report, Metric.PRECISION), ""]
    md += ["## Table 2. Success rate (AUC)", "", table_markdown(report, Metric.AUC), ""]
    atomic_write_text(out / "table1_precision.csv", table_csv(report, Metric.PRECISION), mkdir=True)
    atomic_write_text(out / "table2_success.csv", table_csv(report, Metric.AUC), mkdir=True)

    # speed and seeds
    md += ["## Speed and seeds", ""]
    header = ["tracker", *SPEED_HEADER]
    rows = speed_rows(report)
    csv_rows = [header, *rows]
    md += [_md_table(header, rows), ""]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(csv_rows)
    atomic_write_text(out / "speed.csv", buf.getvalue(), mkdir=True)

    # robustness: failures beside the means (seed 0 / published results, as Tables 1-2)
    header = ["tracker", *ROBUSTNESS_HEADER]
    md += ["## Robustness (targets below 0.40 AUC)", "", _md_table(header, robustness_rows(report.columns,
                                                                                       report.sequences)), ""]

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
                fname = plot_file(kind, row)
                plot_curves(curves, kind, out / fname, plot_title(kind, code, counts[row]))
                md.append(f"![{kind} {row}]({fname})")
        md.append("")

    if fusion_seqs:
        from ..io.fusion_plot import plot_fusion_weights
        from ..io.track_log import read_track_log

        md += ["## Fusion weights (Fig. 7 style)", ""]
        logs = caf_logs(report, runs)
        md += [f"- {line}" for line in fusion_notes(report, runs, fusion_seqs)]
        for c in report.columns:
            for s in fusion_seqs:
                if s in logs.get(c.name, {}):
                    fname = fusion_file(c.name, s)
                    plot_fusion_weights(read_track_log(logs[c.name][s]), out / fname,
                                        title=f"{c.name}: fusion weights, {s}")
                    md.append(f"![fusion {c.name} {s}]({fname})")
        md.append("")
    atomic_write_text(out / "report.md", "\n".join(md) + "\n", mkdir=True)
    return out / "report.md"
