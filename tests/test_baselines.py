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
    from caftrack.networks.nanotrack import MODEL_FILES

    models = {role: digest for role, (_, digest) in MODEL_FILES.items()}
    assert tracker_fingerprint("opencv-nano") == {"name": "opencv-nano", "family": "opencv",
                                                  "opencv": cv2.__version__, "models_sha256": models}
    assert tracker_fingerprint("nanotrack") == {"name": "nanotrack", "family": "nanotrack", "opencv": cv2.__version__,
                                                "onnxruntime": onnxruntime.__version__, "models_sha256": models}
    assert "models_sha256" not in tracker_fingerprint("opencv-csrt")
# ----------------------------------------------------------------------------- issue 16 cases 3, 4, 9

_SIZES = r"""
import json, sys
import cv2
from caftrack.baselines.opencv import KINDS, MIN_BOX, OpenCVTracker
from caftrack.foundation.errors import BoxError, CaftrackError

clip = sys.argv[1]
frames = [cv2.imread(f"{clip}/img/{i:04d}.jpg") for i in range(1, 4)]
H, W = frames[0].shape[:2]
out = {}
for kind in sorted(KINDS):
    w, h = MIN_BOX[kind]
    where = [(150, 100)] if kind == "tld" else [(150, 100), (0, 0), (W - w, H - h)]  # tld: slow on tiny boxes
    boxes = [(x, y, w, h) for x, y in where] + [(W - w - 1, 100, w, 40), (100, H - h, 40, h)]
    ran = []
    for b in boxes:
        t = OpenCVTracker(kind)
        n = sum(1 for _ in t.track(frames, b))
        ran.append(n)
    refused = []
    below = [(150, 100, w - 1, h), (150, 100, w, h - 1), (W - w + 1, H - h, w, h)] if w > 1 else [(W - 0.4, 5, 10, 10)]
    for b in below:
        try:
            OpenCVTracker(kind).init(frames[0], b)
            refused.append("accepted")
        except BoxError as exc:
            refused.append(str(exc))
    out[kind] = {"ran": ran, "refused": refused}
print(json.dumps(out))
"""


def test_each_kind_runs_at_its_smallest_box_and_refuses_smaller_without_hanging():
    """Case 3 (MIL and OAB spun for ever in init on a box of 4 px or less) and case 4 (cv2.error
    on tiny or border boxes): at its MIN_BOX, in the middle and against every border, each kind
    tracks; a pixel less is a one-line BoxError. Run in a subprocess so that a hang fails the test."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    clip = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
    proc = subprocess.run([sys.executable, "-c", _SIZES, str(clip)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    assert sorted(out) == sorted(KINDS)
    for kind, r in out.items():
        assert all(n == 3 for n in r["ran"]), (kind, r)
        for msg in r["refused"]:
            assert msg != "accepted" and msg.startswith(f"opencv-{kind} needs a box of at least") and "\n" not in msg


@pytest.mark.parametrize("kind, box", [
    ("csrt", (0, 0, 1, 1)), ("csrt", (10, 10, 0.4, 0.4)), ("csrt", (319.5, 0, 10, 10)), ("mosse", (50, 50, 1, 1)),
    ("csrt", (318, 238, 2, 2)),
])
def test_tiny_and_border_boxes_are_box_errors_through_the_python_api(kind, box):
    frame = np.full((240, 320, 3), 90, np.uint8)
    frame[::7] = 200
    from caftrack.foundation.errors import BoxError

    with pytest.raises(BoxError, match=f"opencv-{kind} needs a box of at least"):
        OpenCVTracker(kind).init(frame, box)


def test_a_box_reaching_past_the_frame_is_clipped_not_an_opencv_error():
    seq = list(frames(n=4, seed=1, step=(2.0, 1.0)))  # 120x90 frames
    for kind in ("csrt", "tld", "kcf"):
        results = list(OpenCVTracker(kind).track([f for f, _ in seq], (100.0, 70.0, 40.0, 40.0)))
        assert len(results) == 4  # OpenCV got the 20x20 part inside the frame


def test_an_opencv_error_in_update_is_a_one_line_caftrack_error():
    import cv2

    seq = list(frames(n=2, seed=1))
    t = OpenCVTracker("kcf")
    t.init(seq[0][0], seq[0][1])

    class Broken:
        def update(self, img):
            raise cv2.error("OpenCV(5.1.0) /io/x.cpp:1: error: (-215:Assertion failed) !_src.empty() in function 'f'\n")

    t._impl = Broken()
    with pytest.raises(CaftrackError, match=r"opencv-kcf failed to update .*\(-215:Assertion failed\)") as info:
        t.update(seq[1][0])
    assert "\n" not in str(info.value) and not isinstance(info.value, cv2.error)


@pytest.mark.parametrize("kind", ["kcf", "csrt", "mil"])
def test_a_change_of_frame_size_is_refused_as_caf_refuses_it(kind):
    from caftrack.foundation.errors import FrameError

    seq = list(frames(n=2, seed=1))  # 120x90
    t = OpenCVTracker(kind)
    t.init(seq[0][0], seq[0][1])
    with pytest.raises(FrameError, match="^frame size changed from 120x90 to 100x90$"):
        t.update(seq[1][0][:, :100])


def _cli(args, timeout=120):
    import subprocess
    import sys

    code = "import sys; from caftrack.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("kind", ["mil", "boosting"])
def test_track_and_bench_refuse_a_4px_box_for_haar_trackers_instead_of_hanging(kind, tmp_path):
    from pathlib import Path

    from synthetic import write_dataset

    clip = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
    proc = _cli(["track", clip, "--tracker", f"opencv-{kind}", "--box", "100,100,4,4", "--frames", 3])
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(err) == 1
    assert err[0] == (f"caftrack: error: opencv-{kind} needs a box of at least 5x5 pixels inside the frame; "
                      f"box (100.0, 100.0, 4.0, 4.0) covers 4x4 (OpenCV's {kind} cannot start on it)")

    root = write_dataset(tmp_path / "data", n_frames=4, names=["SynA"])
    gt = root / "SynA" / "groundtruth_rect.txt"
    gt.write_text("".join(f"{20 + i},20,4,4\n" for i in range(4)))  # a 4x4 target
    proc = _cli(["bench", "--root", root, "--subset", "SynA", "--trackers", f"opencv-{kind}", "--out",
                 tmp_path / "runs", "--no-progress"])
    assert proc.returncode == 2 and "1 of 1 jobs failed" in proc.stderr
    assert f"opencv-{kind} needs a box of at least 5x5" in (tmp_path / "runs" / "errors.log").read_text()
