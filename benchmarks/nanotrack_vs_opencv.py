"""caftrack's NanoTrack (``nanotrack``) against OpenCV's (``opencv-nano``) box by box, on whole sequences.

    python benchmarks/nanotrack_vs_opencv.py Car4 Dog1 Woman [--root ../shared/data/otb/sequences]

For each sequence (frames read as ``caftrack track`` reads them, first ground-truth box), tracks
with ``cv2.TrackerNano`` and with caftrack's replica on both search runtimes (``cv2.dnn`` and
onnxruntime) side by side, and prints how many frames give the same box as OpenCV, the first frame
that does not, and the largest difference in pixels. The numbers in
``caftrack.networks.nanotrack``'s docstring come from this script.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from caftrack.baselines.nanotrack import NanoTrackReplica  # noqa: E402
from caftrack.baselines.opencv import OpenCVTracker  # noqa: E402
from caftrack.io.frames import open_source  # noqa: E402
from caftrack.networks.nanotrack import NanoTrackNet  # noqa: E402

SHARED = Path(os.environ.get("CAFTRACK_SHARED") or Path(__file__).resolve().parents[2] / "shared")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequences", nargs="+", help="OTB sequence folder names")
    ap.add_argument("--root", default=str(SHARED / "data" / "otb" / "sequences"))
    args = ap.parse_args()
    nets = {"cv2.dnn": NanoTrackNet(runtime="cv2"), "onnxruntime": NanoTrackNet(runtime="onnxruntime")}
    total = 0
    same_total = {k: 0 for k in nets}
    for name in args.sequences:
        src = open_source(Path(args.root) / name)
        box = tuple(float(int(v)) for v in src.init_box)
        frames = iter(src)
        first = next(frames)
        ref = OpenCVTracker("nano")
        ref.init(first, box)
        reps = {k: NanoTrackReplica(net=n) for k, n in nets.items()}
        for r in reps.values():
            r.init(first, box)
        n = 0
        same = {k: 0 for k in reps}
        first_diff: dict[str, int | None] = {k: None for k in reps}
        worst = {k: 0.0 for k in reps}
        for i, frame in enumerate(frames, start=2):
            a = ref.update(frame).box
            n += 1
            for k, r in reps.items():
                b = r.update(frame).box
                if a == b:
                    same[k] += 1
                else:
                    first_diff[k] = first_diff[k] or i
                    worst[k] = max(worst[k], float(np.abs(np.subtract(a, b)).max()))
        total += n
        cells = "; ".join(f"{k}: {same[k]} same, first other at {first_diff[k] or '-'}, max {worst[k]:.0f} px"
                          for k in reps)
        print(f"{name:<14} {n:5d} frames  {cells}", flush=True)
        for k in reps:
            same_total[k] += same[k]
    print(f"total {total} frames: " + ", ".join(f"{k} {v} the same as cv2.TrackerNano" for k, v in same_total.items()))


if __name__ == "__main__":
    main()
