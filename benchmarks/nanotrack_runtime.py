"""NanoTrack v2's two networks on ``cv2.dnn`` against ``onnxruntime`` (CPU), at 1 and 2 threads.

    python benchmarks/nanotrack_runtime.py [--runs 200] [--threads 1,2]

Times one forward pass of the backbone on a 1x3x255x255 search crop and on a 1x3x127x127 template
crop, and of the head on (1x48x8x8, 1x48x16x16) features, with the shipped ONNX files
(``caftrack.networks.nanotrack``). Inputs are a real crop of the bundled clip (CarDark-100, frame
2 around the first box), fixed. Each (runtime, threads) cell runs 10 warm-up passes, then
``--runs`` timed ones; the median and the 10th-90th percentiles are printed, in milliseconds. The
runtimes alternate per round (one pass of each in turn), so that a load from another process on
the machine hits both alike. It also prints how far onnxruntime's outputs are from cv2.dnn's.
The backbone graph's input is fixed at 1x3x255x255: cv2.dnn reshapes it for the 127x127
template, onnxruntime refuses it (n/a).

onnxruntime is optional (``pip install onnxruntime``); without it only cv2.dnn is timed.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from caftrack.io.frames import open_source  # noqa: E402
from caftrack.networks.nanotrack import (  # noqa: E402
    EXEMPLAR_SIZE,
    INSTANCE_SIZE,
    NanoTrackNet,
    crop_square,
    nanotrack_model_paths,
    search_scale,
    template_crop_size,
)

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


def inputs() -> dict[str, np.ndarray]:
    """Network inputs from the bundled clip: the template and search blobs, their features."""
    src = open_source(CLIP)
    it = iter(src)
    f0, f1 = next(it), next(it)
    x, y, w, h = src.init_box
    net = NanoTrackNet(runtime="cv2")
    center = (x + w / 2, y + h / 2)
    z = crop_square(f0, center, template_crop_size(w, h), EXEMPLAR_SIZE)
    _, _, n = search_scale(w, h)
    s = crop_square(f1, center, n, INSTANCE_SIZE)
    zb, sb = net.blob(z), net.blob(s)
    return {"z": zb, "x": sb, "zf": net.features(z), "xf": net.features(s)}


class CvDnn:
    name = "cv2.dnn"

    def __init__(self, threads: int) -> None:
        self.threads = threads
        m = nanotrack_model_paths()
        self.backbone = cv2.dnn.readNet(str(m.backbone))
        self.head = cv2.dnn.readNet(str(m.head))

    def activate(self) -> None:
        cv2.setNumThreads(self.threads)

    def backbone_run(self, blob: np.ndarray) -> np.ndarray:
        self.backbone.setInput(blob)
        return self.backbone.forward()

    def head_run(self, zf: np.ndarray, xf: np.ndarray) -> list[np.ndarray]:
        self.head.setInput(zf, "input1")
        self.head.setInput(xf, "input2")
        return list(self.head.forward(["output1", "output2"]))


class Ort:
    name = "onnxruntime"

    def __init__(self, threads: int) -> None:
        import onnxruntime as ort

        self.threads = threads
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        m = nanotrack_model_paths()
        prov = ["CPUExecutionProvider"]
        self.backbone = ort.InferenceSession(str(m.backbone), opts, providers=prov)
        self.head = ort.InferenceSession(str(m.head), opts, providers=prov)
        self.fixed = tuple(self.backbone.get_inputs()[0].shape[2:])

    def activate(self) -> None:
        pass

    def backbone_run(self, blob: np.ndarray) -> np.ndarray | None:
        if blob.shape[2:] != self.fixed:  # the graph's input is fixed at 1x3x255x255
            return None
        return self.backbone.run(None, {"input": blob})[0]

    def head_run(self, zf: np.ndarray, xf: np.ndarray) -> list[np.ndarray]:
        return list(self.head.run(["output1", "output2"], {"input1": zf, "input2": xf}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200, help="timed passes per cell (at least 50)")
    ap.add_argument("--threads", default="1,2", help="comma list of thread counts")
    args = ap.parse_args()
    runs = max(50, args.runs)
    threads = [int(t) for t in args.threads.split(",")]
    data = inputs()
    try:
        import onnxruntime

        ort_version = onnxruntime.__version__
    except ImportError:
        ort_version = None
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; OpenCV {cv2.__version__}, "
          f"onnxruntime {ort_version or 'not installed'}; {runs} timed runs per cell (median, p10-p90 ms)")

    for t in threads:
        engines: list = [CvDnn(t)] + ([Ort(t)] if ort_version else [])
        stages = {
            "backbone 255": lambda e: e.backbone_run(data["x"]),
            "backbone 127": lambda e: e.backbone_run(data["z"]),
            "head": lambda e: e.head_run(data["zf"], data["xf"]),
        }
        times: dict[tuple[str, str], list[float]] = {(e.name, s): [] for e in engines for s in stages}
        for r in range(10 + runs):
            for e in engines:
                e.activate()
                for s, fn in stages.items():
                    t0 = time.perf_counter()
                    out = fn(e)
                    dt = time.perf_counter() - t0
                    if r >= 10 and out is not None:
                        times[(e.name, s)].append(dt * 1e3)
        print(f"\nthreads = {t} (cv2.setNumThreads / onnxruntime intra_op_num_threads)")
        print(f"{'stage':<14}" + "".join(f"{e.name:>26}" for e in engines))
        for s in stages:
            cells = []
            for e in engines:
                v = np.asarray(times[(e.name, s)])
                if not len(v):
                    cells.append("n/a (input fixed 255)")
                    continue
                cells.append(f"{np.median(v):8.3f} ({np.percentile(v, 10):.2f}-{np.percentile(v, 90):.2f})")
            print(f"{s:<14}" + "".join(f"{c:>26}" for c in cells))
        per_frame = [np.median(times[(e.name, "backbone 255")]) + np.median(times[(e.name, "head")]) for e in engines]
        print(f"{'search step':<14}" + "".join(f"{v:>26.3f}" for v in per_frame) + "   (backbone 255 + head)")
        if ort_version:
            cv, ox = engines
            cv.activate()
            d_b = np.abs(cv.backbone_run(data["x"]) - ox.backbone_run(data["x"])).max()
            d_h = max(np.abs(a - b).max() for a, b in zip(cv.head_run(data["zf"], data["xf"]),
                                                        ox.head_run(data["zf"], data["xf"])))
            print(f"max |cv2.dnn - onnxruntime|: backbone {d_b:.2e}, head outputs {d_h:.2e}")
    cv2.setNumThreads(-1)


if __name__ == "__main__":
    main()
