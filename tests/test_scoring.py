"""caftrack.bench.scoring: OTB toolkit v1.0 OPE rules, on hand-computed cases."""

import json
from pathlib import Path

import numpy as np
import pytest

from caftrack.bench.datasets import Sequence
from caftrack.bench.scoring import (
    PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
    Metric,
    score_results_dir,
    score_sequence,
    score_tracker_boxes,
)
from caftrack.cli import main
from caftrack.foundation.errors import AnnotationError, CaftrackError, DatasetError
from caftrack.io.results import read_boxes, write_boxes

BOX = (0.0, 0.0, 10.0, 10.0)


def test_thresholds_are_matlab_colon_values():
    assert len(SUCCESS_THRESHOLDS) == 21 and SUCCESS_THRESHOLDS[0] == 0.0 and SUCCESS_THRESHOLDS[20] == 1.0
    # MATLAB's 0:0.05:1 is built from both ends: 12 -> 1 - 8*0.05 == 0.6 exactly, and
    # 13 -> 1 - 7*0.05 = 0.6499999999999999 (np.arange(21)*0.05 gives 0.6000000000000001, 0.65)
    assert SUCCESS_THRESHOLDS[12] == 0.6 and SUCCESS_THRESHOLDS[13] == 1 - 7 * 0.05 < 0.65
    assert SUCCESS_THRESHOLDS[3] == 3 * 0.05 and SUCCESS_THRESHOLDS[10] == 0.5
    np.testing.assert_allclose(SUCCESS_THRESHOLDS, np.arange(21) / 20, atol=1e-15)
    np.testing.assert_array_equal(PRECISION_THRESHOLDS, np.arange(51))


def test_inclusive_pixel_iou_and_centre_error():
    gt = np.array([BOX, BOX, BOX])
    # frame 2: shifted 5 px right: inter 5*10 = 50, union 100+100-50 = 150 -> 1/3, centre error 5
    # frame 3: shifted (5, 5): inter 25, union 175 -> 1/7, error sqrt(50)
    res = np.array([BOX, (5, 0, 10, 10), (5, 5, 10, 10)], float)
    s = score_sequence("S", res, gt)
    np.testing.assert_allclose(s.ious, [1, 1 / 3, 1 / 7])
    np.testing.assert_allclose(s.errors, [0, 5, np.sqrt(50)])
    # success: t=0.1 -> 3/3, t=0.15 -> 2/3 (1/7 = 0.143), t=0.35 -> 1/3
    assert s.success[2] == 1 and s.success[3] == pytest.approx(2 / 3) and s.success[7] == pytest.approx(1 / 3)
    # centre of a w=11 box is x + 5 (x + (w-1)/2): (0,0,11,11) vs (0,0,10,10) -> 0.5 px in x and y
    s2 = score_sequence("S", [BOX, (0, 0, 11, 11)], [BOX, BOX])
    assert s2.errors[1] == pytest.approx(np.sqrt(0.5))
    assert s2.ious[1] == pytest.approx(100 / 121)


def test_success_is_strictly_greater_precision_is_at_most():
    gt = np.array([BOX, BOX, (0, 0, 20, 10), BOX])
    # frame 2: (0,0,20,10) vs 10x10 -> inter 100, union 200 -> IoU exactly 0.5, error 5
    # frame 3: 13x10 inside a 20x10 gt -> 130/200 = 0.65 exactly
    # frame 4: 20 px to the right -> IoU 0, error exactly 20
    res = np.array([BOX, (0, 0, 20, 10), (0, 0, 13, 10), (20, 0, 10, 10)], float)
    s = score_sequence("S", res, gt)
    np.testing.assert_allclose(s.ious, [1, 0.5, 0.65, 0])
    np.testing.assert_allclose(s.errors, [0, 5, 3.5, 20])
    assert s.success[9] == 0.75  # t=0.45: frames 1-3
    assert s.success[10] == 0.5  # t=0.5: IoU 0.5 is NOT a success
    assert s.success[13] == 0.5  # t=0:0.05:1 (13) = 0.6499999999999999 < 0.65: still a success
    assert s.success[14] == 0.25
    assert s.success[20] == 0.0  # t=1: IoU 1 > 1 is false
    assert s.success[0] == 0.75  # IoU 0 is not > 0
    assert s.precision[19] == 0.75 and s.precision20 == 1.0  # error exactly 20 IS within 20 px
    assert s.precision[4] == 0.5 and s.precision[5] == 0.75
    assert s.auc == pytest.approx(np.mean(s.success))
    assert s.auc == pytest.approx((10 * 0.75 + 4 * 0.5 + 6 * 0.25) / 21)  # = 11/21


def test_invalid_ground_truth_frames_stay_in_denominator():
    gt = np.array([BOX, (-1, -1, 0, 0), BOX, (4, 4, 10, -3)])  # file rows 0,0,0,0 and h<0
    s = score_sequence("S", [BOX] * 4, gt)
    np.testing.assert_array_equal(s.ious, [1, -1, 1, -1])
    np.testing.assert_array_equal(s.errors, [0, -1, 0, -1])
    assert s.success[0] == 0.5  # 2 of 4
    assert s.auc == pytest.approx(20 * 0.5 / 21)
    # the toolkit counts error -1 <= t, so invalid frames count for precision
    assert s.precision[0] == 1.0


def test_bad_rows_take_previous_box_and_frame_1_is_ground_truth():
    gt = np.array([BOX] * 5)
    res = np.array([(50, 50, 10, 10), (2, 0, 10, 10), [np.nan] * 4, (5, 0, 0, 10), (5, 0, 10, -1)])
    s = score_sequence("S", res, gt)
    # frame 1 -> gt; frames 3-5 carry frame 2's box: inter 8*10 = 80, union 120 -> 2/3, error 2
    np.testing.assert_allclose(s.ious, [1, 2 / 3, 2 / 3, 2 / 3, 2 / 3])
    np.testing.assert_allclose(s.errors, [0, 2, 2, 2, 2])


def test_nan_first_frame_carries_nan_before_frame_1_replacement():
    # toolkit order: carry forward from frame 2 on using the raw frame 1, then set frame 1 to gt
    res = np.array([[np.nan] * 4, [np.nan] * 4, BOX])
    s = score_sequence("S", res, np.array([BOX] * 3))
    assert s.ious[0] == 1 and s.ious[1] == 0 and s.ious[2] == 1
    assert np.isnan(s.errors[1])
    assert s.success[0] == pytest.approx(2 / 3) and s.precision[50] == pytest.approx(2 / 3)


def test_row_count_mismatch_names_sequence():
    with pytest.raises(AnnotationError, match="Tiger1.*354.*349"):
        score_sequence("Tiger1", np.zeros((354, 4)), np.ones((349, 4)))


def _seq(name, gt, attrs):
    gt = np.asarray(gt, float)
    return Sequence(name, tuple(Path(f"{i}.jpg") for i in range(len(gt))), gt, frozenset(attrs))


def test_overall_and_attribute_curves_are_means_of_sequences():
    a = _seq("A", [BOX, BOX], {"IV"})
    b = _seq("B", [BOX, BOX], {"IV", "OCC"})
    ts = score_tracker_boxes("T", {"A": [BOX, BOX], "B": [BOX, (100, 0, 10, 10)]}, [a, b])
    assert ts.sequences["A"].auc == pytest.approx(20 / 21)
    assert ts.sequences["B"].auc == pytest.approx(10 / 21)
    o = ts.overall()
    assert o.n_sequences == 2 and o.auc == pytest.approx(15 / 21) and o.precision20 == 0.75
    np.testing.assert_allclose(o.success, (ts.sequences["A"].success + ts.sequences["B"].success) / 2)
    iv, occ, lr = ts.attribute("IV"), ts.attribute("OCC"), ts.attribute("LR")
    assert iv.n_sequences == 2 and iv.auc == pytest.approx(15 / 21)
    assert occ.n_sequences == 1 and occ.auc == pytest.approx(10 / 21) and occ.precision20 == 0.5
    assert lr.n_sequences == 0 and np.isnan(lr.auc) and np.isnan(lr.precision20)
    counts = ts.attribute_counts()
    assert list(counts) == ["IV", "OPR", "SV", "OCC", "DEF", "MB", "FM", "IPR", "OV", "BC", "LR"]
    assert counts["IV"] == 2 and counts["OCC"] == 1 and counts["LR"] == 0
    with pytest.raises(DatasetError):
        ts.attribute("XX")
    # the metric switch: AUC or precision at 20 px, and nothing else
    assert o.score(Metric.AUC) == o.score("auc") == o.auc
    assert o.score(Metric.PRECISION) == o.score("precision") == o.precision20 == 0.75
    assert ts.sequences["B"].score("auc") == ts.sequences["B"].auc
    with pytest.raises(CaftrackError, match="unknown metric 'p20'; valid: auc, precision"):
        o.score("p20")


def test_score_tracker_boxes_requires_matching_names():
    a = _seq("A", [BOX], ())
    with pytest.raises(DatasetError, match="T.*A"):
        score_tracker_boxes("T", {}, [a])
    with pytest.raises(DatasetError, match="Z"):
        score_tracker_boxes("T", {"A": [BOX], "Z": [BOX]}, [a])


# ------------------------------------------------------------------ results folders + CLI


def _otb_box_lines(n, shift=0):
    return [(k + shift, 2 * k, 20.0, 30.0) for k in range(n)]  # 0-based boxes


@pytest.fixture
def bench(tmp_path):
    """tmp/annotations/{Tiger1,Car4}.txt (full length) + tmp/results/Trk/Tiger1.txt (frames 6-354)."""
    ann = tmp_path / "annotations"
    tiger = np.array(_otb_box_lines(354))
    write_boxes(ann / "Tiger1.txt", tiger)
    write_boxes(ann / "Car4.txt", np.array(_otb_box_lines(659)))
    res = tmp_path / "results" / "Trk"
    write_boxes(res / "Tiger1.txt", tiger[5:])
    return tmp_path


def test_score_results_dir_slices_tiger1_to_ope_frames(bench):
    ts = score_results_dir(bench / "results" / "Trk", bench / "annotations", subset="Tiger1")
    s = ts.sequences["Tiger1"]
    assert ts.tracker == "Trk" and len(s.ious) == 349
    assert s.auc == pytest.approx(20 / 21) and s.precision20 == 1.0
    assert ts.attributes["Tiger1"] == frozenset({"IV", "OPR", "OCC", "DEF", "MB", "FM", "IPR"})
    assert ts.attribute("OCC").n_sequences == 1 and ts.attribute("SV").n_sequences == 0
    # "available": OTB targets with both annotation and results
    ts = score_results_dir(bench / "results" / "Trk", bench / "annotations", "available")
    assert list(ts.sequences) == ["Tiger1"]


def test_score_results_dir_errors(bench):
    with pytest.raises(DatasetError, match="Trk.*Car4"):
        score_results_dir(bench / "results" / "Trk", bench / "annotations", subset="Tiger1,Car4")
    write_boxes(bench / "results" / "Trk" / "Tiger1.txt", np.array(_otb_box_lines(354)))
    with pytest.raises(AnnotationError, match="Trk.*Tiger1.*354.*349"):
        score_results_dir(bench / "results" / "Trk", bench / "annotations", subset="Tiger1")
    with pytest.raises(DatasetError, match="nope"):
        score_results_dir(bench / "results" / "nope", bench / "annotations")


def test_score_results_dir_with_sequences(bench):
    gt = np.array(_otb_box_lines(349))
    seq = _seq("Tiger1", gt, {"LR"})
    write_boxes(bench / "results" / "Trk" / "Tiger1.txt", np.array(_otb_box_lines(349, shift=3)))
    ts = score_results_dir(bench / "results" / "Trk", [seq], attributes=None)
    s = ts.sequences["Tiger1"]
    assert s.errors[0] == 0 and s.errors[1] == pytest.approx(3)
    assert s.precision20 == 1.0 and ts.attribute("LR").n_sequences == 1


def test_cli_score_table_and_json(bench, capsys):
    rc = main(["score", str(bench / "results" / "Trk"), "--subset", "Tiger1"])  # ../../annotations
    out = capsys.readouterr().out
    assert rc == 0
    lines = out.strip().splitlines()
    assert len(lines) == 3 + 11
    assert lines[2].split()[-2:] == ["0.952", "1.000"]  # 20/21
    assert lines[3].startswith("IV") and lines[-1].startswith("LR")
    rc = main(["score", str(bench / "results" / "Trk"), "--annotations", str(bench / "annotations"),
               "--subset", "Tiger1", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["overall"]["n_sequences"] == 1
    assert data["overall"]["auc"] == pytest.approx(20 / 21, abs=1e-6)
    assert data["sequences"]["Tiger1"]["frames"] == 349
    assert data["attributes"]["OCC"]["n_sequences"] == 1 and data["attributes"]["SV"]["auc"] is None


def test_cli_score_bad_input_exits_2_with_one_line(bench, capsys):
    rc = main(["score", str(bench / "no_such_dir")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "no_such_dir" in err
    rc = main(["score", str(bench / "results" / "Trk"), "--subset", "otb2013"])  # Basketball missing
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Basketball" in err
    # the default, as bench's: what is there (issue 29: scoring your own folder failed on Basketball)
    rc = main(["score", str(bench / "results" / "Trk"), "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["overall"]["n_sequences"] == 1
    lonely = bench / "a" / "b" / "Trk"
    lonely.mkdir(parents=True)
    rc = main(["score", str(lonely)])
    err = capsys.readouterr().err
    assert rc == 2 and "--annotations" in err and len(err.strip().splitlines()) == 1


def test_score_and_report_find_the_same_results_files(bench, tmp_path):
    """One results-file lookup (caftrack.bench.formats.find_results_file): a published folder
    whose file names differ in case is scored by ``score`` and by ``report`` alike."""
    from caftrack.bench.report import ColumnKind, build_report

    pub = tmp_path / "published" / "Lower"
    pub.mkdir(parents=True)
    tiger = read_boxes(bench / "results" / "Trk" / "Tiger1.txt")
    write_boxes(pub / "tiger1.txt", tiger + [2.0, 0.0, 0.0, 0.0])
    runs = tmp_path / "runs"
    write_boxes(runs / "Trk" / "Tiger1.txt", tiger)
    scored = score_results_dir(pub, bench / "annotations", subset="Tiger1")
    rep = build_report(runs, published=[tmp_path / "published"], annotations=bench / "annotations")
    assert [(c.name, c.kind) for c in rep.columns] == [("Trk", ColumnKind.RUN), ("Lower", ColumnKind.PUBLISHED)]
    assert rep.columns[1].score.overall().auc == scored.overall().auc < rep.columns[0].score.overall().auc
    assert rep.columns[1].value(Metric.PRECISION, "Overall") == (scored.overall().precision20, 1)
