"""Live sources (issue 31 item 4): ``caftrack track 0`` on a fake capture, stream URLs, the dropping
rule (:mod:`caftrack.io.latest_frame`, decided by the order of events, never by a clock), Ctrl-C.

The fake captures stand where ``cv2.VideoCapture`` is made (:func:`caftrack.io.camera.open_capture`);
the stream test reads a real MJPEG stream served over local HTTP through OpenCV's FFmpeg.
"""

from __future__ import annotations

import os
import signal
import threading

import cv2
import numpy as np
import pytest

from caftrack.cli import main
from caftrack.foundation.errors import FrameError
from caftrack.io import camera
from caftrack.io.camera import CaptureSource, live_target, redacted
from caftrack.io.frames import open_source
from caftrack.io.latest_frame import LatestFrame
from caftrack.io.results import read_boxes
from caftrack.io.track_log import read_track_log

from live_fakes import (
    BASE,
    GatedCapture,
    MJPEGServer,
    PacedCapture,
    frame_number,
    make_frame,
)


def run(args, capfd):
    code = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return code, out, err


def one_line_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("caftrack: tracking ")]
    assert len(lines) == 1, f"expected one stderr line, got {lines!r}"
    assert lines[0].startswith("caftrack: error: ")
    return lines[0]


@pytest.fixture
def fake_camera(monkeypatch):
    """``fake_camera(capture)``: camera indexes open ``capture``; the opened targets are recorded."""
    opened: list = []

    def install(capture):
        def factory(target):
            opened.append(target)
            return capture
        monkeypatch.setattr(camera, "open_capture", factory)
        return opened
    return install


# -- the dropping rule ------------------------------------------------------------------------------
def test_latest_frame_keeps_the_newest_and_counts_the_rest():
    slot = LatestFrame()
    for k in (1, 2, 3):
        slot.put(make_frame(k))
    frame, gap = slot.take()
    assert frame_number(frame) == 3 and gap == 2 and slot.dropped == 2
    slot.put(make_frame(4))
    frame, gap = slot.take()
    assert frame_number(frame) == 4 and gap == 0 and slot.dropped == 2
    assert slot.take(stop=lambda: True) is None  # nothing new, asked to stop: no waiting
    slot.put(make_frame(5))
    slot.put(make_frame(6))
    slot.discard()  # e.g. the frames that came while the box was drawn: not counted
    assert slot.dropped == 0 and frame_number(slot.latest()) == 6
    slot.put(make_frame(7))
    slot.finish()
    frame, gap = slot.take()  # the last frame is still given after the producer finished
    assert frame_number(frame) == 7 and gap == 0
    assert slot.take() is None and slot.puts == 7


def test_take_waits_for_the_producer():
    slot = LatestFrame()
    got = []
    t = threading.Thread(target=lambda: got.append(slot.take()))
    t.start()
    slot.put(make_frame(9))
    t.join(10)
    assert not t.is_alive() and frame_number(got[0][0]) == 9


# -- what SOURCE is ---------------------------------------------------------------------------------
@pytest.mark.parametrize("text, expected", [
    ("0", 0), ("12", 12), ("rtsp://cam.local:554/live", "rtsp://cam.local:554/live"),
    ("http://127.0.0.1:8080/video.mjpg", "http://127.0.0.1:8080/video.mjpg"), ("HTTPS://x/y", "HTTPS://x/y"),
    ("./0", None), ("clips/a.mp4", None), ("file:///tmp/a.mp4", None), ("-1", None),
])
def test_live_target(text, expected):
    assert live_target(text) == expected


def test_other_url_schemes_are_refused_with_the_password_hidden():
    with pytest.raises(FrameError, match=r"URL scheme 'ftp' is not read.*rtsp://") as e:
        live_target("ftp://bob:s3cret@host/x.mp4")
    assert "s3cret" not in str(e.value) and "bob:***@host" in str(e.value)
    assert redacted("rtsp://u:pw@cam:554/live") == "rtsp://u:***@cam:554/live"
    assert redacted("rtsp://cam/live") == "rtsp://cam/live"


def test_a_path_object_named_0_is_a_path_not_a_camera(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FrameError, match="does not exist"):
        open_source(__import__("pathlib").Path("0"))


# -- track 0 on a fake capture ----------------------------------------------------------------------
def test_track_0_drops_what_the_tracker_had_no_time_for(tmp_path, capfd, stub, fake_camera):
    """Each frame the tracker works on, the camera delivers 3: the tracker gets frames 1, 4, 7, 10
    of 10, two dropped before each after the first; the summary, the log and the results say so."""
    cap = GatedCapture(n=10)
    opened = fake_camera(cap)
    stub.hook = lambda k: cap.release_up_to(k + 3)
    out, log = tmp_path / "r.txt", tmp_path / "log.csv"
    code, stdout, err = run(["track", "0", "--box", "10,20,30,40", "--out", out, "--log", log], capfd)
    assert code == 0, err
    assert opened == [0]
    assert stub.made[0].seen == [1, 4, 7, 10]
    assert "camera0: 4 frames" in stdout and "6 camera frames dropped" in stdout
    rows = read_track_log(log)
    assert [r.dropped for r in rows] == [0, 2, 2, 2]
    assert log.read_text().splitlines()[0].endswith(",weight_gray,weight_gradient,dropped")
    boxes = read_boxes(out)  # 0-based; the stub's x is the camera frame it got
    assert boxes[:, 0].tolist() == [10.0, 4.0, 7.0, 10.0]
    assert "tracking camera 0 live at up to 25 frames/s" in err
    assert cap.release_calls == 1  # the device is released at the end


def test_track_0_every_frame_when_the_tracker_keeps_up(tmp_path, capfd, stub, fake_camera):
    cap = GatedCapture(n=6)
    fake_camera(cap)
    stub.hook = lambda k: cap.release_up_to(k + 1)
    code, stdout, err = run(["track", "0", "--box", "10,20,30,40", "--frames", "5"], capfd)
    assert code == 0, err
    assert stub.made[0].seen == [1, 2, 3, 4, 5] and "0 camera frames dropped" in stdout


def test_camera_that_cannot_be_opened(tmp_path, capfd, stub, fake_camera):
    fake_camera(GatedCapture(n=5, opened=False))
    out = tmp_path / "r.txt"
    code, _, err = run(["track", "3", "--box", "1,2,3,4", "--out", out], capfd)
    assert code == 2 and "camera 3 cannot be opened (no such device, or it is in use)" in one_line_error(err)
    assert not out.exists() and not list(tmp_path.iterdir())


def test_camera_that_gives_no_frame(capfd, stub, fake_camera):
    fake_camera(GatedCapture(n=5, first_ok=False))
    code, _, err = run(["track", "0", "--box", "1,2,3,4"], capfd)
    assert code == 2 and "camera 0 was opened but gives no frames" in one_line_error(err)


def test_camera_changing_size_stops_the_run_keeping_the_boxes(tmp_path, capfd, stub, fake_camera):
    cap = GatedCapture(n=6)
    cap.resize_at = 3
    fake_camera(cap)
    stub.hook = lambda k: cap.release_up_to(k + 1 if k < 2 else cap.n)
    out = tmp_path / "r.txt"
    code, stdout, err = run(["track", "0", "--box", "10,20,30,40", "--out", out], capfd)
    assert code == 2 and "frame 3 (index 2, camera 0) is 160x122x3 but the first frame is 160x120x3" in err
    assert len(read_boxes(out)) == 2 and "stopped early after frame 2" in stdout


def test_ctrl_c_ends_a_live_run_and_writes_everything(tmp_path, capfd, stub, fake_camera):
    cap = GatedCapture(n=1000)

    def hook(k):
        if k == 3:
            os.kill(os.getpid(), signal.SIGINT)  # as a user's Ctrl-C: the grabber stops after its next frame
            cap.release_up_to(k + 1, wait=False)
        else:
            cap.release_up_to(k + 1)

    fake_camera(cap)
    stub.hook = hook
    out = tmp_path / "r.txt"
    before = signal.getsignal(signal.SIGINT)
    code, stdout, err = run(["track", "0", "--box", "10,20,30,40", "--out", out], capfd)
    assert code == 0, err
    assert "stopping at the next frame" in err and "camera0: 3 frames" in stdout
    assert len(read_boxes(out)) == 3
    assert signal.getsignal(signal.SIGINT) is before  # the handler is put back


def test_select_and_box_together_are_refused(capfd, stub, fake_camera):
    fake_camera(GatedCapture(n=3))
    code, _, err = run(["track", "0", "--box", "1,2,3,4", "--select"], capfd)
    assert code == 2 and "give --box or --select, not both" in one_line_error(err)


def test_show_without_a_display_says_so(monkeypatch, tmp_path, capfd, stub, fake_camera):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    cap = PacedCapture(n=3)
    fake_camera(cap)
    out = tmp_path / "r.txt"
    code, _, err = run(["track", "0", "--box", "1,2,3,4", "--show", "--out", out], capfd)
    assert code == 2 and "--show needs a display: DISPLAY is not set" in one_line_error(err)
    assert not out.exists() and cap.release_calls == 1
    fake_camera(PacedCapture(n=3))
    code, _, err = run(["track", "0", "--select"], capfd)
    assert code == 2 and "--select needs a display" in one_line_error(err)


def test_box_or_select_required_for_a_camera(capfd, stub, fake_camera):
    fake_camera(PacedCapture(n=3))
    code, _, err = run(["track", "0"], capfd)
    assert code == 2 and "--box x,y,w,h or --select is required" in one_line_error(err)


def test_capture_source_is_read_once_and_pins_the_selection_frame(fake_camera):
    cap = GatedCapture(n=4)
    src = CaptureSource(0, capture_factory=lambda t: cap)
    assert src.live and src.fps == 25.0 and src.name == "camera0"
    with pytest.raises(TypeError, match="live"):
        len(src)
    cap.release_up_to(3)  # frames 2 and 3 come while the box is drawn on the newest (3)
    assert frame_number(src.first_frame()) == 3
    it = iter(src)
    assert frame_number(next(it)) == 3
    cap.release_up_to(4)
    assert frame_number(next(it)) == 4 and src.dropped == 0 and src.last_gap == 0
    assert list(it) == [] and cap.release_calls == 1
    with pytest.raises(FrameError, match="read only once"):
        next(iter(src))


# -- a real stream over HTTP, through OpenCV ---------------------------------------------------------
def test_mjpeg_stream_over_http(tmp_path, capfd, stub):
    out = tmp_path / "r.txt"
    with MJPEGServer(n=30) as server:
        code, stdout, err = run(["track", server.url, "--box", "10,20,30,40", "--out", out], capfd)
    assert code == 0, err
    seen = stub.made[0].seen
    boxes = read_boxes(out)
    dropped = int(stdout.split(" camera frames dropped")[0].rsplit(" ", 1)[1])
    assert stdout.startswith(f"video: {len(seen)} frames")
    assert len(boxes) == len(seen) and 1 <= len(seen) <= 30
    assert seen == sorted(seen) and len(set(seen)) == len(seen)  # newest first, never back in time
    assert len(seen) + dropped <= 30  # every frame tracked, dropped, or come while the tracker started
    assert max(seen) <= 31


def test_unreachable_stream(tmp_path, capfd, stub):
    import socket

    with socket.socket() as s:  # a port with nothing listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "r.txt"
    code, _, err = run(["track", f"http://u:pw@127.0.0.1:{port}/x.mjpg", "--box", "1,2,3,4", "--out", out], capfd)
    line = one_line_error(err)
    assert code == 2 and f"http://u:***@127.0.0.1:{port}/x.mjpg cannot be opened (unreachable" in line
    assert "pw" not in line.replace("***", "") and not out.exists()


def test_video_file_over_http_is_read_whole_not_live(tmp_path, capfd, stub):
    """A URL that gives its frame count is a video served over HTTP: every frame, nothing dropped."""
    import functools
    import http.server
    import socketserver

    video = tmp_path / "clip.avi"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 20.0, (160, 120))
    for k in range(1, 13):
        vw.write(make_frame(k))
    vw.release()
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp_path))
    handler.log_message = lambda *a: None  # type: ignore[method-assign]
    with socketserver.ThreadingTCPServer(("127.0.0.1", 0), handler) as srv:
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        url = f"http://127.0.0.1:{srv.server_address[1]}/clip.avi"
        src = open_source(url)
        assert not src.live and len(src) == 12
        frames = list(src)
        srv.shutdown()
    assert len(frames) == 12
    assert [abs(int(np.median(f)) - BASE - k) <= 2 for k, f in enumerate(frames, 1)] == [True] * 12
