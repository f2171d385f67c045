"""What the live window and the annotated video draw (:mod:`caftrack.io.overlay`), checked on the
pixels without a display; and the ``dropped`` column of a live source's log."""

from __future__ import annotations

import numpy as np

from caftrack.io.overlay import FLAG_SIZE, PRESENT_COLORS, draw_track
from caftrack.io.track_log import LogRow, format_track_log, read_track_log, write_track_log
from caftrack.io.video import AnnotatedVideoWriter


def frame():
    return np.full((120, 200, 3), 90, np.uint8)


def test_present_flag_colours_and_only_when_asked():
    fw, fh = FLAG_SIZE
    for present in (True, False, None):
        img = draw_track(frame(), present=present, show_present=True)
        assert tuple(img[2, 200 - 2]) == PRESENT_COLORS[present]
        assert tuple(img[fh + 2, 200 - 2]) == (90, 90, 90)  # below the flag: the frame
    assert tuple(draw_track(frame(), present=True)[2, 198]) == (90, 90, 90)  # the video draws no flag


def test_dropped_count_widens_the_label_and_the_video_draws_as_before(tmp_path):
    plain = draw_track(frame(), frame_number=7)
    live = draw_track(frame(), frame_number=7, dropped=12)
    assert plain[20, 120].tolist() == [90, 90, 90] and live[20, 120].tolist() == [27, 27, 27]  # a wider panel
    vw = AnnotatedVideoWriter(tmp_path / "v.avi", 25, (200, 120))
    try:
        np.testing.assert_array_equal(vw.annotate(frame(), (10, 20, 30, 40), frame_number=7), draw_track(
            frame(), (10, 20, 30, 40), frame_number=7))
    finally:
        vw.close()


def test_gray_frames_are_drawn_in_colour():
    img = draw_track(np.full((50, 60), 40, np.uint8), (5, 5, 20, 20))
    assert img.shape == (50, 60, 3) and tuple(img[5, 15]) == (0, 0, 255)


def test_log_dropped_column_round_trip(tmp_path):
    rows = [LogRow(1, 1, 2, 3, 4, dropped=0), LogRow(2, 1, 2, 3, 4, weights={"gray": 0.5}, dropped=3)]
    text = format_track_log(rows, ("gray",))
    assert text.splitlines()[0] == "frame,x0,y0,w,h,confidence,updated,seconds,weight_gray,dropped"
    assert text.splitlines()[2].endswith(",0.5,3")
    p = write_track_log(tmp_path / "log.csv", rows, ("gray",))
    assert [r.dropped for r in read_track_log(p)] == [0, 3]
    p2 = write_track_log(tmp_path / "plain.csv", [LogRow(1, 1, 2, 3, 4)])
    assert "dropped" not in p2.read_text() and read_track_log(p2)[0].dropped is None
