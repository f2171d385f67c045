"""The dataset readers (caftrack.bench.datasets: UAV123, LaSOT, GOT-10k, VOT, OTB folders) on tiny
fixtures in each layout, the present / confidence side files, and ``caftrack bench`` end to end
on all five layouts with a cheap tracker."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from caftrack.bench.datasets import available_sequences, detect_dataset, load_dataset
from caftrack.bench.measures.uav123 import score_uav123_sequence
from caftrack.bench.scoring import score_sequence
from caftrack.cli import main
from caftrack.foundation.errors import AnnotationError, DatasetError
from caftrack.io.results import read_boxes, read_confidence, read_present, write_confidence, write_present
from layout_fixtures import (
    BOXES,
    N,
    diamond,
    make_got10k,
    make_lasot,
    make_otb_folder,
    make_uav123,
    make_vot,
)

TRACKER = "opencv-mosse"


# ----------------------------------------------------------------------------- readers

def test_uav123_reader_marks_nan_rows_absent(tmp_path):
    make_uav123(tmp_path)
    (tmp_path / "anno" / "UAV123" / "bird1_2.txt").write_text("1,1,5,5\n")  # a sub-sequence without its folder
    assert detect_dataset(tmp_path) == "uav123"
    names, skipped = available_sequences(tmp_path, "uav123")
    assert names == ["car1"] and "configSeqs" in skipped["bird1_2"]
    (s,) = load_dataset(tmp_path, "uav123")
    assert s.benchmark == "uav123" and len(s) == N
    np.testing.assert_array_equal(np.flatnonzero(s.absent), [3, 4])
    np.testing.assert_array_equal(s.ground_truth[0], BOXES[0])  # 1-based file -> 0-based


def test_lasot_reader_absent_is_occlusion_or_out_of_view(tmp_path):
    make_lasot(tmp_path)
    assert detect_dataset(tmp_path) == "lasot"
    (s,) = load_dataset(tmp_path, "lasot")
    assert s.name == "car-1" and s.benchmark == "lasot"
    np.testing.assert_array_equal(np.flatnonzero(s.absent), [3, 5])
    assert s.labels["full_occlusion"].sum() == 1 and s.labels["out_of_view"].sum() == 1
    assert load_dataset(tmp_path / "car", "lasot")[0].name == "car-1"  # a class folder as the root


def test_lasot_bad_flag_file_is_one_line_error(tmp_path):
    make_lasot(tmp_path)
    (tmp_path / "car" / "car-1" / "out_of_view.txt").write_text("0,1,x\n")
    with pytest.raises(AnnotationError, match=r"out_of_view.txt: 'x' is not a number"):
        load_dataset(tmp_path, "lasot")


def test_got10k_reader_labels_meta_and_zero_based_boxes(tmp_path):
    make_got10k(tmp_path)
    assert detect_dataset(tmp_path) == "got10k"  # the dataset folder holding val/
    (s,) = load_dataset(tmp_path, "got10k")
    np.testing.assert_array_equal(s.ground_truth, BOXES)  # GOT-10k boxes are caftrack's as written
    np.testing.assert_array_equal(np.flatnonzero(s.absent), [4])
    assert s.labels["cover"][4] == 0 and s.image_size() == (64, 48) and s.meta["object_class"] == "car"


def test_got10k_fractional_boxes_are_read_to_the_bit(tmp_path):
    """0-based files are read as written: no shift to OTB's 1-based and back (0.1 would come back
    as 0.09999999999999998)."""
    split = make_got10k(tmp_path)
    gt = split / "GOT-10k_Val_000001" / "groundtruth.txt"
    n = len(gt.read_text().splitlines())
    gt.write_text("".join(f"{0.1 + i},{0.7},{10.3},{12.9}\n" for i in range(n)))
    (s,) = load_dataset(tmp_path, "got10k")
    assert s.ground_truth[0].tolist() == [0.1, 0.7, 10.3, 12.9]
    assert s.ground_truth[:, 0].tolist() == [0.1 + i for i in range(n)]


def test_got10k_test_split_sequence_is_skipped_with_the_reason(tmp_path):
    split = make_got10k(tmp_path, "GOT-10k_Test_000001")
    (split / "GOT-10k_Test_000001" / "groundtruth.txt").write_text("10,12,12,10\n")
    names, skipped = available_sequences(split, "got10k")
    assert names == [] and "first box only" in skipped["GOT-10k_Test_000001"]


def test_vot_reader_polygons_to_boxes_and_empty_frames(tmp_path):
    make_vot(tmp_path)
    assert detect_dataset(tmp_path) == "vot"
    (s,) = load_dataset(tmp_path, "vot")
    np.testing.assert_allclose(s.regions[0], diamond(BOXES[0]))
    np.testing.assert_allclose(s.ground_truth[0], BOXES[0])  # the diamond's bounding box is the box
    assert s.absent[6] and np.isnan(s.ground_truth[6]).all() and s.absent.sum() == 1


def test_vot_mask_ground_truth_is_refused(tmp_path):
    make_vot(tmp_path)
    (tmp_path / "car" / "groundtruth.txt").write_text("m1,2,3,4,5\n")
    with pytest.raises(AnnotationError, match="segmentation mask"):
        load_dataset(tmp_path, "vot")


def test_unknown_layout_says_what_it_looked_for(tmp_path):
    (tmp_path / "x").mkdir()
    with pytest.raises(DatasetError, match="no dataset layout recognised"):
        detect_dataset(tmp_path)


# ----------------------------------------------------------------------------- side files

def test_present_and_confidence_files_round_trip(tmp_path):
    write_present(tmp_path / "A.present.txt", [True, False, True])
    write_confidence(tmp_path / "A.confidence.txt", [math.nan, 0.25, 1.5])
    assert (tmp_path / "A.present.txt").read_text() == "1\n0\n1\n"
    np.testing.assert_array_equal(read_present(tmp_path / "A.present.txt", 3), [True, False, True])
    np.testing.assert_array_equal(read_confidence(tmp_path / "A.confidence.txt"), [math.nan, 0.25, 1.5])
    (tmp_path / "B.present.txt").write_text("1\n2\n")
    with pytest.raises(AnnotationError, match=r"B.present.txt: line 2: a present flag is 0 or 1"):
        read_present(tmp_path / "B.present.txt")
    with pytest.raises(AnnotationError, match="3 present flags for 4 frames"):
        read_present(tmp_path / "A.present.txt", 4)


def test_runner_writes_present_files_for_a_tracker_that_answers(tmp_path, monkeypatch):
    from caftrack import registry
    from caftrack.bench.benchmark_scores import score_tracker
    from caftrack.bench.runner import run_benchmark
    from caftrack.foundation.interface import Tracker, TrackResult

    class Oracle(Tracker):
        """The ground truth's box, absent on frames 5-8."""

        name = "oracle"

        def init(self, frame, box):
            self.i = 0

        def update(self, frame):
            self.i += 1
            return TrackResult(tuple(BOXES[self.i]), confidence=0.5, present=self.i < 4)

    make_uav123(tmp_path / "d")
    seqs = load_dataset(tmp_path / "d", "uav123")
    monkeypatch.setattr(registry, "make_tracker", lambda name, **kw: Oracle())
    summary = run_benchmark(seqs, [TRACKER], tmp_path / "runs", progress=False)  # its folder, the oracle's boxes
    assert not summary.failed, (tmp_path / "runs" / "errors.log").read_text()
    folder = tmp_path / "runs" / TRACKER
    assert (folder / "car1.present.txt").read_text() == "1\n1\n1\n1\n0\n0\n0\n0\n"
    assert read_confidence(folder / "car1.confidence.txt")[1] == 0.5
    scores = score_tracker(tmp_path / "runs", TRACKER, seqs)
    # absent answers at frames 5-8 (indices 4-7); absent truth at indices 3, 4 -> 1 right of 4, 1 of 2 found
    assert scores["absent Pr"] == pytest.approx(0.25) and scores["absent Re"] == pytest.approx(0.5)
    assert scores["AUC"] == pytest.approx(20 / 21)  # IoU 1 on every scored frame: > t for all t but 1


# ----------------------------------------------------------------------------- bench end to end

BUILDERS = {
    "folders": make_otb_folder,
    "uav123": make_uav123,
    "lasot": make_lasot,
    "got10k": make_got10k,
    "vot": make_vot,
}
HEADERS = {"uav123": "AUC", "lasot": "NormP AUC", "got10k": "SR@0.75", "vot": "EAO (anchor 1)"}


@pytest.mark.parametrize("dataset", list(BUILDERS))
def test_bench_runs_each_layout_end_to_end(tmp_path, capsys, dataset):
    root = tmp_path / "data"
    BUILDERS[dataset](root)
    runs = tmp_path / "runs"
    assert main(["bench", "--root", str(root), "--trackers", TRACKER, "--out", str(runs), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "1 jobs: 1 ran" in out
    manifest = json.loads((runs / "manifest.json").read_text())
    assert manifest["dataset"] == dataset  # detected from the layout
    (result,) = [p for p in (runs / TRACKER).glob("*.txt") if not p.name.endswith(".times.txt")]
    assert len(read_boxes(result)) == N
    if dataset in HEADERS:
        assert f"{dataset} measures:" in out and HEADERS[dataset] in out
        assert "LT F" in out  # every fixture marks absent frames
        assert main(["report", str(runs), "--out", str(tmp_path / "rep"), "--no-plots"]) != 0
        assert f"this run is on a {dataset} folder" in capsys.readouterr().err


def test_bench_subset_available_scores_a_uav123_folder_by_uav123s_rule(tmp_path, capsys):
    make_uav123(tmp_path / "d", "car1")
    make_uav123(tmp_path / "d", "car2", nan_rows=(1,))
    runs = tmp_path / "runs"
    assert main(["bench", "--root", str(tmp_path / "d"), "--dataset", "uav123", "--subset", "available",
                 "--trackers", TRACKER, "--out", str(runs), "--no-progress"]) == 0
    out = capsys.readouterr().out
    seqs = load_dataset(tmp_path / "d", "uav123")
    res = {s.name: read_boxes(runs / TRACKER / f"{s.name}.txt") for s in seqs}
    uav = np.mean([score_uav123_sequence(s.name, res[s.name], s.ground_truth).auc for s in seqs])
    otb = np.mean([score_sequence(s.name, res[s.name], s.ground_truth).auc for s in seqs])
    assert uav != pytest.approx(otb)  # the NaN frames make the two rules differ
    row = next(line for line in out.splitlines() if line.startswith(TRACKER))
    header = next(line for line in out.splitlines() if line.startswith("tracker"))
    auc = float(row.split()[header.split().index("AUC")])
    assert auc == pytest.approx(uav, abs=5e-4)


def test_bench_subset_names_an_unknown_sequence(tmp_path, capsys):
    make_lasot(tmp_path / "d")
    assert main(["bench", "--root", str(tmp_path / "d"), "--subset", "car-9", "--trackers", TRACKER,
                 "--out", str(tmp_path / "runs"), "--no-progress"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("caftrack: error")]
    assert len(err) == 1 and "car-9" in err[0], err


def test_bench_on_the_shared_vehicle_sequences(shared_dir, tmp_path, capsys):
    root = shared_dir / "data" / "vehicles" / "sequences"
    if not root.is_dir():
        pytest.skip(f"{root} not found")
    runs = tmp_path / "runs"
    assert main(["bench", "--root", str(root), "--subset", "available", "--trackers", TRACKER,
                 "--out", str(runs), "--no-progress"]) == 0
    manifest = json.loads((runs / "manifest.json").read_text())
    assert manifest["dataset"] == "folders" and "UAVDT-S0601" in manifest["sequences"]
    assert len(read_boxes(runs / TRACKER / "UAVDT-S0601.txt")) == manifest["sequences"]["UAVDT-S0601"]["frames"]
