"""Fakes for the live-source tests: captures that stand where ``cv2.VideoCapture`` is made
(:func:`caftrack.io.camera.open_capture`), a stand-in tracker, an MJPEG stream served over local HTTP.

Frame ``k`` (1-based) of a fake capture is a uniform gray image of value ``BASE + k``, so a tracker
(or a test) can tell which camera frame it got: :func:`frame_number`.
"""

from __future__ import annotations

import http.server
import socketserver
import threading
import time

import cv2
import numpy as np

from caftrack.foundation.interface import Tracker, TrackResult

#: frame k's gray value is BASE + k
BASE = 100
SIZE = (120, 160)  # (H, W)


def make_frame(k: int, size=SIZE) -> np.ndarray:
    return np.full((*size, 3), BASE + k, np.uint8)


def frame_number(frame: np.ndarray) -> int:
    return int(frame[0, 0, 0]) - BASE


class GatedCapture:
    """A camera whose frame ``k`` can be read only once the test released it (:meth:`release_up_to`):
    which frames the tracker gets, and which are dropped, is then decided by the order of events
    alone, not by timing. Ends (``read`` -> False) after ``n`` frames; frame 1 is released at once."""

    def __init__(self, n: int, fps: float = 25.0, size=SIZE, opened: bool = True, first_ok: bool = True):
        self.n, self.fps, self.size, self.opened, self.first_ok = n, fps, size, opened, first_ok
        self.cond = threading.Condition()
        self.released = 1
        self.reads_started = 0
        self.closed = False
        self.release_calls = 0
        self.resize_at: int | None = None  # frame number from which frames are another size

    def isOpened(self):
        return self.opened

    def get(self, prop):
        return {cv2.CAP_PROP_FPS: self.fps, cv2.CAP_PROP_FRAME_COUNT: -1.0}.get(prop, 0.0)

    def read(self):
        with self.cond:
            self.reads_started += 1
            k = self.reads_started
            self.cond.notify_all()
            if k > self.n or (k == 1 and not self.first_ok):
                return False, None
            while self.released < k and not self.closed:
                self.cond.wait(0.05)
            if self.closed:
                return False, None
        size = self.size if self.resize_at is None or k < self.resize_at else (self.size[0] + 2, self.size[1])
        return True, make_frame(k, size)

    def release_up_to(self, k: int, wait: bool = True) -> None:
        """Let frames up to ``k`` be read and, with ``wait``, wait until the grabber has stored them
        all (it has started reading the frame after: stored the one before)."""
        with self.cond:
            self.released = max(self.released, min(k, self.n))
            self.cond.notify_all()
            while wait and self.reads_started < self.released + 1 and not self.closed:
                self.cond.wait(0.05)

    def release(self):
        with self.cond:
            self.closed = True
            self.release_calls += 1
            self.cond.notify_all()


class PacedCapture(GatedCapture):
    """A camera that delivers its ``n`` frames one every ``pause`` seconds, ungated (the pause only
    keeps the grabber from spinning; nothing is asserted about time)."""

    def __init__(self, n: int, pause: float = 0.005, **kw):
        super().__init__(n, **kw)
        self.pause = pause

    def read(self):
        with self.cond:
            self.reads_started += 1
            k = self.reads_started
        if k > self.n or self.closed:
            return False, None
        if k > 1:
            time.sleep(self.pause)
        return True, make_frame(k, self.size)


class LiveStub(Tracker):
    """Reports the camera frame it got as the box's x (``x = frame number``); fixed fusion weights;
    present on even frames, absent on odd ones. Before returning it calls ``LiveStub.hook(frame
    number)`` if set (a test releases frames of a :class:`GatedCapture` there, or takes a screenshot)."""

    name = "live-stub"
    classifier_names = ("gray", "gradient")
    hook = None
    made: list = []

    def __init__(self, name="caf", **overrides):
        self.seen: list[int] = []
        self.init_box = None
        LiveStub.made.append(self)

    def _box(self, k):
        x, y, w, h = self.init_box
        return (float(k), y, w, h)

    def init(self, frame, box):
        self.init_box = tuple(float(v) for v in box)
        k = frame_number(frame)
        self.seen.append(k)
        if LiveStub.hook is not None:
            LiveStub.hook(k)

    def update(self, frame):
        k = frame_number(frame)
        self.seen.append(k)
        if LiveStub.hook is not None:
            LiveStub.hook(k)
        return TrackResult(self._box(k), 0.9, {"weight_gray": 0.25, "weight_gradient": 0.75}, present=k % 2 == 0)


class MJPEGServer:
    """An MJPEG stream (``multipart/x-mixed-replace``, what IP cameras serve) of ``n`` frames over
    local HTTP, at ``url``; use as a context manager."""

    def __init__(self, n: int, pause: float = 0.01, size=SIZE):
        frames = [cv2.imencode(".jpg", make_frame(k, size))[1].tobytes() for k in range(1, n + 1)]

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_GET(self):
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                try:
                    for jpg in frames:
                        self.wfile.write(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n"
                                         % len(jpg) + jpg + b"\r\n")
                        time.sleep(pause)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/video.mjpg"
        self.n = n

    def __enter__(self):
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()
