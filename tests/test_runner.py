"""End-to-end ``caftrack bench`` + ``caftrack report`` on a tiny synthetic OTB-layout dataset
(tests/synthetic.py: 3 sequences x 15 frames, 120x90), with the deterministic OpenCV KCF and
MOSSE trackers: local vs Dask executors, resume, a failing job, and the report's numbers."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from caftrack.bench.scoring import score_sequence
from caftrack.cli import main
from caftrack.io.results import read_boxes

from synthetic import write_dataset

TRACKERS = "opencv-kcf,opencv-mosse"
SEQS = ("SynA", "SynB", "SynC")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("otb"), n_frames=15)


def bench(data: Path, out: Path, *extra: str) -> int:
    return main([
        "bench", "--root", str(data), "--subset", ",".join(SEQS), "--trackers", TRACKERS,
        "--out", str(out), "--attributes", str(data / "attributes.tsv"), "--no-progress", *extra,
    ])


def result_files(runs: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(runs)): p.read_bytes()
        for p in sorted(runs.rglob("*.txt"))
        if not p.name.endswith(".times.txt") and p.name != "errors.log"
    }


@pytest.fixture(scope="module")
def two_runs(data, tmp_path_factory):
    """The same bench (2 trackers x 3 sequences x 2 seeds) with the local executor and with Dask
    (a LocalCluster of 2 workers), and the report of the local one."""
    base = tmp_path_factory.mktemp("runs")
    local, dask = base / "local", base / "dask"
    assert bench(data, local, "--seeds", "2") == 0
    assert bench(data, dask, "--seeds", "2", "--executor", "dask", "--workers", "2") == 0
    rep = base / "rep"
    assert main(["report", str(local), "--out", str(rep)]) == 0
    return local, dask, rep


def test_local_and_dask_give_identical_result_files(two_runs):
    local, dask, _ = two_runs
    files = result_files(local)
    expected = {f"{t}/{s}.txt" for t in TRACKERS.split(",") for s in SEQS}
    expected |= {f"{t}/seed-1/{s}.txt" for t in TRACKERS.split(",") for s in SEQS}
    assert set(files) == expected
    assert files == result_files(dask)  # byte-identical


def test_every_job_has_one_box_and_one_time_per_frame(two_runs):
    local, _, _ = two_runs
    for t in TRACKERS.split(","):
        for s in SEQS:
            times = (local / t / f"{s}.times.txt").read_text().split()
            assert len(times) == 15 and all(float(x) >= 0 for x in times)
            assert len(read_boxes(local / t / f"{s}.txt")) == 15


def test_manifest_records_trackers_seeds_executor_and_attributes(two_runs):
    import json

    local, dask, _ = two_runs
    man = json.loads((local / "manifest.json").read_text())
    assert man["trackers"] == TRACKERS.split(",") and man["seeds"] == 2 and man["executor"] == "local"
    assert man["sequences"]["SynB"]["attributes"] == ["IV", "OCC"]  # in ATTRIBUTES order
    assert json.loads((dask / "manifest.json").read_text())["executor"] == "dask"


def test_report_overall_cells_are_means_of_per_sequence_scores(data, two_runs):
    local, _, rep = two_runs
    md = (rep / "report.md").read_text()
    t1 = md.split("## Table 1")[1].split("## Table 2")[0]
    t2 = md.split("## Table 2")[1].split("## Speed")[0]
    header = [c.strip() for c in t1.splitlines()[2].strip("|").split("|")]
    assert header[1:] == TRACKERS.split(",")
    prec, auc = {}, {}
    for t in TRACKERS.split(","):
        scores = [
            score_sequence(s, read_boxes(local / t / f"{s}.txt"), read_boxes(data / s / "groundtruth_rect.txt"))
            for s in SEQS
        ]
        prec[t] = np.mean([sc.precision20 for sc in scores])
        auc[t] = np.mean([sc.auc for sc in scores])
    for table, vals in ((t1, prec), (t2, auc)):
        overall = next(ln for ln in table.splitlines() if ln.startswith("| Overall (3)"))
        cells = [c.strip().strip("*") for c in overall.strip("|").split("|")[1:]]
        best = max(round(v, 3) for v in vals.values())
        for cell, t in zip(cells, TRACKERS.split(",")):
            score, rank = cell.split("/")
            assert score == f"{vals[t]:.3f}"
            assert (rank == "1") == (round(vals[t], 3) == best)
        # attributes absent from the synthetic set show '-'; IV has 2 sequences
        assert re.search(r"^\| OPR \(0\) \| - \| - \|$", table, re.M)
        assert re.search(r"^\| IV \(2\) \|", table, re.M)


def test_report_writes_speed_seeds_tables_and_plots(two_runs):
    _, _, rep = two_runs
    assert "| opencv-kcf |" in (rep / "report.md").read_text().split("## Speed")[1]  # speed + seeds table
    speed = (rep / "speed.csv").read_text().splitlines()
    assert speed[1].startswith("opencv-kcf,") and speed[1].split(",")[2] == "2"
    for f in ("table1_precision.csv", "table2_success.csv", "per_sequence.csv",
              "plots/success_Overall.png", "plots/precision_IV.png", "plots/success_FM.png"):
        assert (rep / f).stat().st_size > 0, f
    assert not (rep / "plots/success_OPR.png").exists()
    per_seq = (rep / "per_sequence.csv").read_text().splitlines()
    assert len(per_seq) == 1 + len(SEQS)


def test_report_refuses_a_missing_published_folder(two_runs, tmp_path, capsys):
    local, _, _ = two_runs
    assert main(["report", str(local), "--out", str(tmp_path / "rep"), "--published", "/nonexistent-ok"]) == 2
    assert "published results folder /nonexistent-ok not found" in capsys.readouterr().err


def test_resume_reruns_only_missing_job(data, tmp_path):
    runs = tmp_path / "runs"
    assert bench(data, runs) == 0
    before = {p: p.stat().st_mtime_ns for p in runs.rglob("*.txt")}
    victim = runs / "opencv-kcf" / "SynB.txt"
    content = victim.read_bytes()
    victim.unlink()
    # a job killed mid-write leaves only temporary files behind
    (runs / "opencv-kcf" / ".SynB.txt.abc123.tmp").write_text("1,2,3")
    (runs / "opencv-kcf" / ".SynB.times.txt.xyz.tmp").write_text("0.1")
    assert bench(data, runs) == 0
    man = __import__("json").loads((runs / "manifest.json").read_text())
    assert man["invocations"][-1]["ran"] == 1 and man["invocations"][-1]["skipped"] == 5
    assert victim.read_bytes() == content
    assert not list(runs.rglob("*.tmp"))
    for p, m in before.items():
        if p.name not in ("SynB.txt", "SynB.times.txt") or p.parent.name != "opencv-kcf":
            assert p.stat().st_mtime_ns == m, p  # untouched
    # results + times + job record, no duplicates
    names = sorted(p.name for p in (runs / "opencv-kcf").glob("SynB*"))
    assert names == ["SynB.job.json", "SynB.times.txt", "SynB.txt"]
    assert len(read_boxes(victim)) == 15
    # a third run does nothing
    assert bench(data, runs) == 0
    man = __import__("json").loads((runs / "manifest.json").read_text())
    assert man["invocations"][-1]["ran"] == 0


def test_failing_job_is_logged_and_others_complete(data, tmp_path, capsys):
    broken = tmp_path / "broken"
    shutil.copytree(data, broken)
    (broken / "SynB" / "img" / "0005.jpg").write_bytes(b"not a jpeg")
    runs = tmp_path / "runs"
    assert bench(broken, runs, "--workers", "2") == 2
    cap = capsys.readouterr()
    assert "6 jobs: 6 ran, 0 already done, 2 failed" in cap.out
    assert "caftrack: error: 2 of 6 jobs failed; tracebacks in" in cap.err
    log = (runs / "errors.log").read_text()
    for t in TRACKERS.split(","):
        assert f"job {t}/SynB/seed-0 failed" in log
        err = (runs / t / "SynB.error.txt").read_text()
        assert "Traceback" in err and "FrameError" in err and "0005.jpg" in err
        assert not (runs / t / "SynB.txt").exists()
        for s in ("SynA", "SynC"):
            assert len(read_boxes(runs / t / f"{s}.txt")) == 15
    # the report scores the sequences every tracker finished, and says what it left out
    assert main(["report", str(runs), "--out", str(tmp_path / "rep"), "--no-plots"]) == 0
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "left out (not finished by every tracker): SynB" in md and "| Overall (2) |" in md
    # repaired, a rerun runs only the two failed jobs and clears their error files
    shutil.copy(data / "SynB" / "img" / "0005.jpg", broken / "SynB" / "img" / "0005.jpg")
    assert bench(broken, runs) == 0
    assert "6 jobs: 2 ran, 4 already done, 0 failed" in capsys.readouterr().out
    assert not list(runs.rglob("*.error.txt"))


def test_unknown_tracker_is_one_line_error(data, tmp_path, capsys):
    rc = main(["bench", "--root", str(data), "--subset", "SynA", "--trackers", "nope", "--out", str(tmp_path / "r")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "unknown tracker 'nope'" in err and "opencv-kcf" in err and "caf-gray" in err


def test_caf_run_logs_fusion_weights(data, tmp_path, monkeypatch):
    """CAF (200 particles, 10 frames) through the runner: per-frame log + Fig. 7 plot."""
    from caftrack import registry
    from caftrack.bench.datasets import load_otb_sequence
    from caftrack.bench.runner import run_benchmark
    from caftrack.tracking.tracker import CAFTracker

    CAFTracker(particles__num_particles=200)  # the shipped weights load (a broken constructor fails here)
    monkeypatch.setitem(registry.TRACKERS, "caf",
                        lambda seed=0, threads=None: CAFTracker(particles__num_particles=200, seed=seed))
    # a 10-frame copy of SynA, so that the run and the report's ground truth agree
    short = tmp_path / "otb10" / "SynA"
    (short / "img").mkdir(parents=True)
    full = load_otb_sequence(data, "SynA", attributes=None)
    for f in full.frames[:10]:
        shutil.copy(f, short / "img" / f.name)
    gt_lines = (data / "SynA" / "groundtruth_rect.txt").read_text().splitlines()[:10]
    (short / "groundtruth_rect.txt").write_text("\n".join(gt_lines) + "\n")
    data = short.parent
    seq = load_otb_sequence(data, "SynA", attributes=None)
    seq = type(seq)(seq.name, seq.frames, seq.ground_truth, frozenset({"IV"}))
    runs = tmp_path / "runs"
    summary = run_benchmark([seq], ["caf"], runs, progress=False)
    assert not summary.failed, (runs / "errors.log").read_text()
    from caftrack.io.track_log import read_track_log

    rows = read_track_log(runs / "caf" / "SynA.frames.csv")
    assert len(rows) == 10 and all(0 <= r.weight_gray <= 1 for r in rows[1:])
    rep = tmp_path / "rep"
    assert main(["report", str(runs), "--root", str(data), "--out", str(rep), "--fusion-seqs", "SynA",
                 "--no-plots"]) == 0
    assert (rep / "fusion" / "caf_SynA.png").stat().st_size > 0


def test_a_bench_job_and_caftrack_track_give_the_same_boxes(data, tmp_path):
    """One tracking loop: a benchmark job (run_job) and ``caftrack track`` on the same sequence
    write the same results file, and the job result says what it ran."""
    from caftrack.bench.datasets import load_otb_sequence
    from caftrack.bench.runner import Job, JobResult, run_job

    seq = load_otb_sequence(data, "SynA", attributes=None)
    r = run_job(Job("opencv-kcf", seq, 0, str(tmp_path / "runs"), stream=False))
    assert isinstance(r, JobResult) and r.ok, r.traceback
    assert (r.key, r.frames, r.log) == ("opencv-kcf/SynA/seed-0", 15, None)
    assert len(r.times.split()) == 15 and not (tmp_path / "runs").exists()  # Dask-style: nothing written
    out = tmp_path / "track.txt"
    assert main(["track", str(data / "SynA"), "--tracker", "opencv-kcf", "--out", str(out)]) == 0
    assert out.read_text() == r.boxes
    # a frame that cannot be read fails the job (ok=False, traceback) and, streaming, leaves the
    # boxes tracked before it in the partial file
    broken = type(seq)("SynA", seq.frames[:2] + (tmp_path / "missing.jpg",), seq.ground_truth[:3])
    bad = run_job(Job("opencv-kcf", broken, 0, str(tmp_path / "runs")))
    assert not bad.ok and "FrameError" in bad.traceback and "missing.jpg" in bad.traceback
    assert bad.boxes is None and bad.key == "opencv-kcf/SynA/seed-0"
    assert (tmp_path / "runs" / "opencv-kcf" / ".SynA.txt.partial").read_text() == "".join(r.boxes.splitlines(True)[:2])
