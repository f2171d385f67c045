"""caftrack.io.track_log (per-frame CSV) and caftrack.io.fusion_plot (Fig. 7 style PNG)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from caftrack.foundation.errors import AnnotationError
from caftrack.foundation.interface import TrackResult
from caftrack.io.fusion_plot import plot_fusion_weights
from caftrack.io.track_log import LogRow, columns, read_track_log, row_from_result, write_track_log


def _rows(n=6):
    out = [LogRow(frame=1, x=69.0, y=50.0, w=107.0, h=87.0, seconds=0.5)]
    for i in range(2, n + 1):
        g = 0.3 + 0.05 * i
        out.append(LogRow(frame=i, x=69.0 + i, y=50.25, w=107.0, h=87.0, confidence=0.9,
                          weights={"gray": g, "gradient": 1 - g}, updated=i % 2 == 0, seconds=0.01 * i))
    return out


def test_header_and_zero_based_columns(tmp_path):
    p = write_track_log(tmp_path / "sub" / "log.csv", _rows(3))
    lines = p.read_text().splitlines()
    assert lines[0] == "frame,x0,y0,w,h,confidence,updated,seconds,weight_gray,weight_gradient"
    assert tuple(lines[0].split(",")) == columns(("gray", "gradient"))
    # frame 1: the box as given (0-based, not shifted), no confidence / weights yet
    assert lines[1].split(",") == ["1", "69", "50", "107", "87", "nan", "0", "0.5", "nan", "nan"]
    assert lines[2].split(",")[6] == "1" and lines[3].split(",")[6] == "0"
    # the weight columns are the given classifiers', in their order (a tracker without a fusion: none)
    p2 = write_track_log(tmp_path / "n.csv", _rows(3), names=("dcf", "gray"))
    assert p2.read_text().splitlines()[0].endswith("seconds,weight_dcf,weight_gray")
    assert write_track_log(tmp_path / "o.csv", _rows(3), names=()).read_text().splitlines()[2].count(",") == 7


def test_roundtrip(tmp_path):
    rows = _rows()
    back = read_track_log(write_track_log(tmp_path / "log.csv", rows))
    assert len(back) == len(rows)
    for a, b in zip(rows, back):
        assert a.frame == b.frame and a.updated == b.updated
        for k in ("x", "y", "w", "h", "confidence", "weight_gray", "weight_gradient", "seconds"):
            va, vb = getattr(a, k), getattr(b, k)
            assert (math.isnan(va) and math.isnan(vb)) or va == pytest.approx(vb, rel=1e-9)
    assert back[2].box == (72.0, 50.25, 107.0, 87.0)


def test_dict_rows_and_x_y_alias(tmp_path):
    p = write_track_log(tmp_path / "d.csv",
                        [{"frame": 1, "box": (1, 2, 3, 4)}, {"frame": 2, "x0": 5, "y0": 6, "w": 7, "h": 8}])
    back = read_track_log(p)
    assert [r.box for r in back] == [(1, 2, 3, 4), (5, 6, 7, 8)]
    alias = tmp_path / "alias.csv"
    alias.write_text("frame,x,y,w,h,confidence,weight_gray,weight_gradient,updated,seconds\n3,1,2,3,4,0.5,0.6,0.4,true,0.1\n")
    r = read_track_log(alias)[0]
    assert r.frame == 3 and r.box == (1, 2, 3, 4) and r.updated is True and r.weight_gray == 0.6


def test_row_from_result_reads_info():
    res = TrackResult(box=(1.0, 2.0, 3.0, 4.0), confidence=0.7,
                      info={"weight_gray": 0.25, "weight_gradient": 0.75, "updated": True})
    r = row_from_result(5, res, 0.02)
    assert (r.frame, r.box, r.confidence, r.weight_gray, r.weight_gradient, r.updated, r.seconds) == (
        5, (1.0, 2.0, 3.0, 4.0), 0.7, 0.25, 0.75, True, 0.02)
    first = row_from_result(1, TrackResult(box=(1, 2, 3, 4)), 0.1)
    assert math.isnan(first.weight_gray) and first.updated is False


def test_atomic_write_leaves_no_temp_and_replaces(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("old")
    write_track_log(p, _rows(2))
    assert p.read_text().startswith("frame,")
    assert sorted(os.listdir(tmp_path)) == ["log.csv"]


def test_malformed_logs(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("frame,x0,y0,w,h\n1,2,3,4,5\n")
    with pytest.raises(AnnotationError, match="bad.csv line 1: missing column"):
        read_track_log(p)
    p.write_text(",".join(columns(("gray",))) + "\n1,2,3,4,5,nan,0,0.1,nan\n2,2,x,4,5,nan,0,0.1,nan\n")
    with pytest.raises(AnnotationError, match="bad.csv line 3"):
        read_track_log(p)
    with pytest.raises(AnnotationError, match="cannot be read"):
        read_track_log(tmp_path / "missing.csv")


def _png_ok(path):
    import matplotlib.image as mpimg

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    img = mpimg.imread(str(path))
    return img


def test_fusion_plot_from_rows_has_black_and_blue_lines(tmp_path):
    out = plot_fusion_weights(_rows(40), tmp_path / "w.png", title="Car4")
    img = _png_ok(out)
    rgb = img[..., :3]
    blue = (rgb[..., 2] > 0.8) & (rgb[..., 0] < 0.2) & (rgb[..., 1] < 0.2)
    black = rgb.max(axis=-1) < 0.15
    assert blue.sum() > 100 and black.sum() > 100
    assert sorted(os.listdir(tmp_path)) == ["w.png"]


def test_fusion_plot_other_inputs(tmp_path):
    wg = np.linspace(0.2, 0.8, 30)
    _png_ok(plot_fusion_weights((wg, 1 - wg), tmp_path / "a.png"))
    data = {"frame": np.arange(1, 31), "weight_gray": wg, "weight_gradient": 1 - wg}
    _png_ok(plot_fusion_weights(data, tmp_path / "b.png"))
    log = write_track_log(tmp_path / "log.csv", _rows(10))
    _png_ok(plot_fusion_weights(log, tmp_path / "c.png"))
    with pytest.raises(ValueError, match="length"):
        plot_fusion_weights((np.arange(3), wg, wg), tmp_path / "d.png")


def test_caf_plus_weights_round_trip_and_old_logs_still_read(tmp_path):
    from caftrack.foundation.interface import TrackResult

    res = TrackResult((1.0, 2.0, 3.0, 4.0), 0.7, {"weight_gray": 0.1, "weight_gradient": 0.2, "weight_dcf": 0.6,
                                                   "weight_color": 0.1, "updated": True})
    p = write_track_log(tmp_path / "plus.csv", [row_from_result(2, res, 0.01)])
    (row,) = read_track_log(p)
    assert (row.weight_gray, row.weight_gradient, row.weight_dcf, row.weight_color) == (0.1, 0.2, 0.6, 0.1)
    old = tmp_path / "old.csv"  # the ten columns of logs written before caf-plus
    old.write_text("frame,x0,y0,w,h,confidence,weight_gray,weight_gradient,updated,seconds\n"
                   "2,1,2,3,4,0.7,0.4,0.6,1,0.01\n")
    (row,) = read_track_log(old)
    assert row.weight_gradient == 0.6 and math.isnan(row.weight_dcf) and math.isnan(row.weight_color)
    assert row.updated is True and row.seconds == 0.01 and row.confidence == 0.7
    old01 = tmp_path / "old01.csv"  # caftrack 0.1's twelve columns
    old01.write_text("frame,x0,y0,w,h,confidence,weight_gray,weight_gradient,updated,seconds,weight_dcf,weight_color\n"
                     "2,1,2,3,4,0.7,0.1,0.2,0,0.01,0.6,0.1\n")
    (row,) = read_track_log(old01)
    assert dict(row.weights) == {"gray": 0.1, "gradient": 0.2, "dcf": 0.6, "color": 0.1} and row.updated is False


def test_fusion_plot_draws_the_weights_a_tracker_has(tmp_path):
    from caftrack.io.fusion_plot import _weights_from, plot_fusion_weights

    caf = [LogRow(i, 0, 0, 1, 1, weights={"gray": 0.4, "gradient": 0.6}) for i in range(1, 4)]
    plus = [LogRow(i, 0, 0, 1, 1, weights={"gray": 0.1, "gradient": 0.2, "dcf": 0.6, "color": 0.1})
            for i in range(1, 4)]
    assert list(_weights_from(caf)[1]) == ["gray", "gradient"]
    assert list(_weights_from(plus)[1]) == ["gray", "gradient", "dcf", "color"]
    # a classifier the styles do not know gets a palette colour and its name as the label
    other = [LogRow(i, 0, 0, 1, 1, weights={"gray": 0.5, "center": 0.5}) for i in range(1, 4)]
    assert list(_weights_from(other)[1]) == ["gray", "center"]
    _png_ok(plot_fusion_weights(other, tmp_path / "other.png"))
    _png_ok(plot_fusion_weights(plus, tmp_path / "plus.png"))


def test_a_tracker_that_answers_present_gets_a_present_column(tmp_path):
    """caf-plus (recovery.absent_below) answers whether the target is in the frame: `track --log`
    writes a present column (1 / 0, the answer confidence >= the threshold; frame 1 is 1), read back as
    LogRow.present; the paper's caf does not answer and its log has no such column."""
    from pathlib import Path

    from caftrack.cli import main
    from caftrack.io.track_log import read_track_log

    clip = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
    log = tmp_path / "plus.csv"
    # float32 pinned: the same confidences whether or not the CPU has bfloat16 units
    tracker = "caf-plus[autoencoder.precision=float32,autoencoder.tune_precision=float32,recovery.absent_below=0.75]"
    assert main(["track", str(clip), "--tracker", tracker, "--frames", "12", "--log", str(log)]) == 0
    assert log.read_text().splitlines()[0].endswith(",weight_siamese,present")
    rows = read_track_log(log)
    assert rows[0].present is True
    assert all(r.present == (r.confidence >= 0.75) for r in rows[1:])
    assert {r.present for r in rows[1:]} == {True, False}  # 0.75 splits these frames (0.66-0.84)
    plain = tmp_path / "caf.csv"
    assert main(["track", str(clip), "--tracker", "caf-plus-0.9", "--frames", "3", "--log", str(plain)]) == 0
    assert "present" not in plain.read_text().splitlines()[0]
    assert all(r.present is None for r in read_track_log(plain))
