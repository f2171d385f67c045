#!/usr/bin/env python
"""Speed of caftrack's trackers on real OTB sequences: per stage, and side by side in one run.

Tracks each SEQUENCE (``--sequence Car4,Deer,...``; default Car4 from ../shared/data/otb/sequences,
else the bundled CarDark-100 clip) from frames held in memory (image decoding is I/O, not
tracking, and is excluded) and prints, over the frames after the first, the median, 90th
percentile, spread (IQR) and **mean** of milliseconds per frame for each stage the tracker reports
(CAF: look = the window classifiers' and the Siamese search, propagate, score_<classifier>,
fusion, learn = the updates and the auto-encoders' fine-tuning), the total, frames/s from the
median and from the mean, the share of frames with a fine-tuning, the torch thread count and
the load. The mean counts the fine-tuning frames, which the median hides.

    python benchmarks/speed.py [--tracker caf-plus] [--sequence Car4,Deer] [--frames N] [--threads N]
    python benchmarks/speed.py --tracker caf-plus --vs opencv-csrt,opencv-nano --sequence Car4,Deer,Skiing
    python benchmarks/speed.py --tracker caf-plus --long 10000      # memory over a long run

``--vs`` tracks the same frames with each tracker in turn, alternating over ``--rounds`` rounds
whose order rotates (A B C, B C A, C A B, ... on each sequence: a machine that speeds up or slows down
over the run does not favour the tracker that always runs first), and prints each one's median and
mean ms per frame per sequence, then over all the sequences' frames together the median and the mean
ms per frame, the mean frame rate (frames / seconds) and its ratio to the first tracker's, as the
median over the rounds; and the same ratio paired by round (each round's ratio of the two means, the
median over the rounds), which leaves out what the machine did between rounds. Compare speeds only
as ratios measured in one run: these machines are noisy. ``--long N``
tracks a synthetic N-frame video (a textured square drifting over a textured background) and prints the resident memory
(RSS) every N/10 frames.

This is a benchmark, not a test.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from caftrack.bench.datasets import load_folder_sequence, load_otb_sequence  # noqa: E402
from caftrack.foundation.boxes import iou_many  # noqa: E402
from caftrack.foundation.cpu import features_line  # noqa: E402
from caftrack.foundation.errors import CaftrackError  # noqa: E402
from caftrack.foundation.openmp_spin import shorten_openmp_spin  # noqa: E402
from caftrack.registry import make_tracker, parse, split_top_level  # noqa: E402


def find_sequence(name: str):
    shared = Path(os.environ.get("CAFTRACK_SHARED", ROOT.parent / "shared")) / "data" / "otb" / "sequences"
    if (shared / name).is_dir():
        return load_otb_sequence(shared, name)
    clip = ROOT / "data" / "clips" / "CarDark-100"
    print(f"# {shared / name} not found: using the bundled clip {clip}")
    return load_folder_sequence(clip / "img", clip / "groundtruth_rect.txt", name="CarDark-100")


def track_once(name: str, frames, box, seed: int, threads: int | None):
    """Per-frame seconds (updates only), per-stage ms rows, boxes, update count, init seconds."""
    tracker = make_tracker(name, seed=seed, threads=threads)
    t0 = time.perf_counter()
    tracker.init(frames[0], box)
    init_s = time.perf_counter() - t0
    seconds, stages, boxes, updates = [], [], [tuple(box)], 0
    for frame in frames[1:]:
        t0 = time.perf_counter()
        res = tracker.update(frame)
        seconds.append(time.perf_counter() - t0)
        timings = res.info.get("timings", {})
        stages.append({k: v * 1e3 for k, v in timings.items()})
        boxes.append(res.box)
        updates += bool(res.info.get("updated", False))
    return np.asarray(seconds), stages, np.asarray(boxes), updates, init_s


def header() -> None:
    import torch

    print(f"# torch {torch.__version__}, threads={torch.get_num_threads()}, "
          f"cpu={platform.processor() or platform.machine()}, "
          f"cores={os.cpu_count()}, load average={os.getloadavg()[0]:.2f}, "
          f"GOMP_SPINCOUNT={os.environ.get('GOMP_SPINCOUNT', 'unset')}"
          f"{' (caftrack set it)' if shorten_openmp_spin() else ''}")
    print(f"# {features_line()}")


def per_stage(args, seq, frames) -> None:
    n = len(frames)
    seconds, stages, boxes, updates, init_s = track_once(args.tracker, frames, seq.init_box, args.seed, args.threads)
    print(f"# {args.tracker} speed: {seq.name}, {n} frames ({n - 1} timed)")
    header()
    print(f"# init: {init_s * 1e3:.0f} ms")
    print(f"{'stage':<10}{'median ms':>11}{'p90 ms':>9}{'IQR ms':>9}{'mean ms':>9}")
    have = bool(stages and stages[0])
    # the stages in the order the tracker reports them (CAF: look, propagate, score_<classifier>, fusion, learn)
    names = list(dict.fromkeys(k for row in stages for k in row)) if have else ["total"]
    for name in names:
        col = np.asarray([row.get(name, 0.0) for row in stages]) if have else seconds * 1e3
        q1, q3 = np.percentile(col, [25, 75])
        print(f"{name:<10}{np.median(col):>11.2f}{np.percentile(col, 90):>9.2f}{q3 - q1:>9.2f}{col.mean():>9.2f}")
    ms = seconds * 1e3
    print(f"ms per frame (update wall time): median {np.median(ms):.2f}, mean {ms.mean():.2f}; "
          f"frames/s: median {1e3 / np.median(ms):.1f}, mean {1e3 / ms.mean():.1f}")
    print(f"updates: {updates} of {n - 1} frames ({100 * updates / (n - 1):.1f}%)")
    print(f"mean IoU over these frames: {iou_many(boxes, seq.ground_truth[:n]).mean():.3f}")


def compare(args, sequences) -> None:
    """``sequences``: ``[(seq, frames), ...]``; every tracker on every sequence, alternating, ``--rounds`` times."""
    names = [args.tracker] + split_top_level(args.vs)
    total = sum(len(f) - 1 for _, f in sequences)
    print(f"# one-run comparison: {', '.join(s.name for s, _ in sequences)} ({total} timed frames), "
          f"{args.rounds} rounds, order {' '.join(names)} rotated by one each round")
    header()
    # per tracker and round: the per-frame seconds of all sequences, concatenated
    pooled: dict[str, list[np.ndarray]] = {k: [] for k in names}
    for r in range(args.rounds):
        parts: dict[str, list[np.ndarray]] = {k: [] for k in names}
        order = names[r % len(names):] + names[:r % len(names)]
        for seq, frames in sequences:
            n = len(frames)
            for name in order:
                seconds, _, boxes, updates, _ = track_once(name, frames, seq.init_box, args.seed, args.threads)
                ms = seconds * 1e3
                parts[name].append(seconds)
                miou = iou_many(boxes, seq.ground_truth[:n]).mean()
                print(f"round {r + 1} {seq.name:<12} {name:<24} median {np.median(ms):7.2f} ms  "
                      f"mean {ms.mean():7.2f} ms  fine-tuned {100 * updates / (n - 1):5.1f}%  mean IoU {miou:.3f}",
                      flush=True)
        for name in names:
            pooled[name].append(np.concatenate(parts[name]))
    print(f"{'tracker':<26}{'median ms':>10}{'mean ms':>9}{'frames/s (mean)':>17}{'x ' + names[0]:>14}")
    base = np.median([s.mean() for s in pooled[names[0]]])
    for name in names:
        med = float(np.median([np.median(s) for s in pooled[name]])) * 1e3
        mean = float(np.median([s.mean() for s in pooled[name]]))
        print(f"{name:<26}{med:>10.2f}{mean * 1e3:>9.2f}{1 / mean:>17.1f}{base / mean:>14.2f}")
    ratios = ", ".join(f"{n_}: {np.median([s.mean() for s in pooled[n_]]) / base:.2f}x" for n_ in names[1:])
    print(f"(mean-frame-rate ratio of {names[0]} to each: {ratios}; over all frames of all sequences, "
          "median over the rounds)")
    paired = ", ".join(f"{n_}: {np.median([o.mean() / b.mean() for o, b in zip(pooled[n_], pooled[names[0]])]):.2f}x"
                       for n_ in names[1:])
    print(f"(the same, paired by round: each round's ratio, the median over the rounds: {paired})")


def long_run(args) -> None:
    """A synthetic N-frame video; RSS every N/10 frames (memory must stay flat)."""
    import cv2

    rng = np.random.default_rng(0)
    h, w = 240, 320
    bg = cv2.resize(rng.integers(0, 256, (30, 40, 3), dtype=np.uint8), (w, h), interpolation=cv2.INTER_CUBIC)
    tex = cv2.resize(rng.integers(0, 256, (8, 10, 3), dtype=np.uint8), (40, 32), interpolation=cv2.INTER_NEAREST)

    def frame(i):
        img = bg.copy()
        x = int(140 + 80 * np.sin(i / 50.0))
        y = int(100 + 50 * np.cos(i / 70.0))
        img[y:y + 32, x:x + 40] = tex
        return img, (float(x), float(y), 40.0, 32.0)

    tracker = make_tracker(args.tracker, seed=args.seed, threads=args.threads)
    f0, b0 = frame(0)
    tracker.init(f0, b0)
    step = max(1, args.long // 10)
    print(f"# {args.tracker}: {args.long} synthetic frames, RSS every {step}")
    t0 = time.perf_counter()
    for i in range(1, args.long):
        tracker.update(frame(i)[0])
        if i % step == 0 or i == args.long - 1:
            rss = _rss_mb()
            print(f"frame {i:>6}  RSS {rss:8.1f} MB  {i / (time.perf_counter() - t0):6.1f} frames/s", flush=True)


def _rss_mb() -> float:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:  # not Linux: peak RSS instead
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracker", default="caf",
                    help="registry name or variant (caf, caf-plus, 'caf[particles.num_particles=600]', opencv-csrt)")
    ap.add_argument("--sequence", default="Car4", help="one or more OTB sequences, comma separated")
    ap.add_argument("--frames", type=int, default=None, help="first N frames (default: all)")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--vs", default=None, help="comma list of trackers to compare with --tracker in one run")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--long", type=int, default=None, help="track a synthetic N-frame video and print RSS")
    args = ap.parse_args()
    for name in [args.tracker] + (split_top_level(args.vs) if args.vs else []):
        parse(name)  # a bad name or setting is reported before any frame is read

    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    if args.long:
        long_run(args)
        return
    sequences = []
    for name in split_top_level(args.sequence):
        seq = find_sequence(name)
        n = len(seq) if args.frames is None else min(args.frames, len(seq))
        sequences.append((seq, [seq.read_frame(i) for i in range(n)]))
    if args.vs:
        compare(args, sequences)
    else:
        for seq, frames in sequences:
            per_stage(args, seq, frames)


def run_main(entry) -> None:
    """Run ``entry()``; bad input (a tracker name, a setting, a sequence) ends it with one line and exit code 2."""
    try:
        entry()
    except CaftrackError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    run_main(main)
