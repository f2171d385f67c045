#!/usr/bin/env python
"""Where a caf-plus frame's time goes, stage by stage, beside the floor each stage could reach.

Tracks each SEQUENCE from frames held in memory with TRACKER (default ``caf-plus``) and prints, per
stage the tracker reports in ``info["timings"]`` (``recovery``: the whole-frame search and the own
track's find while the target is lost; ``look_<classifier>``: its look, e.g. the Siamese network's
two searches and the correlation filter's window; ``propagate``; ``score_<classifier>``;
``cascade``: ranking the particles for the cascade; ``fusion``: Eq. 1-5, 8, the particle weights
and the estimate; ``learn``: the updates, with the auto-encoders' fine-tuning amortised over every
frame), the mean and median ms per frame over the frames after the first, and the share of the total.

Then the floors, measured on this machine in the same process:

* ``peak``: float32 GFLOP/s of one large matrix product (torch, the threads in force) and of one
  thread; memory bandwidth of a large copy (NumPy);
* the auto-encoders' forward pass: 2 (networks) x particles scored x 2 x (1024 x 500 + 500 x 100 +
  100) FLOPs over the peak;
* the Siamese search: the backbone's and head's FLOPs (:data:`SIAMESE_MACS`, counted from NanoTrack's
  ONNX files) over one thread's peak (each search runs on one thread; two run at once), and the
  same networks timed alone on onnxruntime;
* the fine-tuning: its multiply-adds (:func:`fine_tune_macs`, by solver) for both networks over the
  peak, times the share of frames that fine-tune.

    python benchmarks/frame_profile.py [--tracker caf-plus] [--sequence Car4,Soccer] [--frames 300]
    ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2 python benchmarks/frame_profile.py   # as an AVX2 CPU

``ATEN_CPU_CAPABILITY`` caps PyTorch's own kernels (element-wise, ``grid_sample``, reductions);
``ONEDNN_MAX_CPU_ISA`` caps oneDNN's (PyTorch's ``linear`` / matrix products, float32 and bfloat16).
Neither reaches onnxruntime or OpenCV, which pick their kernels from the CPU's flags. The first line
says which CPU, which flags and which caps were in force. This is a benchmark, not a test.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from speed import find_sequence, header, run_main  # noqa: E402

from caftrack.registry import make_tracker, parse, split_top_level  # noqa: E402

#: the encoder and sigmoid unit of one auto-encoder classifier (Fig. 2): multiply-adds per patch
ENCODER_MACS = 1024 * 500 + 500 * 100 + 100


def peak_gflops(threads: int | None = None, n: int = 1024, repeats: int = 20) -> float:
    """float32 GFLOP/s of an n x n matrix product (the median of ``repeats``)."""
    import torch

    old = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    a, b = torch.randn(n, n), torch.randn(n, n)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        torch.mm(a, b)
        times.append(time.perf_counter() - t0)
    torch.set_num_threads(old)
    return 2 * n ** 3 / float(np.median(times)) / 1e9


def bandwidth_gbs(mb: int = 256) -> float:
    """GB/s of a large NumPy copy (read + write), the median of 5."""
    a = np.ones(mb * 2 ** 20 // 8)
    b = np.empty_like(a)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        np.copyto(b, a)
        times.append(time.perf_counter() - t0)
    return 2 * a.nbytes / float(np.median(times)) / 1e9


#: multiply-adds of one Siamese search (NanoTrack v2): the backbone's convolutions on a 255 x 255 crop
#: and the head's (template 8 x 8, search 16 x 16), counted once from the shipped ONNX graphs with
#: onnx's shape inference (each Conv: output elements x kernel elements per output; the few small
#: Gemm / MatMul nodes of the squeeze-excitation blocks and the correlation left out)
SIAMESE_MACS = {"backbone": 45.8e6, "head": 30.9e6}


def siamese_alone_ms() -> tuple[float, float]:
    """ms of the two networks alone on onnxruntime, one thread: the median and the best of 50."""
    import onnxruntime as ort

    from caftrack.networks.nanotrack import nanotrack_model_paths

    backbone_path, head_path = nanotrack_model_paths()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    b = ort.InferenceSession(str(backbone_path), opts, providers=["CPUExecutionProvider"])
    h = ort.InferenceSession(str(head_path), opts, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).uniform(0, 255, (1, 3, 255, 255)).astype(np.float32)
    z = np.random.default_rng(1).standard_normal((1, 48, 8, 8)).astype(np.float32)
    times = []
    for _ in range(55):
        t0 = time.perf_counter()
        xf = b.run(None, {"input": x})[0]
        h.run(None, {"input1": z, "input2": xf})
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times[5:])), 1e3 * float(np.min(times[5:]))


def profile(name: str, frames, box, seed: int):
    """Per-stage ms rows over the frames after the first, the scored-particle count, fine-tunings."""
    tracker = make_tracker(name, seed=seed)
    t0 = time.perf_counter()
    tracker.init(frames[0], box)
    init_ms = 1e3 * (time.perf_counter() - t0)
    rows, updates = [], 0
    for frame in frames[1:]:
        res = tracker.update(frame)
        rows.append({k: 1e3 * v for k, v in res.info.get("timings", {}).items()})
        updates += bool(res.info.get("updated", False))
    return tracker, rows, updates, init_ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tracker", default="caf-plus")
    ap.add_argument("--sequence", default="Car4,Soccer")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    parse(args.tracker)  # a bad name or setting is reported before any frame is read
    header()  # torch, threads, load, and the CPU's features line
    stages: dict[str, list[float]] = defaultdict(list)
    n_frames = updates = 0
    tracker = None
    for seq_name in split_top_level(args.sequence):
        seq = find_sequence(seq_name)
        n = min(args.frames, len(seq))
        frames = [seq.read_frame(i) for i in range(n)]
        tracker, rows, up, init_ms = profile(args.tracker, frames, seq.init_box, args.seed)
        print(f"# {seq.name}: {n} frames, init {init_ms:.0f} ms, {up} fine-tunings")
        for r in rows:
            for k, v in r.items():
                stages[k].append(v)
        n_frames += len(rows)
        updates += up
    cfg = tracker.config
    print(f"\n# {args.tracker}: {n_frames} timed frames of {args.sequence}")
    total = float(np.mean(stages.pop("total")))
    print(f"{'stage':<18}{'mean ms':>9}{'median ms':>11}{'share':>8}")
    for k, v in stages.items():
        a = np.asarray(v + [0.0] * (n_frames - len(v)))  # a stage absent on a frame took 0 there
        print(f"{k:<18}{a.mean():>9.2f}{np.median(a):>11.2f}{100 * a.mean() / total:>7.1f}%")
    print(f"{'total':<18}{total:>9.2f}")

    # -- floors -------------------------------------------------------------------------------
    peak, peak1, bw = peak_gflops(), peak_gflops(1), bandwidth_gbs()
    print(f"\n# floors on this machine: float32 peak {peak:.0f} GFLOP/s (torch threads in force), "
          f"{peak1:.0f} GFLOP/s on one thread; copy bandwidth {bw:.1f} GB/s")
    n_particles = cfg.particles.num_particles
    cascade = set(cfg.fusion.cascade)
    encoders = [c for c in cfg.classifiers if c in ("gray", "gradient")]
    for c in encoders:
        scored = max(cfg.fusion.cascade_keep, round(cfg.fusion.top_fraction * n_particles)) \
            if c in cascade else n_particles
        flops = 2 * scored * ENCODER_MACS
        patch_bytes = scored * 1024 * 4 * 3  # warp out, features in and out (float32)
        got = np.mean(stages.get(f"score_{c}", [float("nan")]))
        print(f"score_{c:<12} {scored} particles: {flops / 1e6:.0f} MFLOP -> {1e3 * flops / (peak * 1e9):.2f} ms "
              f"at peak, patches {patch_bytes / 1e6:.1f} MB -> {1e3 * patch_bytes / (bw * 1e9):.3f} ms; "
              f"measured {got:.2f} ms")
    if "siamese" in cfg.classifiers:
        gflops = 2 * sum(SIAMESE_MACS.values()) / 1e9
        med, best = siamese_alone_ms()
        searches = 2 if cfg.recovery.local_first else 1
        got = np.mean(stages.get("look_siamese", [float("nan")]))
        print(f"look_siamese       {searches} searches of {gflops:.2f} GFLOP each -> "
              f"{1e3 * gflops / peak1:.2f} ms each at one thread's peak (they run on two threads at once); "
              f"the networks alone on onnxruntime, one thread: {med:.2f} ms (best {best:.2f}); measured {got:.2f} ms")
    if encoders:
        a = cfg.autoencoder
        samples = a.num_positives + a.num_negatives + (a.init_positives if a.keep_first_positives else 0)
        macs = fine_tune_macs(samples, a.iterations, a.tune_solver) * len(encoders)
        share = updates / max(n_frames, 1)
        got = np.mean(stages.get("learn", [float("nan")]))
        at_peak = 1e3 * 2 * macs / (peak * 1e9)
        print(f"learn              fine-tuning ({a.tune_solver} solver) {a.iterations} iterations x {samples} "
              f"samples x {len(encoders)} networks: {2 * macs / 1e6:.0f} MFLOP -> {at_peak:.2f} ms at peak, on "
              f"{100 * share:.1f}% of frames -> {share * at_peak:.2f} ms a frame; measured {got:.2f} ms a frame "
              f"(with the other updates)")


def fine_tune_macs(samples: int, iterations: int, solver: str) -> float:
    """Multiply-adds of one network's online fine-tuning (encoder 1024-500-100 and the unit).

    ``autograd``: forward and backward of every layer each iteration (3 x the forward). ``gram`` /
    ``joint``: the first layer's output on the fixed samples once (S x 1024 x 500) and its Gram
    matrix (S^2 x 1024), then each iteration that output moved through the Gram matrix (S^2 x 500)
    with the layers above forward and backward (3 x S x (500 x 100 + 100)), and the first layer's
    weights written once at the end (500 x S x 1024) (:mod:`caftrack.classifiers.autoencoder.gram_descent`)."""
    s, d, h1, h2 = samples, 1024, 500, 100
    if solver == "autograd":
        return 3.0 * iterations * s * ENCODER_MACS
    return s * d * h1 + s * s * d + iterations * (s * s * h1 + 3 * s * (h1 * h2 + h2)) + h1 * s * d

if __name__ == "__main__":
    run_main(main)
