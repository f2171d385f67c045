"""Each benchmark's measure (caftrack.bench.measures) on tiny hand-made boxes, against values worked
out by hand in the comments, and against the official toolkits' own functions where they are
installed (got10k 0.1.3, vot-toolkit 0.9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from caftrack.bench.measures import got10k as mg
from caftrack.bench.measures import lasot as ml
from caftrack.bench.measures import vot as mv
from caftrack.bench.measures.absence import absence_score
from caftrack.bench.measures.longterm import answer_confidence, determine_thresholds, longterm_score
from caftrack.bench.measures.uav123 import score_uav123_sequence
from caftrack.bench.scoring import score_sequence
from caftrack.foundation.errors import AnnotationError

NAN = math.nan


# ----------------------------------------------------------------------------- UAV123

GT_U = np.array([[0, 0, 10, 10], [NAN] * 4, [0, 0, 10, 10], [0, 0, 10, 10]])
RES_U = np.array([[3, 3, 5, 5], [40, 40, 10, 10], [0, 0, 10, 10], [5, 0, 10, 10]])


def test_uav123_leaves_nan_frames_out_of_count_and_denominator():
    s = score_uav123_sequence("u", RES_U, GT_U)
    # frames 1, 3, 4 scored: IoU 1 (frame 1 := ground truth), 1, and 5x10 / (200 - 50) = 1/3
    np.testing.assert_allclose(s.ious, [1, 1, 1 / 3])
    # success: 1 for t = 0 .. 0.30 (7 thresholds), 2/3 for 0.35 .. 0.95 (13), 0 at 1
    assert s.auc == pytest.approx((7 + 13 * 2 / 3) / 21, abs=1e-12)
    assert s.precision20 == 1.0  # centre errors 0, 0, 5 px
    # OTB's rule keeps the NaN frame in the denominator (IoU -1): a different number
    assert score_sequence("u", RES_U, GT_U).auc == pytest.approx((7 * 3 / 4 + 13 * 2 / 4) / 21, abs=1e-12)


def test_uav123_first_row_nan_is_refused():
    with pytest.raises(AnnotationError, match="first ground-truth row is NaN"):
        score_uav123_sequence("u", RES_U, np.roll(GT_U, -1, axis=0))


def test_uav123_matches_got10k_experiment_uav123():
    uav = pytest.importorskip("got10k.experiments.uav123", reason="got10k not installed")
    exp = object.__new__(uav.ExperimentUAV123)  # its metric code only; no dataset needed
    exp.nbins_iou, exp.nbins_ce = 21, 51
    res = RES_U.copy()
    res[0] = GT_U[0]  # report() sets frame 1 to the annotation
    ious, errs = exp._calc_metrics(res, GT_U)
    succ, prec = exp._calc_curves(ious, errs)
    ours = score_uav123_sequence("u", RES_U, GT_U)
    np.testing.assert_allclose(ours.success, succ, atol=1e-12)
    np.testing.assert_allclose(ours.precision, prec, atol=1e-12)


# ----------------------------------------------------------------------------- LaSOT

GT_L = np.array([[0, 0, 8, 10]] * 5, float)
RES_L = np.array([[9, 9, 8, 10], [30, 30, 8, 10], [0, 0, 8, 10], [3, 0, 8, 10], [30, 30, 8, 10]], float)
ABSENT_L = np.array([False, True, False, False, True])


def test_lasot_absent_frames_are_removed_but_stay_in_the_denominator():
    c = ml.lasot_sequence("l", RES_L, GT_L, ABSENT_L)
    # kept frames 1, 3, 4: IoU 1, 1, 5x10 / (160 - 50) = 0.4545; errors 0, 0, 3 px; normalised 0, 0, 3/8
    # divided by all 5 frames: success 3/5 for t = 0 .. 0.45 (10 thresholds), 2/5 for 0.5 .. 0.95 (10)
    assert c.auc == pytest.approx((10 * 0.6 + 10 * 0.4) / 21, abs=1e-12)
    assert c.precision20 == pytest.approx(0.6, abs=1e-12)
    # normalised: 2/5 below 0.375 (thresholds 0 .. 0.37: 38), 3/5 from 0.38 (13)
    assert c.norm_precision20 == pytest.approx(0.4, abs=1e-12)
    assert c.norm_precision_auc == pytest.approx((38 * 0.4 + 13 * 0.6) / 51, abs=1e-12)


def test_lasot_overall_drops_all_zero_curves_like_plot_draw_save():
    good = ml.lasot_sequence("a", RES_L, GT_L, ABSENT_L)
    zero = ml.LaSOTCurves(np.zeros(21), np.zeros(51), np.zeros(51))
    o = ml.lasot_overall([good, zero])
    assert o.auc == pytest.approx(good.auc) and o.n_sequences == 2


def test_lasot_result_longer_than_ground_truth_is_cut():
    c = ml.lasot_sequence("l", np.vstack([RES_L, RES_L[:1]]), GT_L, ABSENT_L)
    assert c.auc == pytest.approx(10 / 21, abs=1e-12)


# ----------------------------------------------------------------------------- GOT-10k

def _got10k_case():
    gt_a = np.array([[0, 0, 10, 10]] * 4, float)
    res_a = np.array([[0, 0, 10, 10], [50, 50, 5, 5], [5, 0, 10, 10], [0, 0, 10, 6]], float)
    cover_a = np.array([8, 0, 8, 4])
    gt_b = np.array([[2, 2, 4, 4]] * 3, float)
    res_b = np.array([[2, 2, 4, 4], [2, 2, 4, 4], [-2, 2, 4, 4]], float)
    cover_b = np.array([8, 8, 8])
    return (gt_a, res_a, cover_a, (40, 30)), (gt_b, res_b, cover_b, (20, 20))


def test_got10k_ao_and_success_rates_by_hand():
    (ga, ra, ca, ba), (gb, rb, cb, bb) = _got10k_case()
    ia = mg.got10k_sequence_ious("a", ra, ga, mg.visible_frames(ca, np.zeros(4, bool)), ba)
    ib = mg.got10k_sequence_ious("b", rb, gb, mg.visible_frames(cb, np.zeros(3, bool)), bb)
    # a: frame 2 has cover 0 (left out); frame 3: 5x10 / 150 = 1/3; frame 4: 60 / 100 = 0.6
    # b: frame 2: 1; frame 3: clipped to the image, (0, 2, 4, 4) vs (2, 2, 4, 4): 8 / 24 = 1/3
    np.testing.assert_allclose(ia, [1 / 3, 0.6], atol=1e-12)
    np.testing.assert_allclose(ib, [1, 1 / 3], atol=1e-12)
    s = mg.got10k_overall([ia, ib])
    assert s.ao == pytest.approx((1 / 3 + 0.6 + 1 + 1 / 3) / 4, abs=1e-12)
    assert s.sr50 == 0.5 and s.sr75 == 0.25


def test_got10k_matches_the_got10k_toolkit_report(tmp_path):
    got10k = pytest.importorskip("got10k.experiments", reason="got10k not installed")
    import cv2

    root = tmp_path / "GOT-10k"
    names = []
    for k, (gt, res, cover, (w, h)) in enumerate(_got10k_case(), start=1):
        name = f"GOT-10k_Val_{k:06d}"
        names.append(name)
        d = root / "val" / name
        d.mkdir(parents=True)
        for i in range(len(gt)):
            cv2.imwrite(str(d / f"{i + 1:08d}.jpg"), np.zeros((h, w, 3), np.uint8))
        np.savetxt(d / "groundtruth.txt", gt, fmt="%g", delimiter=",")
        np.savetxt(d / "cover.label", cover, fmt="%d")
        np.savetxt(d / "absence.label", (cover == 0).astype(int), fmt="%d")
        np.savetxt(d / "cut_by_image.label", np.zeros(len(gt)), fmt="%d")
        (d / "meta_info.ini").write_text(f"[METAINFO]\nresolution: ({w}, {h})\n")
        rd = tmp_path / "results" / "GOT-10k" / "T" / name
        rd.mkdir(parents=True)
        np.savetxt(rd / f"{name}_001.txt", res, fmt="%g", delimiter=",")
        np.savetxt(rd / f"{name}_time.txt", np.full(len(res), 0.01), fmt="%g")
    (root / "val" / "list.txt").write_text("\n".join(names) + "\n")
    exp = got10k.ExperimentGOT10k(str(root), subset="val", result_dir=str(tmp_path / "results"),
                                  report_dir=str(tmp_path / "reports"))
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        perf = exp.report(["T"])["T"]["overall"]
    from caftrack.bench.datasets import load_dataset

    seqs = load_dataset(root, "got10k")
    ious = [mg.got10k_sequence_ious(s.name, r, s.ground_truth, mg.visible_frames(s.labels["cover"], s.absent),
                                    s.image_size()) for s, (_, r, _, _) in zip(seqs, _got10k_case())]
    ours = mg.got10k_overall(ious)
    assert ours.ao == pytest.approx(perf["ao"], abs=1e-9)
    assert ours.sr50 == pytest.approx(perf["sr"], abs=1e-12)
    assert ours.sr75 == pytest.approx(perf["succ_curve"][75], abs=1e-12)


# ----------------------------------------------------------------------------- VOT

SQUARE = [0, 0, 10, 0, 10, 10, 0, 10]


def test_region_overlap_polygons_and_image_bounds():
    assert mv.region_overlap((0, 0, 10, 10), [5, 0, 10, 5, 5, 10, 0, 5], (100, 100)) == pytest.approx(0.5)
    assert mv.region_overlap((-5, 0, 10, 10), SQUARE, (100, 100)) == pytest.approx(0.5)  # clipped to x >= 0
    assert mv.region_overlap((-5, 0, 10, 10), SQUARE, None) == pytest.approx(50 / 150)
    assert mv.region_overlap(None, [NAN] * 8, (100, 100)) == 1.0  # both empty
    assert mv.region_overlap((0, 0, 5, 5), [NAN] * 8, (100, 100)) == 0.0


def test_region_overlap_matches_vot_raster_on_integer_rectangles():
    pytest.importorskip("vot.region.raster", reason="vot-toolkit not installed")
    from vot.region.raster import calculate_overlaps
    from vot.region.shapes import Rectangle

    pred = [(2, 3, 10, 8), (0, 0, 4, 4), (8, 1, 9, 9)]
    gt = [(5, 4, 10, 10), (1, 1, 4, 4), (3, 3, 6, 6)]
    theirs = calculate_overlaps([Rectangle(*p) for p in pred], [Rectangle(*g) for g in gt], (12, 20))
    ours = [mv.region_overlap(p, [g[0], g[1], g[0] + g[2], g[1], g[0] + g[2], g[1] + g[3], g[0], g[1] + g[3]],
                              (12, 20)) for p, g in zip(pred, gt)]
    np.testing.assert_allclose(ours, theirs, atol=1e-12)


def test_vot_sequence_by_hand():
    st = mv.VOTSettings(grace=2, threshold=0.1, low=1, high=6)
    s = mv.vot_sequence("v", [0.9, 0.5, 0.05, 0.0, 0.8], np.zeros(5, bool), st)
    # frame 1 counts 0 (initialisation); frames 1 and 3-4 at or below 0.1 -> failure at frame 3 (index 2)
    assert s.progress == 2 and s.robustness == pytest.approx(0.4)
    assert s.accuracy == pytest.approx(0.25)  # (0 + 0.5) / 2
    assert s.accuracy_unsupervised == pytest.approx((0.5 + 0.05 + 0 + 0.8) / 4)
    # EAO curve of the run [0, 0.5, 0, 0, 0] (zeroed from the failure): 0.5/1, 0.5/2, 0.5/3, 0.5/4, then 0.5/(5-1)
    np.testing.assert_allclose(s.eao_curve[1:], [0.5, 0.25, 0.5 / 3, 0.125, 0.125])
    o = mv.vot_overall([s], st)
    assert o.eao == pytest.approx((0.5 + 0.25 + 0.5 / 3 + 0.125 + 0.125) / 5)


def test_vot_eao_and_accuracy_match_vot_toolkit_functions():
    pytest.importorskip("vot.analysis.multistart", reason="vot-toolkit not installed")
    from vot.analysis.accuracy import gather_overlaps
    from vot.analysis.multistart import compute_eao_partial
    from vot.region import Special
    from vot.region.shapes import Rectangle
    from vot.tracker import Trajectory

    st = mv.VOTSettings(grace=2, threshold=0.1, low=1, high=9)
    runs = [[0.0, 0.5, 0.05, 0.0, 0.8], [0.0, 0.7, 0.6, 0.9]]
    seqs = [mv.vot_sequence(f"s{i}", o, np.zeros(len(o), bool), st) for i, o in enumerate(runs)]
    for s, o in zip(seqs, runs):
        zeroed = list(o[: s.progress]) + [0.0] * (len(o) - s.progress)
        phi, active = compute_eao_partial([zeroed], [s.progress == len(o)], st.high)
        np.testing.assert_allclose(s.eao_curve, phi, atol=1e-12)
        np.testing.assert_array_equal(s.eao_active, active)
    # unsupervised accuracy: the toolkit's gather_overlaps on rectangles with those overlaps (w = 10 * o)
    gt = [Rectangle(0, 0, 10, 10)] * 4
    traj = [Special(Trajectory.INITIALIZATION), Rectangle(0, 0, 7, 10), Rectangle(0, 0, 6, 10), Rectangle(0, 0, 9, 10)]
    theirs, _ = gather_overlaps(traj, gt, burnin=1, bounds=(20, 20))
    assert seqs[1].accuracy_unsupervised == pytest.approx(float(np.mean(theirs)), abs=1e-12)


# ----------------------------------------------------------------------------- absence, long term

def test_absence_precision_recall_by_hand():
    present = [True, False, False, False, True]
    absent = [False, True, False, False, True]
    s = absence_score([present], [absent])
    # frames 2-5: answered absent at 2, 3, 4; absent at 2 and 5 -> 1 right of 3 answers, 1 found of 2
    assert (s.true_absent, s.answered_absent, s.actually_absent) == (1, 3, 2)
    assert s.precision == pytest.approx(1 / 3) and s.recall == pytest.approx(0.5)
    assert math.isnan(absence_score([[True, True]], [[False, False]]).precision)


def test_longterm_precision_recall_f_by_hand():
    # frame 1 (left out), then overlaps 0.8, 0.6, 0 (target absent, a box reported), 1 (absent, said absent)
    overlaps = [1.0, 0.8, 0.6, 0.0, 1.0]
    conf = answer_confidence([NAN, 0.9, 0.5, 0.7, 0.3], [True, True, True, True, False])
    visible = [True, True, True, False, False]
    s = longterm_score([overlaps], [conf], [visible])
    np.testing.assert_array_equal(s.thresholds, [math.inf, 0.9, 0.7, 0.5, -math.inf])
    # tau 0.9: Pr 0.8, Re 0.4; 0.7: Pr 0.4, Re 0.4; 0.5 and -inf: Pr 1.4/3, Re 0.7 -> F = 0.56 the best
    np.testing.assert_allclose(s.precision_curve, [1, 0.8, 0.4, 1.4 / 3, 1.4 / 3])
    np.testing.assert_allclose(s.recall_curve, [0, 0.4, 0.4, 0.7, 0.7])
    assert s.f == pytest.approx(0.56) and s.precision == pytest.approx(1.4 / 3) and s.recall == pytest.approx(0.7)


def test_determine_thresholds_matches_vot_toolkit():
    pytest.importorskip("vot.analysis.longterm", reason="vot-toolkit not installed")
    from vot.analysis.longterm import determine_thresholds as theirs

    scores = list(np.random.default_rng(1).random(437)) + [NAN] * 5
    np.testing.assert_array_equal(determine_thresholds(scores, 100), theirs(scores, 100))
    np.testing.assert_array_equal(determine_thresholds(scores[:20], 100), theirs(scores[:20], 100))
