#!/usr/bin/env python
"""Record presets' boxes on the bundled clip as test fixtures (seed 0, threads 1, 100 frames of
data/clips/CarDark-100): ``tests/fixtures/<name>-cardark100-boxes.txt``, one ``frame x y w h`` line per
frame (0-based, 6 decimals), the header naming the commit and the CPU.

    python benchmarks/record_fixtures.py caf-plus-0.9 caf-plus-0.8 ...

A new preset's fixture is recorded once, when the preset is added, and never rewritten; the fixtures of
caf-plus-0.3 ... 0.9 were recorded this way from commit 5fc28db's code, before the redesign of issue 30
(``tests/test_tracker_plus.py`` holds every preset to its fixture).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from caftrack.bench.datasets import load_folder_sequence  # noqa: E402
from caftrack.foundation.cpu import features_line  # noqa: E402
from caftrack.registry import make_tracker  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    names = sys.argv[1:] if argv is None else argv
    clip = ROOT / "data" / "clips" / "CarDark-100"
    seq = load_folder_sequence(clip / "img", clip / "groundtruth_rect.txt", name="CarDark-100")
    frames = [seq.read_frame(i) for i in range(len(seq))]
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip() or "unknown"
    for name in names:
        boxes = np.array([r.box for r, _ in make_tracker(name, threads=1).track(frames, seq.init_box)])
        out = ROOT / "tests" / "fixtures" / f"{name}-cardark100-boxes.txt"
        lines = [f"# {name} (commit {rev}, seed 0, threads 1) on data/clips/CarDark-100; frame x y w h (0-based),",
                 f"# 6 decimals. CPU: {features_line()}"]
        lines += [f"{i} " + " ".join(f"{v:.6f}" for v in b) for i, b in enumerate(boxes, 1)]
        out.write_text("\n".join(lines) + "\n")
        print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
