"""``benchmarks/ablation_table.py`` on run folders that lack some of the root's sequences (issue 16
case 8): it scores the sequences every tracker has, names the rest on stderr, and gives one-line
errors (exit 2) where there is nothing to score, never a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from caftrack.cli import main

from synthetic import write_dataset

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "ablation_table.py"


def table(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("abl")
    root = write_dataset(tmp / "data", n_frames=6)  # SynA, SynB, SynC
    common = ["--root", str(root), "--attributes", str(root / "attributes.tsv"), "--no-progress"]
    assert main(["bench", *common, "--subset", "SynA,SynB", "--trackers", "opencv-kcf", "--out", str(tmp / "r1")]) == 0
    assert main(["bench", *common, "--subset", "SynB,SynC", "--trackers", "opencv-mosse", "--out", str(tmp / "r2"),
                 "--seeds", "2"]) == 0
    return tmp


def test_a_run_without_some_sequences_scores_what_is_there_and_says_what_is_missing(runs):
    proc = table(runs / "r1", "--root", runs / "data")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == ""  # r1 holds SynA and SynB only: nothing is left out of it
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("| tracker | seeds | all 2: AUC |") and "vehicles 0" in lines[0]
    assert lines[2].startswith("| `opencv-kcf` | 1 | ") and lines[2].endswith("| - | - | - | - |")  # no vehicle, new
    # robustness beside the means: per set, the targets below 0.40 and the worst three (of 2 here)
    assert lines[4].startswith("| tracker | all 2: robustness |")
    kcf = lines[6].split(" | ")
    assert kcf[0] == "| `opencv-kcf`" and " of 2 below 0.40; worst: Syn" in kcf[1] and "0 of 0 below" in kcf[4]

    both = table(runs / "r1", runs / "r2", "--root", runs / "data", "--per-sequence")
    assert both.returncode == 0, both.stderr
    assert [ln.split(" | ")[0] for ln in both.stdout.splitlines()[2:]] == ["| SynB"]  # the one both trackers have
    assert both.stderr.strip() == ("note: scored on 1 of the 3 sequences in the runs; left out SynA, SynC "
                                   "(opencv-kcf lacks SynC; opencv-mosse lacks SynA)")

    (runs / "r2" / "opencv-mosse" / "seed-1" / "SynC.txt").unlink()  # an unfinished seed
    part = table(runs / "r2", "--root", runs / "data")
    assert part.returncode == 0 and "all 1: AUC" in part.stdout.splitlines()[0]
    assert "left out SynC (opencv-mosse lacks SynC)" in part.stderr


@pytest.mark.parametrize("args, needle", [
    (["r1", "r3"], "run folder"),
    (["r1", "--trackers", "caf"], "no results of caf"),
])
def test_nothing_to_score_is_a_one_line_error(runs, args, needle):
    proc = table(*[runs / a if a.startswith("r") else a for a in args], "--root", runs / "data")
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(err) == 1 and err[0].startswith("ablation_table: error: ") and needle in err[0]


def test_no_sequence_in_common_or_no_ground_truth_is_a_one_line_error(runs, tmp_path):
    import shutil

    for r in ("r1", "r2"):
        shutil.copytree(runs / r, tmp_path / r)
    (tmp_path / "r2" / "opencv-mosse" / "SynB.txt").unlink()
    proc = table(tmp_path / "r1", tmp_path / "r2", "--root", runs / "data")
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and err == [f"ablation_table: error: no sequence has results from every tracker "
                                            f"(and seed) in {tmp_path / 'r1'}, {tmp_path / 'r2'}"]
    proc = table(runs / "r1", "--root", tmp_path)  # no sequence folders there
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(err) == 1 and "sequence SynA" in err[0]


def test_the_oracle_table_bounds_every_tracker(runs):
    """``--oracle`` on the one sequence both runs have (SynB): the per-sequence oracle is the better
    tracker's score, and the per-frame oracle's AUC is at least that (its boxes are chosen by overlap,
    so its P@20 need not be)."""
    proc = table(runs / "r1", runs / "r2", "--root", runs / "data", "--oracle")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "| set | `opencv-kcf` | `opencv-mosse` | per-sequence oracle | per-frame oracle |"
    row = lines[2].strip("| ").split(" | ")
    assert row[0] == "all 1"
    (kcf, mosse, by_seq, by_frame) = [tuple(map(float, c.split(" / "))) for c in row[1:]]
    assert by_seq == (max(kcf[0], mosse[0]), max(kcf[1], mosse[1]))
    assert by_frame[0] >= by_seq[0] - 1e-3
    assert len(lines) == 3  # the splits are empty for the synthetic names: no row for them
