"""``caftrack bench`` resume never trusts a damaged or stale file (issue 8 case 4): a job is done
only when its files parse with one entry per frame and its fingerprint matches; anything else
is set aside and rerun, and the manifest says why. Also: another root is refused, outputs are
checked first, ``--subset available`` names what it skipped, and a bench killed mid-job resumes
to the same bytes as an uninterrupted run. Fault fixtures are made here from a clean run."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

import caftrack
from caftrack import registry
from caftrack.bench.datasets import load_otb_sequence
from caftrack.bench.job_record import first_difference, job_fingerprint, sequence_fingerprint, tracker_fingerprint
from caftrack.bench.layout import is_results_file
from caftrack.cli import main
from caftrack.io.results import read_boxes

from synthetic import write_dataset

TRACKERS = "opencv-kcf,opencv-mosse"
SEQS = ("SynA", "SynB", "SynC")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("otb"), n_frames=15)


def bench(data: Path, out: Path, *extra: str, trackers: str = TRACKERS, subset: str = ",".join(SEQS)) -> int:
    return main(["bench", "--root", str(data), "--subset", subset, "--trackers", trackers, "--out", str(out),
                 "--attributes", str(data / "attributes.tsv"), "--no-progress", *extra])


def boxes_files(runs: Path) -> dict[str, bytes]:
    """Every results file (``<Seq>.txt``, by the layout's own rule), outside stale/, by relative path."""
    return {str(p.relative_to(runs)): p.read_bytes() for p in sorted(runs.rglob("*.txt"))
            if "stale" not in p.parts and is_results_file(p)}


def last_invocation(runs: Path) -> dict:
    return json.loads((runs / "manifest.json").read_text())["invocations"][-1]


@pytest.fixture(scope="module")
def reference(data, tmp_path_factory):
    runs = tmp_path_factory.mktemp("ref") / "runs"
    assert bench(data, runs, "--seeds", "2") == 0
    return runs


def test_damaged_files_are_rerun_and_the_manifest_says_why(data, reference, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(reference, runs)
    kcf, mosse = runs / "opencv-kcf", runs / "opencv-mosse"
    text = (kcf / "SynA.txt").read_text()
    (kcf / "SynA.txt").write_text(text[: len(text) // 2 + 3])  # half-written: cut inside a line
    lines = (kcf / "SynB.txt").read_text().splitlines(True)
    (kcf / "SynB.txt").write_text("".join(lines[:12]))  # short
    (kcf / "SynC.txt").write_text("")  # empty
    times = (mosse / "SynA.times.txt").read_text().splitlines(True)
    (mosse / "SynA.times.txt").write_text("".join(times[:-1]))  # short times
    (mosse / "SynB.times.txt").unlink()  # missing times
    (mosse / "SynC.job.json").write_text("{not json")  # damaged record
    edited = (mosse / "seed-1" / "SynA.txt").read_text().replace(",", ".0,", 1)  # the same boxes, other bytes
    (mosse / "seed-1" / "SynA.txt").write_text(edited)
    (mosse / "seed-1" / "SynB.job.json").unlink()  # results without a record (an older caftrack)
    capsys.readouterr()
    assert bench(data, runs, "--seeds", "2") == 0
    cap = capsys.readouterr()
    assert "12 jobs: 8 ran, 4 already done, 0 failed" in cap.out
    assert "reran 8 job(s)" in cap.err
    why = last_invocation(runs)["reruns"]
    assert why == {
        "opencv-kcf/SynA/seed-0": why["opencv-kcf/SynA/seed-0"],
        "opencv-kcf/SynB/seed-0": "results file has 12 boxes for 15 frames",
        "opencv-kcf/SynC/seed-0": "results file has 0 boxes for 15 frames",
        "opencv-mosse/SynA/seed-0": "times file has 14 values for 15 frames",
        "opencv-mosse/SynB/seed-0": "times file SynB.times.txt is missing",
        "opencv-mosse/SynC/seed-0": "job record SynC.job.json is damaged",
        "opencv-mosse/SynA/seed-1": "SynA.txt changed after the job wrote it (checksum)",
        "opencv-mosse/SynB/seed-1": why["opencv-mosse/SynB/seed-1"],
    }
    assert why["opencv-kcf/SynA/seed-0"].startswith("results file damaged (") and "SynA.txt: line 8" in \
        why["opencv-kcf/SynA/seed-0"]
    assert why["opencv-mosse/SynB/seed-1"].startswith("no job record SynB.job.json")
    assert boxes_files(runs) == boxes_files(reference)  # the reruns give the same bytes
    assert (kcf / "stale" / "SynB.txt").read_text() == "".join(lines[:12])  # the old files are kept aside
    assert bench(data, runs, "--seeds", "2") == 0
    assert last_invocation(runs)["ran"] == 0 and last_invocation(runs)["reruns"] == {}


def test_other_settings_are_rerun(data, reference, tmp_path, monkeypatch):
    runs = tmp_path / "runs"
    shutil.copytree(reference, runs)
    version = caftrack.__version__
    monkeypatch.setattr(caftrack, "__version__", "9.9")
    assert bench(data, runs, "--seeds", "2") == 0
    why = last_invocation(runs)["reruns"]
    assert len(why) == 12 and set(why.values()) == {f"settings changed (caftrack: {version} -> 9.9)"}
    assert boxes_files(runs) == boxes_files(reference)


def test_fingerprint_holds_the_full_config_the_weights_and_the_sequence(data, tmp_path, monkeypatch):
    seq = load_otb_sequence(data, "SynA", attributes=None)
    caf = tracker_fingerprint("caf")
    assert caf["config"]["particles"]["num_particles"] == 1000
    assert "seed" not in caf["config"] and "threads" not in caf["config"]
    assert len(caf["weights_sha256"]) == 64
    assert tracker_fingerprint("opencv-kcf") == {"name": "opencv-kcf", "family": "opencv", "opencv": cv2.__version__}
    old = job_fingerprint(caf, sequence_fingerprint(seq), 0)
    # the same registry name with other settings (a release changing an entry)
    monkeypatch.setitem(registry.ENTRIES, "caf", registry.Entry("caf", {"particles.num_particles": 600}, "paper"))
    new = job_fingerprint(tracker_fingerprint("caf"), sequence_fingerprint(seq), 0)
    assert first_difference(old, new) == "tracker.config.particles.num_particles: 1000 -> 600"
    weights = tmp_path / "w.safetensors"
    shutil.copy(caftrack.classifiers.autoencoder.weights.shipped_weights_path(), weights)
    other = tracker_fingerprint(f"caf[autoencoder.weights={weights}]")
    assert other["weights_sha256"] == caf["weights_sha256"]  # same bytes, same fingerprint part
    raw = bytearray(weights.read_bytes())
    raw[-1] ^= 0xFF  # one byte of a tensor
    weights.write_bytes(bytes(raw))
    assert tracker_fingerprint(f"caf[autoencoder.weights={weights}]")["weights_sha256"] != caf["weights_sha256"]
    assert first_difference(old, job_fingerprint(caf, sequence_fingerprint(seq), 1)) == "seed: 0 -> 1"


def test_changed_sequence_content_is_rerun(data, reference, tmp_path):
    root = tmp_path / "otb"
    shutil.copytree(data, root)
    runs = tmp_path / "runs"
    assert bench(root, runs) == 0
    img = root / "SynB" / "img" / "0003.jpg"
    cv2.imwrite(str(img), cv2.imread(str(img)), [cv2.IMWRITE_JPEG_QUALITY, 60])
    gt = root / "SynC" / "groundtruth_rect.txt"
    gt.write_text(gt.read_text().replace("31,", "32,", 1))
    assert bench(root, runs) == 0
    why = last_invocation(runs)["reruns"]
    assert sorted(why) == ["opencv-kcf/SynB/seed-0", "opencv-kcf/SynC/seed-0",
                           "opencv-mosse/SynB/seed-0", "opencv-mosse/SynC/seed-0"]
    assert "sequence.images_sha256" in why["opencv-kcf/SynB/seed-0"]
    assert "sequence.ground_truth_sha256" in why["opencv-kcf/SynC/seed-0"]


def test_another_root_is_refused_and_the_manifest_keeps_its_root(data, reference, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(reference, runs)
    before = (runs / "manifest.json").read_text()
    other = tmp_path / "copy"
    shutil.copytree(data, other)
    capsys.readouterr()
    assert bench(other, runs, "--seeds", "2") == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and str(data.resolve()) in err[0] and str(other.resolve()) in err[0]
    assert (runs / "manifest.json").read_text() == before
    assert boxes_files(runs) == boxes_files(reference)


def test_unwritable_run_folders_fail_before_any_job(data, tmp_path, capsys):
    runs = tmp_path / "runs-file"
    runs.write_text("a file")
    assert bench(data, runs) == 2
    assert "cannot be written" in capsys.readouterr().err
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "opencv-mosse").write_text("a file where the tracker's folder goes")
    assert bench(data, runs) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "opencv-mosse" in err[0] and "cannot be written" in err[0]
    assert not (runs / "opencv-kcf").exists() or not list((runs / "opencv-kcf").glob("*.txt"))  # nothing ran


def test_subset_available_names_the_folders_it_skipped(data, tmp_path, capsys):
    root = tmp_path / "otb"
    (root / "BlurCar1").mkdir(parents=True)  # an OTB-100 target name
    shutil.copytree(data / "SynA" / "img", root / "BlurCar1" / "img")
    shutil.copy(data / "SynA" / "groundtruth_rect.txt", root / "BlurCar1")
    shutil.copytree(data / "SynB", root / "SynB")  # a sequence without an OTB name
    (root / "notes").mkdir()  # not a sequence at all
    capsys.readouterr()
    assert main(["bench", "--root", str(root), "--trackers", "opencv-kcf", "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    cap = capsys.readouterr()
    # an OTB-style folder of any name is a sequence too (issue 31): BlurCar1 and SynB run
    assert "2 jobs: 2 ran" in cap.out
    assert "skipped 1 folder(s)" in cap.err and "notes (no img/ folder" in cap.err
    assert (tmp_path / "r" / "opencv-kcf" / "SynB.txt").is_file()
    (root / "SynB" / "groundtruth_rect.txt").unlink()
    shutil.rmtree(root / "BlurCar1")
    assert main(["bench", "--root", str(root), "--trackers", "opencv-kcf", "--out", str(tmp_path / "r2")]) == 2
    err = capsys.readouterr().err
    assert "no sequences to run" in err and "SynB: no groundtruth_rect" in err


def test_report_names_the_tracker_and_file_of_a_damaged_result(data, reference, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(reference, runs)
    (runs / "opencv-mosse" / "SynB.txt").write_text("1,2,3,4\n")
    capsys.readouterr()
    assert main(["report", str(runs), "--out", str(tmp_path / "rep"), "--no-plots"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "tracker opencv-mosse, seed 0" in err[0]
    assert str(runs / "opencv-mosse" / "SynB.txt") in err[0]


def test_killed_bench_resumes_to_the_same_bytes(tmp_path):
    """Kill -9 in the middle of a job; the resumed run's results equal an uninterrupted run's."""
    data = write_dataset(tmp_path / "otb", n_frames=30, names=["SynA", "SynB"])
    args = ["--subset", "SynA,SynB", "--trackers", "opencv-csrt"]
    whole = tmp_path / "whole"
    assert bench(data, whole, subset="SynA,SynB", trackers="opencv-csrt") == 0
    runs = tmp_path / "runs"
    partial = runs / "opencv-csrt" / ".SynB.txt.partial"
    cmd = [sys.executable, "-c", "import sys; from caftrack.cli import main; sys.exit(main())",
           "bench", "--root", str(data), *args, "--out", str(runs),
           "--attributes", str(data / "attributes.tsv"), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            if partial.exists() and len(partial.read_text().splitlines()) >= 3:
                break
            time.sleep(0.005)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert (runs / "opencv-csrt" / "SynA.txt").is_file() and not (runs / "opencv-csrt" / "SynB.txt").exists()
    done = partial.read_text().splitlines()  # the boxes tracked before the kill, flushed
    assert 3 <= len(done) < 30 and done == (whole / "opencv-csrt" / "SynB.txt").read_text().splitlines()[:len(done)]
    assert bench(data, runs, subset="SynA,SynB", trackers="opencv-csrt") == 0
    inv = last_invocation(runs)
    assert inv["ran"] == 1 and inv["skipped"] == 1
    assert boxes_files(runs) == boxes_files(whole)
    assert not list(runs.rglob(".*")) and len(read_boxes(runs / "opencv-csrt" / "SynB.txt")) == 30


def test_truncated_jpeg_fails_its_job_with_a_named_error(data, tmp_path, capsys):
    """Issue 8 case 3 in bench: the job stops at the cut frame instead of tracking gray pixels."""
    root = tmp_path / "otb"
    shutil.copytree(data, root)
    frame = root / "SynB" / "img" / "0010.jpg"
    frame.write_bytes(frame.read_bytes()[:600])
    runs = tmp_path / "runs"
    assert bench(root, runs, trackers="opencv-kcf") == 2
    err = (runs / "opencv-kcf" / "SynB.error.txt").read_text()
    assert "FrameError" in err and "0010.jpg is a truncated JPEG" in err
    assert not (runs / "opencv-kcf" / "SynB.txt").exists()
    partial = (runs / "opencv-kcf" / ".SynB.txt.partial").read_text().splitlines()
    assert len(partial) == 9  # the boxes tracked before the cut frame, kept until the job reruns
    assert len(read_boxes(runs / "opencv-kcf" / "SynA.txt")) == 15
