#!/usr/bin/env python
"""Calibrate and measure a tracker's "target absent" answer on sequences with absence labels
(issue 31 item 3; docs/absence.md).

    python benchmarks/absence_calibration.py RUNS --root build/absence --dataset uav123 --tracker NAME

``RUNS`` is a ``caftrack bench`` run of a CAF tracker that answers ``present`` (any
``recovery.absent_below``, e.g. 0.0: every frame present, the confidence recorded), over a dataset
with absence labels (``benchmarks/synthesize_absence.py``'s, or UAV123, LaSOT, GOT-10k). For every
threshold t in 0.00, 0.01, ..., 1.00 the answer "absent" is confidence < t; its precision and recall
against the labels (:func:`caftrack.bench.measures.absence.absence_score`), and their F1, are computed
on the tuning split (docs/splits.md); the threshold with the largest F1 there (the lowest on a tie) is
chosen, then reported on the validation split and on all sequences, with the VOT long-term
tracking precision, recall and F (:func:`caftrack.bench.measures.longterm.longterm_score`) and the
box scores of the dataset's rule. Markdown on stdout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from ablation_table import TUNING, VALIDATION  # noqa: E402

from caftrack.bench.datasets import available_sequences, load_dataset  # noqa: E402
from caftrack.bench.layout import JobFiles  # noqa: E402
from caftrack.bench.measures.absence import absence_score  # noqa: E402
from caftrack.bench.measures.longterm import answer_confidence, longterm_score  # noqa: E402
from caftrack.foundation.boxes import iou_many  # noqa: E402
from caftrack.io.results import read_boxes, read_confidence  # noqa: E402

THRESHOLDS = np.round(np.arange(0, 101) / 100, 2)


def f1(p: float, r: float) -> float:
    return 2 * p * r / (p + r) if np.isfinite(p) and np.isfinite(r) and p + r > 0 else 0.0


def answers(c: np.ndarray, t: float, consecutive: int = 1) -> np.ndarray:
    """Present flags: absent once the confidence has been below ``t`` on ``consecutive`` frames in a
    row (1: on every frame below it, caf-plus's rule); NaN (the first frame) counts as present."""
    below = np.nan_to_num(c, nan=np.inf) < t
    if consecutive == 1:
        return ~below
    run = np.zeros(len(c), int)
    for i, b in enumerate(below):
        run[i] = run[i - 1] + 1 if b and i else int(b)
    return run < consecutive


def rates(names, conf, absent, t, consecutive=1):
    s = absence_score([answers(conf[n], t, consecutive) for n in names], [absent[n] for n in names])
    return s.precision, s.recall, f1(s.precision, s.recall), s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path)
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--dataset", default="uav123")
    ap.add_argument("--tracker", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--consecutive", type=int, default=1,
                    help="answer absent only after this many frames in a row below the threshold (default 1)")
    args = ap.parse_args(argv)
    names, _ = available_sequences(args.root, args.dataset)
    seqs = {s.name: s for s in load_dataset(args.root, args.dataset, names)}
    conf, absent, overlaps = {}, {}, {}
    for n, seq in seqs.items():
        files = JobFiles.of(args.runs, args.tracker, n, args.seed)
        conf[n] = read_confidence(files.confidence, len(seq))
        absent[n] = np.asarray(seq.absent, bool)
        boxes = read_boxes(files.results)
        gt = np.nan_to_num(np.asarray(seq.ground_truth, float), nan=0.0)
        overlaps[n] = np.where(absent[n], 0.0, iou_many(boxes, gt))
    groups = {"tuning": [n for n in names if n in TUNING], "validation": [n for n in names if n in VALIDATION],
              "all": list(names)}
    best_f, best_t = -1.0, 0.0
    for t in THRESHOLDS:
        _, _, f, _ = rates(groups["tuning"], conf, absent, t, args.consecutive)
        if f > best_f + 1e-12:
            best_f, best_t = f, float(t)
    print(f"chosen on the tuning split ({args.consecutive} frame(s) in a row): absent below confidence "
          f"{best_t:.2f} (F1 {best_f:.3f})\n")
    print("| set | sequences | absent frames | answered absent | absent precision | absent recall | F1 "
          "| long-term Pr / Re / F |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for g, ns in groups.items():
        p, r, f, s = rates(ns, conf, absent, best_t, args.consecutive)
        lt = longterm_score([overlaps[n] for n in ns],
                            [answer_confidence(conf[n], answers(conf[n], best_t, args.consecutive)) for n in ns],
                            [~absent[n] for n in ns])
        print(f"| {g} | {len(ns)} | {s.actually_absent} | {s.answered_absent} | {p:.3f} | {r:.3f} | {f:.3f} "
              f"| {lt.precision:.3f} / {lt.recall:.3f} / {lt.f:.3f} |")
    print("\nthe sweep on the tuning split (every 0.05):\n")
    print("| threshold | precision | recall | F1 |")
    print("| --- | --- | --- | --- |")
    for t in THRESHOLDS[::5]:
        p, r, f, _ = rates(groups["tuning"], conf, absent, t, args.consecutive)
        print(f"| {t:.2f} | {p:.3f} | {r:.3f} | {f:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
