"""``caftrack track`` end to end: outputs, conventions, and every bad input -> exit 2 + one line.

Most tests use a stand-in tracker (patched in for ``caftrack.cli.track.make_tracker``) so that
they check the CLI and the I/O, not CAF; the tests at the end run the actual CAFTracker with few
frames and particles.
"""

from __future__ import annotations

import runpy
import shutil
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.cli import main
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.interface import Tracker, TrackResult
from caftrack.io.frames import read_ground_truth
from caftrack.io.results import read_boxes
from caftrack.io.track_log import read_track_log

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
GT_LINES = (CLIP / "groundtruth_rect.txt").read_text().splitlines()  # OTB 1-based "x,y,w,h"


class StubTracker(Tracker):
    """Moves the box 1 px right per frame; reports fixed fusion weights."""

    name = "stub"
    made: list = []
    classifier_names = ("gray", "gradient")

    def __init__(self, name="caf", **overrides):
        self.tracker_name = name
        self.overrides = overrides
        StubTracker.made.append(self)

    def init(self, frame, box):
        self.box = tuple(float(v) for v in box)

    def update(self, frame):
        x, y, w, h = self.box
        self.box = (x + 1.0, y, w, h)
        return TrackResult(self.box, 0.9, {"weight_gray": 0.25, "weight_gradient": 0.75, "updated": False})


@pytest.fixture
def stub(monkeypatch):
    import caftrack.cli.track as track_mod

    StubTracker.made = []
    monkeypatch.setattr(track_mod, "make_tracker", StubTracker)
    return StubTracker


def run(args, capfd):
    code = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return code, out, err


def one_line_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one stderr line, got {lines!r}"
    assert lines[0].startswith("caftrack: error: ")
    return lines[0]


def copy_clip(tmp_path: Path, n: int, with_gt: bool = True) -> Path:
    seq = tmp_path / "seq"
    (seq / "img").mkdir(parents=True)
    for i in range(1, n + 1):
        shutil.copy(CLIP / "img" / f"{i:04d}.jpg", seq / "img" / f"{i:04d}.jpg")
    if with_gt:
        lines = (CLIP / "groundtruth_rect.txt").read_text().splitlines()[:n]
        (seq / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
    return seq


def stub_line(i: int) -> str:
    """The stand-in's results line for frame i + 1: ground-truth line 1 moved i px right."""
    x, y, w, h = GT_LINES[0].split(",")
    return ",".join([str(int(x) + i), y, w, h])


def stub_mean_iou(n: int) -> float:
    """The mean IoU the stand-in scores on the clip's first n frames."""
    gt = read_ground_truth(CLIP / "groundtruth_rect.txt")[:n]
    boxes = np.repeat(gt[:1], n, axis=0)
    boxes[:, 0] += np.arange(n)
    return float(iou_many(boxes, gt).mean())


def video_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


# --- good runs (stand-in tracker) ------------------------------------------------------------

def test_outputs_are_written_with_the_right_conventions(stub, tmp_path, capfd):
    out, log, vid = tmp_path / "boxes.txt", tmp_path / "frames.csv", tmp_path / "v.mp4"
    code, so, err = run(["track", CLIP / "img", "--box", "10,20,30,40", "--out", out, "--log", log, "--video", vid,
                         "--frames", 5, "--seed", 3, "--tracker", "caf", "--fusion", "gray", "--particles", 200], capfd)
    assert code == 0, err
    boxes_txt = out.read_text().splitlines()
    assert len(boxes_txt) == 5
    assert boxes_txt[0] == "11,21,30,40"  # 0-based --box + 1 in x, y: OTB 1-based
    assert boxes_txt[4] == "15,21,30,40"
    np.testing.assert_allclose(read_boxes(out)[0], [10, 20, 30, 40])
    rows = read_track_log(log)
    assert [r.frame for r in rows] == [1, 2, 3, 4, 5]
    assert rows[0].box == (10, 20, 30, 40) and rows[1].box == (11, 20, 30, 40)  # log is 0-based
    assert np.isnan(rows[0].weight_gray) and rows[1].weight_gray == 0.25 and rows[1].weight_gradient == 0.75
    assert video_frames(vid) == 5
    assert stub.made[0].overrides == {"seed": 3, "fusion.rule": "fixed", "fusion.weights": (1.0, 0.0),
                                      "particles.num_particles": 200}
    summary = so.strip().splitlines()[0]
    assert "5 frames" in summary and "frames/s" in summary and "IoU" not in summary  # no ground truth
    assert err.strip() == ""


def test_otb_folder_uses_first_ground_truth_box_and_reports_iou(stub, tmp_path, capfd):
    out = tmp_path / "b.txt"
    code, so, err = run(["track", CLIP, "--out", out, "--frames", 3, "--weights", tmp_path / "w.safetensors"], capfd)
    assert code == 0, err
    assert out.read_text().splitlines()[0] == GT_LINES[0]  # = groundtruth_rect.txt line 1
    assert stub.made[0].overrides == {"autoencoder.weights": str(tmp_path / "w.safetensors")}
    # stub boxes drift 1 px/frame from the GT: the IoU is below 1 but far above 0
    assert 0.5 < stub_mean_iou(3) < 1 and f"mean IoU {stub_mean_iou(3):.3f}" in so


def test_help_says_box_is_zero_based(capfd):
    code, so, _ = run(["track", "--help"], capfd)
    assert code == 0
    assert "0-BASED" in so and "1-BASED" in so


# --- bad input: exit 2, one line --------------------------------------------------------------

@pytest.mark.parametrize("box, needle", [
    ("10,10,0,20", "width or height <= 0"),
    ("10,10,20,-3", "width or height <= 0"),
    ("nan,10,20,20", "NaN"),
    ("500,10,20,20", "outside the 320x240 frame"),
    ("10,-100,20,20", "outside the 320x240 frame"),
    ("1,2,3", "4 values"),
    ("1,2,3,4,5", "4 values"),
    ("a,b,c,d", "not 4 numbers"),
])
def test_bad_box(stub, tmp_path, capfd, box, needle):
    out = tmp_path / "b.txt"
    code, _, err = run(["track", CLIP, "--box", box, "--out", out, "--frames", 2], capfd)
    assert code == 2
    assert needle in one_line_error(err)
    assert not out.exists()


def test_missing_box_without_ground_truth(stub, tmp_path, capfd):
    seq = copy_clip(tmp_path, 2, with_gt=False)
    code, _, err = run(["track", seq / "img"], capfd)
    assert code == 2 and "--box" in one_line_error(err)


def test_empty_missing_and_unreadable_sources(stub, tmp_path, capfd):
    (tmp_path / "empty").mkdir()
    code, _, err = run(["track", tmp_path / "empty", "--box", "1,1,5,5"], capfd)
    assert code == 2 and "holds no .jpg" in one_line_error(err)
    code, _, err = run(["track", tmp_path / "nothing", "--box", "1,1,5,5"], capfd)
    assert code == 2 and "does not exist" in one_line_error(err)
    fake = tmp_path / "fake.mp4"
    fake.write_text("not a video")
    code, _, err = run(["track", fake, "--box", "1,1,5,5"], capfd)
    assert code == 2 and "fake.mp4 cannot be opened" in one_line_error(err)
    # a folder whose only image is garbage: fails on the first frame, nothing written
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "0001.jpg").write_bytes(b"\xff\xd8garbage" * 50)
    out = tmp_path / "o.txt"
    code, _, err = run(["track", tmp_path / "bad", "--box", "1,1,5,5", "--out", out], capfd)
    assert code == 2 and "0001.jpg" in one_line_error(err) and not out.exists()


def test_corrupt_image_in_the_middle_keeps_boxes_before_it(stub, tmp_path, capfd):
    seq = copy_clip(tmp_path, 6)
    (seq / "img" / "0004.jpg").write_bytes(b"this is not a jpeg" * 40)
    out, log, vid = tmp_path / "b.txt", tmp_path / "f.csv", tmp_path / "v.avi"
    code, so, err = run(["track", seq, "--out", out, "--log", log, "--video", vid], capfd)
    assert code == 2
    line = one_line_error(err)
    assert "frame 4" in line and "0004.jpg" in line
    lines = out.read_text().splitlines()
    assert len(lines) == 3 and lines[0] == stub_line(0) and lines[2] == stub_line(2)
    assert len(read_track_log(log)) == 3
    assert video_frames(vid) == 3  # closed properly: readable, 3 frames
    assert "3 frames" in so


def test_frame_size_change_stops_cleanly(stub, tmp_path, capfd):
    seq = copy_clip(tmp_path, 4)
    cv2.imwrite(str(seq / "img" / "0003.jpg"), np.zeros((120, 180), np.uint8))
    out = tmp_path / "b.txt"
    code, _, err = run(["track", seq, "--out", out], capfd)
    assert code == 2
    line = one_line_error(err)
    assert "frame 3" in line and "180x120" in line and "320x240" in line
    assert len(out.read_text().splitlines()) == 2


def test_bad_video_path_fails_before_tracking(stub, tmp_path, capfd):
    out = tmp_path / "b.txt"
    code, _, err = run(["track", CLIP, "--frames", 3, "--out", out, "--video", tmp_path / "v.gif"], capfd)
    assert code == 2 and "unsupported suffix '.gif'" in one_line_error(err)
    assert not out.exists() and not hasattr(stub.made[0], "box")  # failed before the (slow) init


def test_malformed_ground_truth(stub, tmp_path, capfd):
    seq = copy_clip(tmp_path, 3)
    (seq / "groundtruth_rect.txt").write_text("70,51,107,87\n70;51;107\n")
    code, _, err = run(["track", seq], capfd)
    assert code == 2
    line = one_line_error(err)
    assert "groundtruth_rect.txt" in line and "line 2" in line


# --- the real tracker --------------------------------------------------------------------------

def test_weights_not_safetensors(tmp_path, capfd):
    bad = tmp_path / "weights.safetensors"
    bad.write_text("definitely not safetensors")
    out = tmp_path / "b.txt"
    vid = tmp_path / "v.mp4"
    code, _, err = run(["track", CLIP, "--weights", bad, "--frames", 2, "--particles", 200, "--out", out,
                        "--video", vid], capfd)
    assert code == 2
    line = one_line_error(err)
    assert "weights.safetensors" in line
    assert not out.exists() and not vid.exists()


def test_real_tracker_end_to_end(tmp_path, capfd):
    """The real CAFTracker with the weights shipped in the package (5 frames, 200 particles);
    then the same run with ``--weights`` naming a copy of them gives the same boxes."""
    import shutil

    from caftrack.classifiers.autoencoder.weights import shipped_weights_path

    out, log, vid = tmp_path / "b.txt", tmp_path / "f.csv", tmp_path / "v.mp4"
    code, so, err = run(["track", CLIP, "--tracker", "caf", "--frames", 5, "--particles", 200, "--out", out,
                         "--log", log, "--video", vid], capfd)
    assert code == 0, err
    res = read_boxes(out)
    assert res.shape == (5, 4) and np.isfinite(res).all()
    assert out.read_text().splitlines()[0] == GT_LINES[0]
    rows = read_track_log(log)
    assert len(rows) == 5
    for r in rows[1:]:
        assert 0 <= r.weight_gray <= 1 and r.weight_gray + r.weight_gradient == pytest.approx(1, abs=1e-4)
        assert r.seconds > 0
    assert video_frames(vid) == 5
    # a smoke test: the car moves only a few px in 5 frames, so this says the tracker has not lost it
    assert float(so.split("mean IoU ")[1][:5]) > 0.5
    weights = shutil.copy(shipped_weights_path(), tmp_path / "mine.safetensors")
    out2 = tmp_path / "b2.txt"
    code, _, err = run(["track", CLIP, "--tracker", "caf", "--frames", 3, "--particles", 200, "--out", out2,
                        "--weights", weights], capfd)
    assert code == 0, err
    assert out2.read_text().splitlines() == out.read_text().splitlines()[:3]


def test_demo_script_writes_its_four_outputs(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr(sys, "argv", ["demo.py", "--out", str(tmp_path / "d"), "--frames", "5", "--particles", "200"])
    with pytest.raises(SystemExit) as ei:
        runpy.run_path(str(ROOT / "examples" / "demo.py"), run_name="__main__")
    assert ei.value.code == 0
    so, _ = capfd.readouterr()
    d = tmp_path / "d"
    assert len(read_boxes(d / "cardark-boxes.txt")) == 5
    assert len(read_track_log(d / "cardark-frames.csv")) == 5
    assert video_frames(d / "cardark.mp4") == 5
    png = (d / "cardark-fusion-weights.png").read_bytes()
    assert png[:4] == b"\x89PNG" and len(png) > 5000
    first, compared = [ln for ln in so.splitlines() if ln.startswith("CarDark")]
    assert "caf-plus: mean IoU" in first and "frames/s" in first  # the recommended tracker by default
    assert "caf (for comparison, nothing written): mean IoU" in compared  # and the paper's numbers too
    rows = read_track_log(d / "cardark-frames.csv")
    assert all(np.isfinite(r.weight_dcf) for r in rows[1:])  # caf-plus's correlation filter was in the fusion


def test_demo_script_with_stand_in_tracker(tmp_path, monkeypatch, capfd):
    from caftrack import registry

    made = []
    monkeypatch.setattr(registry, "make_tracker", lambda name, **kw: made.append(name) or StubTracker(name))
    monkeypatch.setattr(sys, "argv", ["demo.py", "--out", str(tmp_path / "d"), "--frames", "8"])
    with pytest.raises(SystemExit) as ei:
        runpy.run_path(str(ROOT / "examples" / "demo.py"), run_name="__main__")
    assert ei.value.code == 0
    so, _ = capfd.readouterr()
    d = tmp_path / "d"
    assert (d / "cardark-boxes.txt").read_text().splitlines()[0] == GT_LINES[0]
    assert len(read_track_log(d / "cardark-frames.csv")) == 8
    assert video_frames(d / "cardark.mp4") == 8
    png = (d / "cardark-fusion-weights.png").read_bytes()
    assert png[:4] == b"\x89PNG" and len(png) > 5000
    assert f"mean IoU {stub_mean_iou(8):.3f}" in so and "frames/s" in so
    assert made == ["caf-plus", "caf"]  # the recommended tracker writes the outputs, the paper's is compared


def test_mean_iou_skips_the_frames_the_scorer_skips():
    """``caftrack track``'s mean IoU and the benchmark scorer agree on which frames are invalid
    (any value of the 1-based ground-truth row <= 0)."""
    from caftrack.bench.scoring import score_sequence
    from caftrack.io.run_loop import RunResult
    from caftrack.io.track_log import LogRow

    gt = np.array([
        [10, 10, 20, 20],     # valid
        [-0.5, 10, 20, 20],   # 1-based x = 0.5: valid
        [-1, 10, 20, 20],     # 1-based x = 0: invalid (the old w/h-only rule counted it)
        [10, -3, 20, 20],     # invalid
        [10, 10, 0, 20],      # invalid
        [10, 10, 20, np.nan],  # invalid
    ], float)
    boxes = gt.copy()
    boxes[:, 2:] = 20
    boxes[:, :2] = np.nan_to_num(boxes[:, :2]) + 2
    boxes[0] = gt[0]  # frame 1 is the initial box (the scorer sets it so, too)
    res = RunResult("x", rows=[LogRow(i + 1, *b) for i, b in enumerate(boxes)], ground_truth=gt)
    mine = res.ious()
    scored = score_sequence("x", boxes, gt).ious
    np.testing.assert_array_equal(np.isfinite(mine), scored >= 0)
    np.testing.assert_array_equal(np.isfinite(mine), [True, True, False, False, False, False])
    np.testing.assert_allclose(mine[np.isfinite(mine)], scored[scored >= 0])


def test_track_runs_the_recommended_tracker_by_default_and_caf_is_one_flag_away(stub, capfd):
    """Issue 16 case 10: caf-plus, which the README recommends for tracking something, is the default."""
    assert run(["track", CLIP, "--frames", 2], capfd)[0] == 0
    assert run(["track", CLIP, "--frames", 2, "--tracker", "caf"], capfd)[0] == 0
    assert [t.tracker_name for t in stub.made] == ["caf-plus", "caf"]
    code, so, _ = run(["track", "--help"], capfd)
    assert code == 0 and "caf-plus (the default" in " ".join(so.split()) and "--tracker caf" in so


def test_one_network_fusion_asks_for_the_papers_tracker(stub, capfd):
    code, _, err = run(["track", CLIP, "--frames", 2, "--fusion", "gray"], capfd)
    assert code == 2 and "add --tracker caf" in one_line_error(err) and not stub.made
    assert run(["track", CLIP, "--frames", 2, "--fusion", "gray", "--tracker", "caf"], capfd)[0] == 0


@pytest.mark.parametrize("n_boxes, needle", [
    (4, "has 4 boxes for 6 images: all 6 frames are tracked, frames 5-6 without ground truth "
        "(the mean IoU covers frames 1-4)"),
    (8, "has 8 boxes for 6 images: the 2 boxes after the last image are ignored"),
])
def test_ground_truth_without_one_box_per_image_is_a_warning(stub, tmp_path, capfd, n_boxes, needle):
    """Issue 16 case 9: a folder with fewer (or more) ground-truth lines than images says so."""
    seq = copy_clip(tmp_path, 8)
    for i in (7, 8):
        (seq / "img" / f"{i:04d}.jpg").unlink()
    (seq / "groundtruth_rect.txt").write_text("\n".join(GT_LINES[:n_boxes]) + "\n")
    out = tmp_path / "o.txt"
    code, so, err = run(["track", seq, "--out", out], capfd)
    assert code == 0 and len(read_boxes(out)) == 6
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == [f"warning: {seq / 'groundtruth_rect.txt'} {needle}"]
    assert f"mean IoU {stub_mean_iou(min(n_boxes, 6)):.3f}" in so


def test_hidden_files_are_not_frames(stub, tmp_path, capfd):
    """Issue 16 case 9: a dot-file (.hidden.jpg, macOS's ._0001.jpg) is not read as a frame."""
    from caftrack.io.frames import open_source

    seq = copy_clip(tmp_path, 5)
    for name in (".hidden.jpg", "._0001.jpg"):
        shutil.copy(seq / "img" / "0001.jpg", seq / "img" / name)
    (seq / "img" / ".0000.png").write_bytes(b"not even an image")
    assert [p.name for p in open_source(seq).files] == [f"{i:04d}.jpg" for i in range(1, 6)]
    assert [p.name for p in open_source(seq / "img").files] == [f"{i:04d}.jpg" for i in range(1, 6)]
    out = tmp_path / "o.txt"
    code, _, err = run(["track", seq / "img", "--box", "10,10,20,20", "--out", out], capfd)
    assert code == 0 and err.strip() == "" and len(read_boxes(out)) == 5
