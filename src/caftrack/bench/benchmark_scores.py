"""A run's scores by each sequence's own benchmark (:attr:`Sequence.benchmark`), beside OTB's AUC /
P@20: one row per tracker with the measures of :mod:`caftrack.bench.measures` that apply.

====================  ==========================================================================
benchmark             columns
====================  ==========================================================================
otb                   AUC, P@20 (:mod:`caftrack.bench.scoring`)
uav123                AUC, P@20 over the non-NaN frames (:mod:`.measures.uav123`)
lasot                 AUC, P@20, NormP@0.2, NormP AUC (:mod:`.measures.lasot`)
got10k                AO, SR@0.5, SR@0.75 (:mod:`.measures.got10k`)
vot                   unsupervised AO, A, R, EAO of the first-frame anchor (:mod:`.measures.vot`)
====================  ==========================================================================

Where the sequences mark absent frames, the VOT long-term precision / recall / F
(:mod:`.measures.longterm`) are added, and where the tracker wrote ``<Seq>.present.txt`` the
precision / recall of its "absent" answers (:mod:`.measures.absence`). Seed 0's results are scored.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Iterable

import numpy as np

from ..foundation.errors import DatasetError
from ..io.results import read_boxes, read_confidence, read_present
from .datasets.sequence import Sequence
from .layout import JobFiles
from .measures import got10k as m_got10k
from .measures import lasot as m_lasot
from .measures import vot as m_vot
from .measures.absence import absence_score
from .measures.longterm import answer_confidence, longterm_score
from .measures.uav123 import score_uav123_sequence
from .scoring import TrackerScore, score_sequence


def _sequence_polygons(seq: Sequence) -> np.ndarray:
    """The ground-truth regions as polygons (VOT's own, else the boxes' corners), NaN (empty) where
    the target is absent."""
    if seq.regions is not None:
        poly = np.array(seq.regions, float)
    else:
        x, y, w, h = np.asarray(seq.ground_truth, float).T
        poly = np.stack([x, y, x + w, y, x + w, y + h, x, y + h], axis=1)
    poly[seq.absent] = np.nan
    return poly


def score_tracker(runs: str | os.PathLike, tracker: str, sequences: Iterable[Sequence]) -> dict[str, float]:
    """``{measure: value}`` of ``tracker``'s seed-0 results in ``runs`` on ``sequences`` (all of one
    benchmark; module docstring)."""
    seqs = list(sequences)
    kinds = {s.benchmark for s in seqs}
    if len(kinds) != 1:
        raise DatasetError(f"sequences of several benchmarks ({', '.join(sorted(kinds))}): score each apart")
    kind = kinds.pop()
    boxes, present, conf = {}, {}, {}
    for s in seqs:
        files = JobFiles.of(runs, tracker, s.name)
        boxes[s.name] = read_boxes(files.results)
        if files.present.is_file():
            present[s.name] = read_present(files.present, len(s))
            conf[s.name] = read_confidence(files.confidence, len(s)) if files.confidence.is_file() \
                else np.full(len(s), np.nan)
    out: dict[str, float] = {}
    if kind in ("otb", "uav123"):
        score = score_uav123_sequence if kind == "uav123" else score_sequence
        ts = TrackerScore(tracker, {s.name: score(s.name, boxes[s.name], s.ground_truth) for s in seqs}, {})
        o = ts.overall()
        out.update({"AUC": o.auc, "P@20": o.precision20})
    elif kind == "lasot":
        lo = m_lasot.lasot_overall([m_lasot.lasot_sequence(s.name, boxes[s.name], s.ground_truth, s.absent)
                                    for s in seqs])
        out.update({"AUC": lo.auc, "P@20": lo.precision20, "NormP@0.2": lo.norm_precision20,
                    "NormP AUC": lo.norm_precision_auc})
    elif kind == "got10k":
        go = m_got10k.got10k_overall([
            m_got10k.got10k_sequence_ious(s.name, boxes[s.name], s.ground_truth,
                                          m_got10k.visible_frames(s.labels.get("cover"), s.absent), s.image_size())
            for s in seqs])
        out.update({"AO": go.ao, "SR@0.5": go.sr50, "SR@0.75": go.sr75})
    overlaps = {s.name: m_vot.sequence_overlaps(boxes[s.name], _sequence_polygons(s), s.image_size(),
                                                present.get(s.name)) for s in seqs} \
        if kind == "vot" or any(s.absent.any() for s in seqs) else {}
    if kind == "vot":
        vo = m_vot.vot_overall([m_vot.vot_sequence(s.name, overlaps[s.name], s.absent) for s in seqs])
        out.update({"AO (unsupervised)": vo.accuracy_unsupervised, "A": vo.accuracy, "R": vo.robustness,
                    "EAO (anchor 1)": vo.eao})
    if any(s.absent.any() for s in seqs):
        lt = longterm_score([overlaps[s.name] for s in seqs],
                            [answer_confidence(conf.get(s.name, np.full(len(s), np.nan)), present.get(s.name))
                             for s in seqs],
                            [~s.absent for s in seqs])
        out.update({"LT Pr": lt.precision, "LT Re": lt.recall, "LT F": lt.f})
        if present:
            ab = absence_score([present[s.name] for s in seqs if s.name in present],
                               [s.absent for s in seqs if s.name in present])
            out.update({"absent Pr": ab.precision, "absent Re": ab.recall})
    return out


def format_scores(benchmark: str, rows: dict[str, dict[str, float]]) -> str:
    """A plain table: one line per tracker, one column per measure (``-`` for NaN)."""
    cols = list(dict.fromkeys(c for r in rows.values() for c in r))
    width = max([len(t) for t in rows] + [7])
    lines = [f"{benchmark} measures:", f"{'tracker':{width}s} " + " ".join(f"{c:>9s}" for c in cols)]
    for t, r in rows.items():
        cells = ["-" if c not in r or math.isnan(r[c]) else f"{r[c]:.3f}" for c in cols]
        lines.append(f"{t:{width}s} " + " ".join(f"{v:>9s}" for v in cells))
    return "\n".join(lines)


def score_run(runs: str | os.PathLike, trackers: Iterable[str], sequences: Iterable[Sequence]) -> dict:
    """``{tracker: {measure: value}}`` for every tracker (seed 0) of a run folder."""
    seqs = list(sequences)
    return {t: score_tracker(Path(runs), t, seqs) for t in trackers}
