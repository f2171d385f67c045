"""malloc_tuning: the tracker's per-frame arrays stop costing fresh pages, and the user's own
allocator choice wins. Page faults are counted (``ru_minflt``), not time: no test here reads a clock."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"

PROBE = r"""
import resource, sys
import cv2
from pathlib import Path
from caftrack import CAFConfig, CAFTracker
from caftrack.foundation.boxes import parse_box
from caftrack.tracking.malloc_tuning import keep_frame_buffers
clip = Path(sys.argv[1])
frames = [cv2.imread(str(p)) for p in sorted((clip / "img").glob("*.jpg"))[:26]]
x, y, w, h = parse_box((clip / "groundtruth_rect.txt").read_text().splitlines()[0])
t = CAFTracker(CAFConfig(threads=1).replace(particles__num_particles=600))
t.init(frames[0], (x - 1, y - 1, w, h))
for f in frames[1:6]:
    t.update(f)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for f in frames[6:]:
    t.update(f)
print(keep_frame_buffers(), (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20)
"""


def _probe(**env: str) -> tuple[bool, float]:
    full = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_") and k != "CAFTRACK_MALLOC_TUNING"}
    full.pop("LD_PRELOAD", None)
    out = subprocess.run([sys.executable, "-c", PROBE, str(CLIP)], env={**full, **env}, capture_output=True,
                         text=True, check=True, cwd=ROOT)
    applied, faults = out.stdout.split()
    return applied == "True", float(faults)


linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt is Linux-only")


@linux_only
def test_tuned_frames_take_far_fewer_fresh_pages():
    """Against glibc's default mmap threshold (128 KB) held fixed, every per-frame array is mapped
    and zero-filled anew (about 9,700 faults a frame here); tuned, they come from the heap (tens).
    Not against glibc left to itself: its threshold moves with the frees, so its count ranged
    from 15 to 810 a frame over four runs of this probe, and a comparison with it was flaky."""
    applied, tuned = _probe()
    skipped, mapped = _probe(MALLOC_MMAP_THRESHOLD_="131072")
    assert applied and not skipped
    assert mapped > 1000  # the probe's arrays are above 128 KB: each one is a fresh mapping
    assert tuned < 0.05 * mapped


@linux_only
@pytest.mark.parametrize("env", [{"MALLOC_TRIM_THRESHOLD_": "1000000"}, {"MALLOC_MMAP_THRESHOLD_": "1000000"},
                                 {"CAFTRACK_MALLOC_TUNING": "0"}, {"LD_PRELOAD": "libc.so.6"}])
def test_the_users_own_choice_is_left_alone(env):
    applied, _ = _probe(**env)
    assert not applied


def test_applied_once_and_the_answer_is_kept(monkeypatch):
    from caftrack.tracking import malloc_tuning

    calls = []
    monkeypatch.setattr(malloc_tuning, "_state", {})
    monkeypatch.setattr(malloc_tuning, "_apply", lambda: calls.append(1) or True)
    assert malloc_tuning.keep_frame_buffers() and malloc_tuning.keep_frame_buffers()
    assert calls == [1]
