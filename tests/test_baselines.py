"""OpenCV baselines (paper Tables 1-2 columns TLD, MIL, OAB, CSK + extra references) behind the
caftrack Tracker interface, on a synthetic textured square moving 2 px right, 1 px down per frame.

Bar: mean IoU >= 0.5 over 12 frames, i.e. on average inside the OTB "success" overlap of 0.5
(the threshold the OTB-2013 paper uses to call a frame tracked); the first frame counts as 1.
The correlation filters (KCF, CSK, MOSSE) and Median Flow/TLD/OAB/CSRT reach 0.9-1.0 on this
sequence, MIL (randomised sampling, not seedable through OpenCV's API) 0.7-0.8.
"""

from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.baselines import KINDS, OpenCVTracker
from caftrack.cli import main
from caftrack.foundation.boxes import iou, iou_many
from caftrack.foundation.errors import CaftrackError
from caftrack.io.frames import open_source
from caftrack.io.results import read_boxes
from caftrack.registry import make_tracker

from synthetic import frames


@pytest.mark.parametrize("gray", [False, True], ids=["bgr", "gray"])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_follows_moving_square(kind, gray):
    seq = list(frames(n=12, seed=1, step=(2.0, 1.0), gray=gray))
    tracker = OpenCVTracker(kind)
    assert tracker.name == f"opencv-{kind}"
    results = list(tracker.track([f for f, _ in seq], seq[0][1]))
    assert len(results) == len(seq)
    ious = [iou(r.box, gt) for (r, _), (_, gt) in zip(results, seq)]
    assert ious[0] == 1.0
    assert np.mean(ious) >= 0.5, (kind, np.round(ious, 2))
    for r, secs in results[1:]:
        assert isinstance(r.info["lost"], bool) and secs >= 0
        assert len(r.box) == 4 and all(isinstance(v, float) for v in r.box)


def test_kcf_has_no_one_frame_lag():
    """OpenCV's KCF lags one frame unless primed on frame 1 (see PRIME_ON_FIRST_FRAME)."""
    seq = list(frames(n=8, seed=1, step=(2.0, 1.0)))
    results = list(OpenCVTracker("kcf").track([f for f, _ in seq], seq[0][1]))
    assert [r.box for r, _ in results] == [gt for _, gt in seq]


def test_lost_keeps_last_box():
    seq = list(frames(n=3, seed=1, step=(2.0, 1.0)))
    t = OpenCVTracker("mosse")
    t.init(seq[0][0], seq[0][1])
    first = t.update(seq[1][0])
    assert not first.info["lost"]
    noise = np.random.default_rng(0).integers(0, 256, seq[0][0].shape, dtype=np.uint8)
    lost = t.update(noise)  # an unrelated frame: the MOSSE peak-to-sidelobe test fails
    assert lost.info["lost"] is True and lost.box == first.box and lost.confidence == 0.0


def test_unknown_kind():
    with pytest.raises(CaftrackError, match="valid: tld"):
        OpenCVTracker("nope")


# --- NanoTrack v2 (cv2.TrackerNano with the shipped ONNX files) --------------------------------

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


def test_opencv_nano_tracks_the_clip_and_reports_its_score():
    """opencv-nano on CarDark-100 (100 frames): mean IoU 0.831 measured with OpenCV 5.1.0 (a box
    left where it started: 0.217); bound 0.78. The confidence is getTrackingScore: in (0, 1)
    and not constant (the other OpenCV kinds report 1.0)."""
    src = open_source(CLIP)
    frames = list(src)
    tracker = make_tracker("opencv-nano")
    assert isinstance(tracker, OpenCVTracker) and tracker.name == "opencv-nano"
    results = [r for r, _ in tracker.track(frames, src.init_box)]
    ious = iou_many(np.array([r.box for r in results]), src.ground_truth)
    assert ious.mean() >= 0.78, ious.mean()
    conf = np.array([r.confidence for r in results[1:]])
    assert ((conf > 0) & (conf < 1)).all() and conf.std() > 1e-4
    assert not any(r.info["lost"] for r in results[1:])


def test_opencv_nano_gray_frames_are_tracked_as_replicated_bgr():
    src = open_source(CLIP)
    frames = [f for _, f in zip(range(8), src)]
    gray = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    bgr = [cv2.cvtColor(g, cv2.COLOR_GRAY2BGR) for g in gray]
    a = [r.box for r, _ in OpenCVTracker("nano").track(gray, src.init_box)]
    b = [r.box for r, _ in OpenCVTracker("nano").track(bgr, src.init_box)]
    assert a == b and len(set(a)) > 3


def test_track_cli_with_opencv_nano(tmp_path, capfd):
    out = tmp_path / "boxes.txt"
    assert main(["track", str(CLIP), "--tracker", "opencv-nano", "--out", str(out)]) == 0
    printed = capfd.readouterr().out
    boxes = read_boxes(out)  # the OTB file, read back as 0-based boxes
    src = open_source(CLIP)
    assert boxes.shape == (100, 4)
    ious = iou_many(boxes, src.ground_truth)
    assert ious.mean() >= 0.78
    assert f"mean IoU {ious.mean():.3f}" in printed


def test_nano_job_fingerprints_hold_opencv_onnxruntime_and_the_models():
    import onnxruntime

    from caftrack.bench.job_record import tracker_fingerprint
    from caftrack.classifiers.nanotrack import MODEL_FILES

    models = {role: digest for role, (_, digest) in MODEL_FILES.items()}
    assert tracker_fingerprint("opencv-nano") == {"name": "opencv-nano", "family": "opencv",
                                                  "opencv": cv2.__version__, "models_sha256": models}
    assert tracker_fingerprint("nanotrack") == {"name": "nanotrack", "family": "nanotrack", "opencv": cv2.__version__,
                                                "onnxruntime": onnxruntime.__version__, "models_sha256": models}
    assert "models_sha256" not in tracker_fingerprint("opencv-csrt")
