"""Demo: track the bundled CarDark clip (OTB-2013 CarDark, frames 1-100) with the shipped weights.

    python examples/demo.py --out demo-out        # what `make demo` runs

Tracks with ``caf-plus`` (the tracker the README recommends for tracking something; ``--tracker
NAME`` takes any registry name, e.g. ``--tracker caf`` for the paper's tracker) and writes
``<out>/cardark.mp4`` (annotated: tracked box red, ground truth green, frame number and the fusion
weights), ``<out>/cardark-boxes.txt`` (OTB format, 1-based), ``<out>/cardark-frames.csv``
(per-frame log, 0-based boxes) and ``<out>/cardark-fusion-weights.png`` (the paper's Fig. 7
plot), and prints the mean IoU against the ground truth and the mean frames/s. Then it tracks the
same frames with the paper's ``caf`` (``--compare``; ``--compare none`` skips it) and prints its
numbers too, writing nothing. The tracking loop is the one ``caftrack track`` uses
(:func:`caftrack.io.run_loop.run_tracker`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
#: the demo's tracker unless --tracker says otherwise: what `caftrack track` runs by default
DEFAULT_TRACKER = "caf-plus"  # caftrack.registry.RECOMMENDED
#: the second tracker whose numbers the demo prints (the paper's)
DEFAULT_COMPARE = "caf"


def _variant(name: str, particles: int | None) -> str:
    """``name`` with ``particles.num_particles`` overridden (CAF names only), else ``name``."""
    if particles is None or not name.startswith("caf"):
        return name
    if name.endswith("]"):
        return f"{name[:-1]},particles.num_particles={particles}]"
    return f"{name}[particles.num_particles={particles}]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder (default demo-out)")
    ap.add_argument("--frames", type=int, default=None, help="track only the first N frames (default: all 100)")
    ap.add_argument("--particles", type=int, default=None, help="particles (default: each tracker's own)")
    ap.add_argument("--tracker", default=DEFAULT_TRACKER,
                    help=f"the tracker whose outputs are written (default {DEFAULT_TRACKER}; the paper's: caf)")
    ap.add_argument("--compare", default=DEFAULT_COMPARE,
                    help=f"a second tracker whose numbers are printed (default {DEFAULT_COMPARE}; none: skip)")
    args = ap.parse_args(argv)

    from caftrack import registry
    from caftrack.foundation.errors import CaftrackError
    from caftrack.io.frames import open_source
    from caftrack.io.fusion_plot import plot_fusion_weights
    from caftrack.io.run_loop import run_tracker

    out: Path = args.out
    compare = None if args.compare.lower() in ("", "none") or args.compare == args.tracker else args.compare
    try:
        src = open_source(CLIP)
        tracker = registry.make_tracker(_variant(args.tracker, args.particles))
        result = run_tracker(
            tracker, src, None, max_frames=args.frames,
            results_path=out / "cardark-boxes.txt", log_path=out / "cardark-frames.csv", video_path=out / "cardark.mp4",
        )
        if result.error is not None:
            raise result.error
        frames = "frames 1-100" if args.frames is None else f"frames 1-{result.n_frames}"
        plot_fusion_weights(result.rows, out / "cardark-fusion-weights.png",
                            title=f"{args.tracker} fusion weights, CarDark {frames}")
        other = None
        if compare is not None:
            other = run_tracker(registry.make_tracker(_variant(compare, args.particles)), src, None,
                                max_frames=args.frames, progress=False)
            if other.error is not None:
                raise other.error
    except CaftrackError as exc:
        print(f"demo: error: {exc}", file=sys.stderr)
        return 2
    print(f"CarDark ({frames}), {args.tracker}: mean IoU {result.mean_iou:.3f} vs ground truth, "
          f"{result.mean_fps:.2f} frames/s (tracker time, {result.wall_seconds:.1f} s wall)")
    for name in ("cardark.mp4", "cardark-boxes.txt", "cardark-frames.csv", "cardark-fusion-weights.png"):
        print(f"  wrote {out / name}")
    if other is not None:
        print(f"CarDark ({frames}), {compare} (for comparison, nothing written): mean IoU {other.mean_iou:.3f}, "
              f"{other.mean_fps:.2f} frames/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
