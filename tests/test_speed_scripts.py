"""``benchmarks/speed.py`` and ``benchmarks/frame_profile.py`` on a bad tracker name or setting: one
line naming the problem, exit code 2 (as ``ablation_table.py``'s), no traceback, and nothing tracked
first (the brief's rule for bad input, which the benchmark scripts follow as the CLI does)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCHMARKS / script), *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("script, args, named", [
    # a setting one classifier needs of another (dcf.seed_fraction seeds at the filter's peak)
    ("speed.py", ["--tracker", "caf-plus", "--vs", "caf-plus[classifiers=(siamese,)],opencv-nano"], "add 'dcf'"),
    ("speed.py", ["--tracker", "caf-plus[particles.no_such_key=3]"], "no_such_key"),
    ("frame_profile.py", ["--tracker", "no-such-tracker"], "no-such-tracker"),
])
def test_a_bad_tracker_is_one_line_and_nothing_is_tracked(script, args, named):
    proc = run(script, *args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], proc.stderr
    assert "round 1" not in proc.stdout and "# cpu:" not in proc.stdout  # it stopped before the header and any frame
