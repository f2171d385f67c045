"""Names become paths in one place (issue 16 case 2), and the run folder records what it ran with
(case 11): ``bench`` never writes outside ``--out`` whatever ``--subset`` or a variant holds; a
variant holding a path gets one folder, which ``report`` and ``export`` find; a damaged
``manifest.json`` is refused, not replaced (case 7); a tracker or sequence named twice runs once
(case 9); ``report --fusion-seqs`` names a sequence the run does not have (case 8); every
invocation records the versions of caftrack, torch, OpenCV and NumPy, and the report says them
and warns when the invocations differ."""

from __future__ import annotations

import json
import os
import shutil
from importlib.metadata import version
from pathlib import Path

import cv2
import pytest

import caftrack
from caftrack.bench.datasets import Sequence, load_otb_sequence
from caftrack.bench.layout import MAX_NAME, job_dir, run_trackers, tracker_folder, unsafe_name
from caftrack.bench.runner import run_benchmark
from caftrack.classifiers.autoencoder.weights import shipped_weights_path
from caftrack.cli import main
from caftrack.foundation.errors import DatasetError

from synthetic import write_dataset

CAF = "caf[particles.num_particles=40]"


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def one_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("caftrack: error: "), lines
    return lines[0]


@pytest.fixture
def world(tmp_path):
    """``tmp/data`` (three synthetic OTB sequences of 6 frames), ``tmp/work/w/a.safetensors``, and
    the working folder ``tmp/work``."""
    write_dataset(tmp_path / "data", n_frames=6)
    (tmp_path / "work" / "w").mkdir(parents=True)
    shutil.copyfile(shipped_weights_path(), tmp_path / "work" / "w" / "a.safetensors")
    return tmp_path


def bench(data: Path, out: Path, subset: str, trackers: str) -> int:
    return main(["bench", "--root", str(data), "--subset", subset, "--trackers", trackers, "--out", str(out),
                 "--attributes", str(data / "attributes.tsv"), "--no-progress"])


# ----------------------------------------------------------------------------- the folder rule


@pytest.mark.parametrize("name", [
    "caf[weights=/path/w.safetensors]", "caf[weights=../../w.safetensors]", "caf[weights=..\\w.safetensors]",
    ".hidden", "..", "caf[weights=a\x00b]", "caf[x=\n]", "caf[weights=" + "x" * 300 + "]",
])
def test_every_unsafe_name_maps_to_one_safe_folder(name):
    folder = tracker_folder(name)
    assert unsafe_name(name) is not None and unsafe_name(folder) is None
    assert "/" not in folder and "\\" not in folder and ".." not in folder and not folder.startswith(".")
    assert len(folder.encode()) <= MAX_NAME and tracker_folder(folder) == folder  # a folder name maps to itself
    assert (Path("/runs") / folder).parent == Path("/runs")


def test_safe_names_keep_their_folder_and_unsafe_ones_do_not_collide():
    for name in ("caf", "caf-plus[velocity=0.0]", "caf-plus[motion.velocity=0.0,scale.count=33]",
                 "caf[transition_std=(4.0,4.0,0.01,0.0,0.005,0.0)]"):
        assert tracker_folder(name) == name  # existing run folders resume where they are
    a, b = "caf[weights=/a/w.safetensors]", "caf[weights=_a_w.safetensors]"
    assert tracker_folder(a) != tracker_folder(b) == b
    assert tracker_folder("caf[weights=/x/a]") != tracker_folder("caf[weights=/x_a]")


# ----------------------------------------------------------------------------- bench never writes outside --out


@pytest.mark.parametrize("entry", ["{data}/SynA", "../../x/SynA", "..", "SynA,{data}/SynB"])
def test_a_subset_entry_that_is_a_path_is_refused_and_nothing_is_written(world, capfd, monkeypatch, entry):
    monkeypatch.chdir(world / "work")
    before = files_under(world)
    code = bench(world / "data", world / "work" / "runs", entry.format(data=world / "data"), "opencv-kcf")
    line = one_error(capfd.readouterr().err)
    assert code == 2 and "is a path, not a sequence name" in line
    if entry.endswith("/SynA"):
        assert "--subset SynA" in line  # says what to type instead
    assert files_under(world) == before  # nothing in the data root, above the working folder, or in --out


def test_the_library_refuses_a_sequence_named_by_a_path_before_writing(world):
    seq = load_otb_sequence(world / "data", "SynA", attributes=None)
    bad = Sequence("../../SynA", seq.frames, seq.ground_truth)
    before = files_under(world)
    with pytest.raises(DatasetError, match="cannot name files in the run folder: it holds a path separator"):
        run_benchmark([bad], ["opencv-kcf"], world / "work" / "runs", progress=False)
    assert files_under(world) - before <= {"work/runs"}  # at most the (empty) run folder


def test_a_variant_holding_a_path_gets_one_folder_that_report_and_export_list(world, capfd, monkeypatch):
    work = world / "work"
    monkeypatch.chdir(work)
    absolute = f"caf[autoencoder.weights={work}/w/a.safetensors,particles.num_particles=40]"
    relative = "caf[autoencoder.weights=../work/w/a.safetensors,particles.num_particles=40]"
    before = files_under(world)
    assert bench(world / "data", work / "runs", "SynA", f"opencv-kcf,{absolute},{relative}") == 0
    new = files_under(world) - before
    assert all(p.startswith("work/runs") for p in new)  # nothing outside --out
    runs = work / "runs"
    manifest = json.loads((runs / "manifest.json").read_text())
    assert set(manifest["folders"]) == {"opencv-kcf", absolute, relative}
    for name, folder in manifest["folders"].items():
        assert (runs / folder / "SynA.txt").is_file() and (runs / folder).parent == runs
        assert folder == tracker_folder(name) and job_dir(runs, name) == runs / folder
    assert sorted(p.name for p in runs.iterdir()) == sorted(list(manifest["folders"].values()) + ["manifest.json"])
    assert run_trackers(runs) == ["opencv-kcf", absolute, relative]

    capfd.readouterr()
    assert main(["report", str(runs), "--out", str(work / "rep"), "--no-plots", "--fusion-seqs", "SynA"]) == 0
    md = (work / "rep" / "report.md").read_text()
    assert f"| opencv-kcf | {absolute} | {relative} |" in md  # every tracker is a column, under its name
    assert len(list((work / "rep" / "fusion").glob("*_SynA.png"))) == 2  # one fusion plot per CAF variant
    assert main(["export", str(runs), "--format", "pysot", "--out", str(work / "p")]) == 0
    exported = sorted(p.relative_to(work / "p").as_posix() for p in (work / "p").rglob("*.txt"))
    assert exported == sorted(f"{f}/SynA.txt" for f in manifest["folders"].values())
    assert "3 trackers" in capfd.readouterr().out.splitlines()[-1]


# ----------------------------------------------------------------------------- case 7: a damaged manifest


@pytest.mark.parametrize("damage", ['{"trackers": [', "[1, 2]", ""])
def test_bench_refuses_a_damaged_manifest_and_replaces_nothing(world, capfd, damage):
    runs = world / "runs"
    assert bench(world / "data", runs, "SynA", "opencv-kcf") == 0
    (runs / "manifest.json").write_text(damage)
    before = {p: p.read_bytes() for p in runs.rglob("*") if p.is_file()}
    capfd.readouterr()
    assert bench(world / "data", runs, "SynA,SynB", "opencv-kcf,opencv-mosse") == 2
    line = one_error(capfd.readouterr().err)
    assert str(runs / "manifest.json") in line
    assert {p: p.read_bytes() for p in runs.rglob("*") if p.is_file()} == before  # nothing ran, nothing replaced


# ----------------------------------------------------------------------------- case 9: named twice, run once


def test_a_tracker_or_sequence_named_twice_runs_once_with_a_note(world, capfd):
    runs = world / "runs"
    trackers = ("opencv-kcf,opencv-kcf ,caf-plus[motion.velocity=0,particles.num_particles=40],"
                "caf-plus[particles.num_particles=40,motion.velocity=0.0]")
    assert bench(world / "data", runs, "SynA, SynA,SynB", trackers) == 0
    err = capfd.readouterr().err
    notes = [ln for ln in err.splitlines() if ln.startswith("note:")]
    assert len(notes) == 3
    assert any("--trackers" in n and "opencv-kcf" in n and "runs once" in n for n in notes)
    assert any("caf-plus[particles.num_particles=40,motion.velocity=0.0]" in n and "the same as" in n for n in notes)
    assert any("--subset" in n and "SynA" in n for n in notes)
    inv = json.loads((runs / "manifest.json").read_text())["invocations"][-1]
    assert inv["jobs"] == inv["ran"] == 4  # 2 trackers x 2 sequences


# ----------------------------------------------------------------------------- case 8: --fusion-seqs


def test_fusion_seqs_names_a_sequence_the_run_does_not_have(world, capfd):
    runs = world / "runs"
    assert bench(world / "data", runs, "SynA,SynB", CAF) == 0
    capfd.readouterr()
    assert main(["report", str(runs), "--out", str(world / "rep"), "--no-plots", "--fusion-seqs", "CarDark,SynB"]) == 0
    err = capfd.readouterr().err
    assert "CarDark is not a sequence of this run (CAF per-frame logs in the run: SynA, SynB)" in err
    md = (world / "rep" / "report.md").read_text()
    assert "CarDark is not a sequence of this run" in md and "no CAF per-frame logs" not in md
    assert "![fusion caf[particles.num_particles=40] SynB]" in md  # the sequence that is there is still drawn
    assert "CarDark is not a sequence of this run" in (world / "rep" / "index.html").read_text()


# ----------------------------------------------------------------------------- case 11: versions


def installed() -> dict[str, str]:
    return {"caftrack": caftrack.__version__, "torch": version("torch"), "opencv": cv2.__version__,
            "numpy": version("numpy")}  # caftrack: the code that runs, not an editable install's metadata


def test_the_recorded_caftrack_version_is_the_running_codes(monkeypatch):
    """An editable install keeps the version it was installed with in its metadata; the manifest
    records the version of the code that runs (the one in the jobs' fingerprints)."""
    from caftrack.bench.layout import versions

    monkeypatch.setattr(caftrack, "__version__", "9.9")
    assert versions()["caftrack"] == "9.9"


def test_each_invocation_records_its_versions_and_the_report_says_them(world, capfd):
    runs = world / "runs"
    assert bench(world / "data", runs, "SynA", "opencv-kcf") == 0
    assert bench(world / "data", runs, "SynA,SynB", "opencv-kcf") == 0
    manifest = json.loads((runs / "manifest.json").read_text())
    assert len(manifest["invocations"]) == 2
    for inv in manifest["invocations"]:
        assert {k: inv["versions"][k] for k in installed()} == installed()
    want = (f"Ran with caftrack {caftrack.__version__}, torch {version('torch')}, OpenCV {cv2.__version__}, "
            f"NumPy {version('numpy')}.")
    capfd.readouterr()
    assert main(["report", str(runs), "--out", str(world / "rep"), "--no-plots"]) == 0
    assert "warning" not in capfd.readouterr().err
    assert want in (world / "rep" / "report.md").read_text()
    assert want in (world / "rep" / "index.html").read_text()

    manifest["invocations"][0]["versions"]["torch"] = "2.12.0"  # a run resumed after an upgrade
    (runs / "manifest.json").write_text(json.dumps(manifest))
    assert main(["report", str(runs), "--out", str(world / "rep2"), "--no-plots"]) == 0
    err = capfd.readouterr().err
    assert "warning: the run's invocations ran with 2 different sets of versions" in err and "torch 2.12.0" in err
    md = (world / "rep2" / "report.md").read_text()
    assert "torch 2.12.0" in md and f"torch {version('torch')}" in md and "different sets of versions" in md
    assert "different sets of versions" in (world / "rep2" / "index.html").read_text()
    assert os.path.getsize(world / "rep2" / "report.md") > 0


def test_subset_entries_are_made_canonical_or_refused():
    from caftrack.io.otb import canonical_target, otb_names

    assert canonical_target(" Crossing/ ") == "Crossing"  # shell completion's trailing slash
    assert canonical_target("Jogging.1") == "Jogging-1"  # got10k's spelling of the OTB target
    assert canonical_target("Mine.1") == "Mine.1"  # not an OTB target: as given
    assert otb_names("Jogging.1,Jogging-1, Crossing,Crossing/") == ["Jogging-1", "Crossing"]
    for bad in ("/data/otb/Crossing", "../Crossing", "a\\b", ".", "..", "/"):
        with pytest.raises(DatasetError, match="is a path, not a sequence name"):
            canonical_target(bad)
