#!/usr/bin/env python
"""Sequences with the target cut out for a stretch, in the UAV123 layout, to calibrate and measure a
tracker's "target absent" answer (issue 31 item 3; docs/absence.md).

    python benchmarks/synthesize_absence.py --root ../shared/data/otb/sequences --out build/absence

For every OTB target under ``--root`` (its OPE frames and 0-based ground truth), the frames of one
stretch, from ``--start`` of the way through the sequence for ``--fraction`` of its frames (at least
``--min-frames``), have the target's box (grown by ``--margin`` of its size each way, clipped to the
frame) filled in from its surroundings (OpenCV's Telea inpainting), and their ground truth is
``NaN,NaN,NaN,NaN`` (UAV123's mark of an absent target); after the stretch the target is back where
the video has it. Unchanged frames are symbolic links to the originals. Writes
``OUT/data_seq/UAV123/<seq>/%06d.jpg`` and ``OUT/anno/UAV123/<seq>.txt`` (1-based boxes), and
``OUT/stretches.tsv`` (sequence, first and last absent frame, 1-based). Deterministic (no random choice).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from caftrack.bench.datasets import load_otb_sequence  # noqa: E402
from caftrack.foundation.boxes import to_otb  # noqa: E402
from caftrack.io.otb import available_targets  # noqa: E402


def stretch(n: int, start: float, fraction: float, min_frames: int) -> tuple[int, int]:
    """0-based ``[first, last]`` of the absent frames of an ``n``-frame sequence (never frame 0)."""
    length = max(min_frames, int(round(fraction * n)))
    first = max(1, int(round(start * n)))
    return first, min(n - 1, first + length - 1)


def cut_out(image: np.ndarray, box, margin: float) -> np.ndarray:
    """``image`` with ``box`` (0-based x, y, w, h) grown by ``margin`` x its size each way inpainted."""
    x, y, w, h = box
    H, W = image.shape[:2]
    x0, y0 = int(max(0, np.floor(x - margin * w))), int(max(0, np.floor(y - margin * h)))
    x1, y1 = int(min(W, np.ceil(x + w * (1 + margin)))), int(min(H, np.ceil(y + h * (1 + margin))))
    mask = np.zeros((H, W), np.uint8)
    mask[y0:y1, x0:x1] = 255
    return cv2.inpaint(image, mask, 5, cv2.INPAINT_TELEA)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--start", type=float, default=0.5)
    ap.add_argument("--fraction", type=float, default=0.15)
    ap.add_argument("--min-frames", type=int, default=20)
    ap.add_argument("--margin", type=float, default=0.15)
    args = ap.parse_args(argv)
    rows = ["sequence\tfirst_absent\tlast_absent"]
    names, _ = available_targets(args.root)
    for name in names:
        seq = load_otb_sequence(args.root, name, attributes=None)
        n = len(seq)
        first, last = stretch(n, args.start, args.fraction, args.min_frames)
        out = args.out / "data_seq" / "UAV123" / name
        out.mkdir(parents=True, exist_ok=True)
        gt = np.array(seq.ground_truth, dtype=float)
        lines = []
        for i in range(n):
            dst = out / f"{i + 1:06d}.jpg"
            if dst.exists() or dst.is_symlink():
                dst.unlink()
            if first <= i <= last:
                cv2.imwrite(str(dst), cut_out(seq.read_frame(i), gt[i], args.margin), [cv2.IMWRITE_JPEG_QUALITY, 95])
                lines.append("NaN,NaN,NaN,NaN")
            else:
                src = Path(seq.frames[i]).resolve()
                if src.suffix.lower() in (".jpg", ".jpeg"):
                    os.symlink(src, dst)
                else:
                    cv2.imwrite(str(dst), seq.read_frame(i), [cv2.IMWRITE_JPEG_QUALITY, 95])
                lines.append(",".join(f"{v:g}" for v in to_otb(gt[i])))
        anno = args.out / "anno" / "UAV123"
        anno.mkdir(parents=True, exist_ok=True)
        (anno / f"{name}.txt").write_text("\n".join(lines) + "\n")
        rows.append(f"{name}\t{first + 1}\t{last + 1}")
        print(f"{name}: frames {first + 1}-{last + 1} of {n} without the target", flush=True)
    (args.out / "stretches.tsv").write_text("\n".join(rows) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
