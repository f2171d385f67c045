"""Demo: track the bundled CarDark clip (OTB-2013 CarDark, frames 1-100) with the shipped weights.

    python examples/demo.py --out demo-out        # what `make demo` runs

Writes ``<out>/cardark.mp4`` (annotated: tracked box red, ground truth green, frame number and the
two fusion weights), ``<out>/cardark-boxes.txt`` (OTB format, 1-based), ``<out>/cardark-frames.csv``
(per-frame log, 0-based boxes) and ``<out>/cardark-fusion-weights.png`` (the paper's Fig. 7 plot),
and prints the mean IoU against the ground truth and the mean frames/s. The tracking loop is
the one ``caftrack track`` uses (:func:`caftrack.io.run_loop.run_tracker`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder (default demo-out)")
    ap.add_argument("--frames", type=int, default=None, help="track only the first N frames (default: all 100)")
    ap.add_argument("--particles", type=int, default=None, help="particles (default: the paper's 1000)")
    args = ap.parse_args(argv)

    from caftrack import CAFTracker
    from caftrack.foundation.errors import CaftrackError
    from caftrack.io.frames import open_source
    from caftrack.io.fusion_plot import plot_fusion_weights
    from caftrack.io.run_loop import run_tracker

    out: Path = args.out
    try:
        src = open_source(CLIP)
        tracker = CAFTracker() if args.particles is None else CAFTracker(particles__num_particles=args.particles)
        result = run_tracker(
            tracker, src, None, max_frames=args.frames,
            results_path=out / "cardark-boxes.txt", log_path=out / "cardark-frames.csv", video_path=out / "cardark.mp4",
        )
        if result.error is not None:
            raise result.error
        plot_fusion_weights(result.rows, out / "cardark-fusion-weights.png",
                            title="CAF fusion weights, CarDark frames 1-100" if args.frames is None
                            else f"CAF fusion weights, CarDark frames 1-{result.n_frames}")
    except CaftrackError as exc:
        print(f"demo: error: {exc}", file=sys.stderr)
        return 2
    print(f"CarDark (frames 1-{result.n_frames}): mean IoU {result.mean_iou:.3f} vs ground truth, "
          f"{result.mean_fps:.2f} frames/s (tracker time, {result.wall_seconds:.1f} s wall)")
    for name in ("cardark.mp4", "cardark-boxes.txt", "cardark-frames.csv", "cardark-fusion-weights.png"):
        print(f"  wrote {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
