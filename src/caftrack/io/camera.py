"""Camera and stream sources: ``caftrack track 0`` (a camera index) and stream URLs
(``rtsp://``, ``rtsps://``, ``rtmp://``, ``http://``, ``https://``), read with ``cv2.VideoCapture``.

:func:`live_target` tells such a SOURCE from a path; :class:`CaptureSource` reads it as a
:class:`~caftrack.io.frames.FrameSource`. A source is *live* (:attr:`CaptureSource.live`) when it
does not say how many frames it has: a camera, an RTSP or MJPEG stream. A live source is read by a
grabber thread at the camera's rate into a :class:`~caftrack.io.latest_frame.LatestFrame`, and the
tracking loop gets the newest frame each time it asks: frames it had no time for are dropped
(counted in :attr:`CaptureSource.dropped`; :attr:`CaptureSource.last_gap` is the number dropped
just before the frame last yielded), it never falls behind. A URL that gives a frame count (a
video file served over HTTP) is read frame by frame like a file, nothing dropped.

The stream is the user's input; nothing else is fetched. A URL is opened with FFmpeg and open and
read timeouts (:data:`TIMEOUT_MS`), so a dead stream fails in seconds, not minutes. Messages name a
URL without its password (:func:`redacted`).

Captures are made by :func:`open_capture`, a module attribute that tests replace with a fake.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Callable, Iterator
from urllib.parse import urlsplit, urlunsplit

import cv2
import numpy as np

from ..foundation.errors import FrameError
from .frame_source import DEFAULT_FPS, FrameSource, as_frame, native_stderr_silenced
from .latest_frame import LatestFrame

#: URL schemes read as streams (through OpenCV's FFmpeg backend)
STREAM_SCHEMES = ("rtsp", "rtsps", "rtmp", "http", "https")
#: FFmpeg's open and read timeouts for a URL, milliseconds
TIMEOUT_MS = 10_000
#: the frame rates believed from a capture; anything else (0, NaN, 90000) means "not known": 30
FPS_RANGE = (1.0, 240.0)


def redacted(url: str) -> str:
    """``url`` without the password of its ``user:password@`` part (for messages and names)."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return url
    if parts.password is None:
        return url
    host = parts.hostname or ""
    netloc = f"{parts.username}:***@{host}" + (f":{parts.port}" if parts.port else "")
    return urlunsplit(parts._replace(netloc=netloc))


def live_target(text: str) -> int | str | None:
    """What ``caftrack track SOURCE`` opens with ``cv2.VideoCapture``: a camera index (SOURCE made
    of digits only: ``0``; a folder named so is ``./0``), a stream URL (returned as given), or
    ``None`` for a path (``file://`` URLs too). A URL of another scheme raises :class:`FrameError`."""
    if text.isdigit():
        return int(text)
    if "://" not in text or text.startswith("file://"):
        return None
    scheme = text.split("://", 1)[0].lower()
    if scheme not in STREAM_SCHEMES:
        schemes = ", ".join(s + "://" for s in STREAM_SCHEMES)
        raise FrameError(f"source {redacted(text)}: URL scheme {scheme!r} is not read; caftrack reads "
                         f"image folders, video files, camera indexes and {schemes} streams")
    return text


def open_capture(target: int | str) -> Any:
    """A ``cv2.VideoCapture`` of camera ``target`` (an index) or of a stream URL (FFmpeg, with
    :data:`TIMEOUT_MS` open and read timeouts). Replaced in tests by a fake with the same
    ``isOpened`` / ``read`` / ``get`` / ``release``."""
    if isinstance(target, int):
        return cv2.VideoCapture(target)
    return cv2.VideoCapture(target, cv2.CAP_FFMPEG,
                            [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, TIMEOUT_MS, cv2.CAP_PROP_READ_TIMEOUT_MSEC, TIMEOUT_MS])


def _name_of(target: int | str) -> str:
    if isinstance(target, int):
        return f"camera{target}"
    parts = urlsplit(target)
    stem = Path(parts.path).stem
    return stem or parts.hostname or "stream"


class CaptureSource(FrameSource):
    """A camera index or stream URL as a frame source (module docstring).

    Opening reads the first frame (a capture that cannot be opened or gives no frame raises
    :class:`FrameError` at once, naming the camera or URL). Iterate once: the first frame is the
    one :meth:`first_frame` returned (the frame the first box was drawn on), or else the newest;
    then, for a live source, the newest frame each time, until the stream ends, :meth:`stop` is
    called or the consumer stops; the capture is released at the end. A frame whose size differs
    from the first raises :class:`FrameError`. ``len()`` raises ``TypeError`` for a live source.
    """

    def __init__(self, target: int | str, capture_factory: Callable[[int | str], Any] | None = None) -> None:
        self.target = target
        self.display = f"camera {target}" if isinstance(target, int) else redacted(target)
        super().__init__(Path(_name_of(target)), _name_of(target))
        factory = capture_factory or open_capture
        with native_stderr_silenced():  # OpenCV's own warnings, next to our one line
            cap = factory(target)
            opened = bool(cap.isOpened())
        if not opened:
            cap.release()
            what = ("no such device, or it is in use" if isinstance(target, int)
                    else "unreachable, or not a video stream")
            raise FrameError(f"{self.display} cannot be opened ({what})")
        self._cap = cap
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if np.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1] else DEFAULT_FPS
        count = float(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0.0)
        self._len = int(count) if isinstance(target, str) and np.isfinite(count) and 0 < count < 2 ** 31 else None
        #: whether frames are dropped rather than fallen behind (no frame count: a camera, a stream)
        self.live = self._len is None
        with native_stderr_silenced():
            ok, frame = cap.read()
        if not ok or frame is None:
            cap.release()
            raise FrameError(f"{self.display} was opened but gives no frames")
        try:
            self._first = as_frame(frame, self.display)
        except BaseException:
            cap.release()
            raise
        self._pinned: np.ndarray | None = None
        self._stopping = threading.Event()
        self._slot = LatestFrame()
        self._iterated = False
        self._thread: threading.Thread | None = None
        self._grab_error: BaseException | None = None
        #: frames dropped just before the frame last yielded (0 for the first, and for non-live sources)
        self.last_gap = 0
        if self.live:
            self._thread = threading.Thread(target=self._grab, name=f"caftrack-grab-{self.name}", daemon=True)
            self._thread.start()

    # -- the grabber thread ------------------------------------------------------------------------
    def _grab(self) -> None:
        try:
            while not self._stopping.is_set():
                ok, frame = self._cap.read()
                if not ok or frame is None:
                    break
                self._slot.put(frame)
        except Exception as exc:  # cv2.error from a broken stream: the loop ends, the run says why
            self._grab_error = exc
        finally:
            self._slot.finish()

    # -- the FrameSource contract -------------------------------------------------------------------
    @property
    def dropped(self) -> int:
        """Frames the camera delivered after the first tracked frame that were never tracked."""
        return self._slot.dropped if self.live else 0

    def __len__(self) -> int:
        if self._len is None:
            raise TypeError(f"{self.display} is live: it has no number of frames")
        return self._len

    def first_frame(self) -> np.ndarray:
        """The newest frame, kept as the first one iterating yields (draw the first box on it)."""
        newest = self._slot.latest()
        self._pinned = self._first if newest is None else as_frame(newest, self.display)
        return self._pinned

    def stop(self) -> None:
        """End the iteration at the next frame (Ctrl-C, a closed window); thread-safe."""
        self._stopping.set()

    def __iter__(self) -> Iterator[np.ndarray]:
        if self._iterated:
            raise FrameError(f"{self.display} can be read only once: open it again")
        self._iterated = True
        try:
            first = self._pinned if self._pinned is not None else self.first_frame()
            self._slot.discard()  # what came while the box was drawn is not the tracker's to drop
            self.last_gap = 0
            yield first
            i = 1
            while not self._stopping.is_set():
                frame = self._next_frame()
                if frame is None:
                    break
                frame = as_frame(frame, self.display)
                self._check_shape(frame, first.shape, i, self.display)
                yield frame
                i += 1
            if self._grab_error is not None:
                raise FrameError(f"{self.display} stopped after {i} frames: {self._grab_error}".splitlines()[0])
        finally:
            self.close()

    def _next_frame(self) -> np.ndarray | None:
        if not self.live:
            ok, frame = self._cap.read()
            self.last_gap = 0
            return frame if ok else None
        got = self._slot.take(stop=self._stopping.is_set)
        if got is None:
            return None
        frame, self.last_gap = got
        return frame

    def close(self) -> None:
        """Stop the grabber and release the capture (idempotent). A grabber stuck in a read that
        does not return within the read timeout is left to die with the process."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=TIMEOUT_MS / 1000 + 1)
            if self._thread.is_alive():  # stuck in a read: leave it (and the capture) alone, once
                self._thread = None
                self._cap = None
                return
            self._thread = None
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def __repr__(self) -> str:
        return f"CaptureSource({self.display!r}, live={self.live})"


@contextlib.contextmanager
def stop_on_interrupt(source: CaptureSource):
    """While in the block, the first Ctrl-C (SIGINT) stops ``source`` (the run then ends as if the
    stream had: everything tracked is written) and a second one interrupts as usual. Only in the
    main thread (elsewhere signal handlers cannot be set; then it does nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        source.stop()
        signal.signal(signal.SIGINT, previous)
        sys.stderr.write("caftrack: stopping at the next frame (Ctrl-C again to abort)\n")

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
