"""caftrack.io.video.AnnotatedVideoWriter."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from caftrack.foundation.errors import FrameError
from caftrack.io.video import GT_COLOR, TRACK_COLOR, AnnotatedVideoWriter


def _count_frames(path):
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    n = 0
    first = None
    while True:
        ok, f = cap.read()
        if not ok:
            break
        first = f if first is None else first
        n += 1
    cap.release()
    return n, first


@pytest.mark.parametrize("suffix", [".mp4", ".avi"])
def test_writes_readable_video_with_right_frame_count(tmp_path, suffix):
    path = tmp_path / "sub" / f"out{suffix}"
    with AnnotatedVideoWriter(path, fps=25, frame_size=(160, 120)) as vw:
        for i in range(7):
            vw.write(np.full((120, 160), 60, np.uint8), (40, 30, 50, 40), gt_box=(45, 35, 50, 40),
                     frame_number=i + 1, weights={"gray": 0.3, "gradient": 0.7})
        assert vw.frames_written == 7
    n, first = _count_frames(path)
    assert n == 7 and first.shape == (120, 160, 3)
    cap = cv2.VideoCapture(str(path))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(25, abs=0.5)
    cap.release()


def test_annotate_draws_boxes_at_zero_based_pixels(tmp_path):
    vw = AnnotatedVideoWriter(tmp_path / "a.avi", 30, (100, 80))
    frame = np.zeros((80, 100, 3), np.uint8)
    img = vw.annotate(frame, box=(20, 30, 40, 20))
    vw.close()
    # the 2-px red outline covers the box's corner pixel (20, 30), its last column x+w-1=59
    # and its last row y+h-1=49, and the inside of the box stays untouched
    assert img[30, 20].tolist() != [0, 0, 0] and img[30, 20, 2] > 100
    assert img[40, 59, 2] > 100 and img[49, 40, 2] > 100
    assert img[40, 40].tolist() == [0, 0, 0]
    assert frame.max() == 0  # the input is not drawn on
    # the ground-truth box is drawn in GT_COLOR (green, anti-aliased), the tracked one in
    # TRACK_COLOR (red), on the same 0-based outline pixels
    gt = vw.annotate(frame, gt_box=(10, 10, 20, 20))
    tr = vw.annotate(frame, box=(10, 10, 20, 20))
    for y, x in ((10, 15), (29, 15), (15, 10), (15, 29)):
        assert gt[y, x, 1] > 0.75 * GT_COLOR[1] and gt[y, x, 0] == gt[y, x, 2] == 0, (y, x, gt[y, x])
        assert tr[y, x, 2] > 0.75 * TRACK_COLOR[2] and tr[y, x, 1] == 0, (y, x, tr[y, x])
    assert gt[15, 15].tolist() == [0, 0, 0] and gt[y, x].tolist() != tr[y, x].tolist()


def test_weight_bars_reflect_weights(tmp_path):
    vw = AnnotatedVideoWriter(tmp_path / "a.avi", 30, (200, 100))
    frame = np.zeros((100, 200, 3), np.uint8)
    lo = vw.annotate(frame, weights={"gray": 0.1, "gradient": 0.9})
    hi = vw.annotate(frame, weights={"gray": 0.9, "gradient": 0.1})
    none = vw.annotate(frame)
    vw.close()
    strip = slice(100 - 30, 100)
    bars = slice(80, 141)
    # more gray weight -> more light-gray bar pixels; the gradient bar is blue-dominant
    def lg(im):  # light-gray pixels
        return int(((im[strip, bars] > 150).all(axis=-1) & (im[strip, bars] < 230).all(axis=-1)).sum())

    def bl(im):  # blue pixels
        return int(((im[strip, bars, 0] > 200) & (im[strip, bars, 2] < 50)).sum())
    assert lg(hi) > lg(lo) + 50
    assert bl(lo) > bl(hi) + 50
    assert none[strip, bars].max() == 0  # no weights -> no bars


def test_bad_suffix_size_and_unopenable(tmp_path):
    with pytest.raises(FrameError, match="unsupported suffix"):
        AnnotatedVideoWriter(tmp_path / "x.gif", 30, (10, 10))
    vw = AnnotatedVideoWriter(tmp_path / "x.avi", 30, (32, 24))
    with pytest.raises(FrameError, match="is 40x24, the video is 32x24"):
        vw.write(np.zeros((24, 40), np.uint8))
    vw.close()
    with pytest.raises(FrameError, match="closed"):
        vw.write(np.zeros((24, 32), np.uint8))
    (tmp_path / "afile").write_text("x")
    with pytest.raises(FrameError, match="cannot be opened"):
        AnnotatedVideoWriter(tmp_path / "afile" / "v.avi", 30, (32, 24))
