#!/usr/bin/env python
"""The figure of docs/caf-plus.md "How the fusion arbitrates": caf-plus's per-classifier fusion weights
(Eq. 5) over an OTB video where one classifier fails, and the IoU of the fused box with the truth.

    python benchmarks/fusion_weights_figure.py --root ../shared/data/otb/sequences --sequence Skiing \
        --out docs/arbitration-skiing.png

Seed 0, one thread; prints the mean weight of each classifier and the mean IoU, on frames where the tracker
is lost and where it is not, and each weight's largest change from one frame to the next.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from caftrack.bench.datasets import load_otb_sequence  # noqa: E402
from caftrack.foundation.boxes import iou_many  # noqa: E402
from caftrack.io.fusion_plot import plot_fusion_weights  # noqa: E402
from caftrack.registry import make_tracker  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--sequence", default="Skiing")
    ap.add_argument("--tracker", default="caf-plus")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    seq = load_otb_sequence(args.root, args.sequence)
    frames = [seq.read_frame(i) for i in range(len(seq))]
    tracker = make_tracker(args.tracker, seed=0, threads=1)
    results = [r for r, _ in tracker.track(frames, seq.init_box)]
    names = tracker.classifier_names
    rows = [{"frame": i + 1, **{f"weight_{n}": r.info.get(f"weight_{n}", float("nan")) for n in names}}
            for i, r in enumerate(results)]
    iou = iou_many(np.array([r.box for r in results]), seq.ground_truth)
    lost = np.array([bool(r.info.get("lost", False)) for r in results])
    plot_fusion_weights(rows, args.out, title=f"{args.tracker} on {args.sequence}: fusion weights a_j (Eq. 5)")
    w = np.array([[row[f"weight_{n}"] for n in names] for row in rows[1:]])
    for label, mask in (("not lost", ~lost[1:]), ("lost", lost[1:])):
        if mask.any():
            means = ", ".join(f"{n} {v:.2f}" for n, v in zip(names, np.nanmean(w[mask], axis=0)))
            print(f"{label} ({int(mask.sum())} frames): mean weights {means}; mean IoU {iou[1:][mask].mean():.3f}")
    jumps = ", ".join(f"{n} {v:.2f}" for n, v in zip(names, np.nanmax(np.abs(np.diff(w, axis=0)), axis=0)))
    print(f"largest frame-to-frame change of each weight: {jumps}")
    print(f"mean IoU {iou.mean():.3f}; figure {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
