"""A TraX server: the VOT toolkit (``vot test``, ``vot evaluate``) drives any caftrack tracker.

``caftrack vot --tracker NAME`` (or ``python -m caftrack.integrations.vot``, tracker from
``$CAFTRACK_TRACKER``) speaks the TraX protocol (``vot-trax``, libtrax 4) on its standard input
and output, which is how the VOT toolkit runs ``trax`` and ``traxpython`` trackers. It serves one
object per sequence, a **rectangle** region, **colour** images (sent as file paths, raw memory or
encoded buffers). A ``trackers.ini`` entry::

    [caf]
    label = CAF
    protocol = trax
    command = /path/to/.venv/bin/caftrack vot --tracker caf

or, with the ``traxpython`` protocol (the toolkit builds ``python -m caftrack.integrations.vot``)::

    [caf_plus]
    label = CAF+
    protocol = traxpython
    command = caftrack.integrations.vot
    python = /path/to/.venv/bin/python
    env_caftrack_tracker = caf-plus

Boxes: TraX rectangles are ``x, y, width, height`` with ``(0, 0)`` the top-left corner of the
image, which is caftrack's 0-based box (:mod:`caftrack.boxes`): no conversion. Every
``initialize`` request builds a fresh tracker (:func:`caftrack.registry.make_tracker`, same seed),
so a VOT re-initialisation never sees the previous state. Each reply carries the tracker's
``confidence`` and, for CAF, its fusion weights as TraX properties.

Errors close the connection, never hang:

* a **tracker error** (an unreadable image, a box outside the frame, an exception in
  ``init``/``update``) and a **bad request** (a frame before ``initialize``, several objects, a
  mask region) are logged on stderr and the server quits with ``trax.reason`` set to the same
  one line, exit status 1;
* a **malformed TraX message**: libtrax itself waits for the rest of a truncated ``initialize``
  message and, at end of input, spins for ever, so the server does not let libtrax read the
  client directly. A guard thread reads the client's bytes, checks each line against the TraX
  grammar (``@@TRAX:initialize|frame|quit`` followed by quoted arguments) and hands libtrax only
  complete requests (an ``initialize`` line is held back until its ``frame`` line has arrived).
  A line that breaks the grammar, or a connection closed in the middle of a request, ends the
  input libtrax reads at a request boundary, where libtrax fails cleanly; the server then quits
  with the guard's reason (exit status 1). The guard covers the pipe transport the toolkit uses
  by default; with ``TRAX_SOCKET`` (``socket = true`` in ``trackers.ini``) libtrax reads the
  socket itself.

``--log FILE`` appends one CSV row per reply in the columns of :mod:`caftrack.io.track_log`
(``frame`` counts replies since the connection opened), flushed as it goes, so that a run the
toolkit kills still leaves its boxes.
"""

from __future__ import annotations

import math
import os
import re
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..foundation.errors import CaftrackError
from ..io.track_log import WEIGHT_PREFIX

#: environment variable naming the tracker when none is given (``env_caftrack_tracker`` in trackers.ini)
ENV_TRACKER = "CAFTRACK_TRACKER"
#: the longest TraX line the guard accepts (a mask region of a large frame fits)
MAX_LINE = 16 * 1024 * 1024

_LINE = re.compile(r'@@TRAX:([A-Za-z]+)((?: +"(?:[^"\\]|\\.)*")*) *')
_ARG = re.compile(r'"((?:[^"\\]|\\.)*)"')


class TraxRequestError(CaftrackError):
    """A TraX request caftrack cannot serve (frame before initialize, several objects, a mask)."""


def _log(msg: str) -> None:
    print(f"caftrack vot: {msg}", file=sys.stderr, flush=True)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


# ----------------------------------------------------------------------------- the guard


def check_line(line: bytes) -> tuple[str, list[str]]:
    """Parse one TraX line (without its newline): ``(command, arguments)``.

    Raises :class:`ValueError` with the reason when the line breaks the grammar
    ``@@TRAX:<command> "<arg>" "<arg>" ...`` or names a command a client may not send.
    """
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("a TraX line that is not UTF-8") from None
    text = text.rstrip("\r")
    m = _LINE.fullmatch(text)
    if m is None:
        shown = text if len(text) <= 80 else text[:77] + "..."
        raise ValueError(f"not a TraX message: {shown!r}")
    cmd = m.group(1)
    args = _ARG.findall(m.group(2))
    if cmd not in ("initialize", "frame", "quit"):
        raise ValueError(f"unknown TraX command {cmd!r} (a client sends initialize, frame or quit)")
    if cmd == "initialize" and not args:
        raise ValueError("TraX initialize without a region")
    if cmd == "frame" and not args:
        raise ValueError("TraX frame without an image")
    return cmd, args


class TraxGuard:
    """Reads the client's bytes from ``in_fd`` and passes libtrax only complete, well-formed
    requests through a pipe (:attr:`read_fd`, given to libtrax as ``TRAX_IN``).

    On a malformed line, or when the client closes the connection inside a request, it sets
    :attr:`reason` and closes the pipe at a request boundary, so libtrax's ``wait`` fails
    instead of spinning. :attr:`eof` tells a clean close (the client went away between requests).
    """

    def __init__(self, in_fd: int = 0):
        self.in_fd = in_fd
        self.read_fd, self._write_fd = os.pipe()
        self.reason: str | None = None
        self.eof = False
        self.lines = 0
        self._thread = threading.Thread(target=self._run, name="caftrack-trax-guard", daemon=True)

    def start(self) -> "TraxGuard":
        self._thread.start()
        return self

    def _forward(self, lines: list[bytes]) -> None:
        data = b"".join(line + b"\n" for line in lines)
        view = memoryview(data)
        while view:
            n = os.write(self._write_fd, view)
            view = view[n:]

    def _run(self) -> None:
        buf = b""
        pending: list[bytes] = []
        try:
            while True:
                chunk = os.read(self.in_fd, 65536)
                if not chunk:
                    if pending or buf.strip():
                        self.reason = ("malformed TraX message: the client closed the connection in the middle "
                                       "of a request")
                    else:
                        self.eof = True
                    return
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    self.lines += 1
                    if not line.strip():
                        continue
                    try:
                        cmd, _ = check_line(line)
                    except ValueError as exc:
                        self.reason = f"malformed TraX message (line {self.lines}): {exc}"
                        return
                    if cmd == "initialize":
                        pending.append(line)
                        continue
                    if cmd == "quit" and pending:
                        self.reason = f"malformed TraX message (line {self.lines}): quit inside an initialize request"
                        return
                    self._forward(pending + [line])
                    pending = []
                    if cmd == "quit":
                        return
                if len(buf) > MAX_LINE:
                    self.reason = f"malformed TraX message: a line longer than {MAX_LINE} bytes"
                    return
        except OSError as exc:
            self.reason = f"cannot read the TraX connection: {exc.strerror or exc}"
        finally:
            try:
                os.close(self._write_fd)
            except OSError:
                pass

    def close(self) -> None:
        try:
            os.close(self.read_fd)
        except OSError:
            pass


# ----------------------------------------------------------------------------- requests


def region_box(region) -> tuple[float, float, float, float]:
    """A TraX region as a 0-based ``(x, y, w, h)``: a rectangle as is, a polygon's bounds."""
    import trax

    if isinstance(region, trax.Rectangle):
        x, y, w, h = (float(v) for v in region.bounds())
        return (x, y, w, h)
    if isinstance(region, trax.Polygon):
        pts = np.array([region.get(i) for i in range(region.size())], dtype=float)
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
        return (float(x0), float(y0), float(x1 - x0), float(y1 - y0))
    kind = getattr(region, "type", None)
    raise TraxRequestError(f"unsupported region {kind or type(region).__name__} (caftrack takes rectangles)")


def request_frame(images: dict) -> np.ndarray:
    """The colour image of a request as a ``uint8`` BGR ``(H, W, 3)`` array."""
    import cv2
    import trax

    from ..foundation.images import decode_image
    from ..io.frames import as_frame, read_image

    img = (images or {}).get("color")
    if img is None:
        raise TraxRequestError(f"the request has no colour image (channels: {', '.join(images or {}) or 'none'})")
    if isinstance(img, trax.FileImage):
        arr = read_image(img.path())
    elif isinstance(img, trax.MemoryImage):
        arr = as_frame(img.array(), "TraX memory image")
        if arr.ndim == 3:
            arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)  # TraX memory images are RGB
    elif isinstance(img, trax.BufferImage):
        arr = decode_image(bytes(img.buffer()), "TraX buffer image", cv2.IMREAD_COLOR)
    else:
        raise TraxRequestError(f"unsupported image {type(img).__name__} (caftrack takes path, memory or buffer)")
    if arr.ndim == 2:
        arr = cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(arr)


def reply_properties(result) -> dict[str, Any]:
    """TraX properties of a reply: ``confidence`` and CAF's fusion weights where known."""
    props: dict[str, Any] = {}
    conf = float(getattr(result, "confidence", float("nan")))
    if math.isfinite(conf):
        props["confidence"] = f"{conf:.6g}"
    for key, v in (result.info or {}).items():
        if key.startswith(WEIGHT_PREFIX) and v is not None and math.isfinite(float(v)):
            props[f"caftrack.{key}"] = f"{float(v):.6g}"
    return props


class _FrameLog:
    """``--log``: one CSV row per reply (the columns of :mod:`caftrack.io.track_log`), flushed."""

    def __init__(self, path: str | os.PathLike | None, names: tuple[str, ...] = ()):
        self._fh = None
        self._names = names
        if path is None:
            return
        from ..io.track_log import header_line

        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(p, "w", newline="", encoding="utf-8")
        self._fh.write(header_line(names))
        self._fh.flush()

    def write(self, frame: int, result, seconds: float) -> None:
        if self._fh is None:
            return
        from ..io.track_log import format_log_line, row_from_result

        self._fh.write(format_log_line(row_from_result(frame, result, seconds), self._names))
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


# ----------------------------------------------------------------------------- the server


def serve(
    tracker: str,
    seed: int = 0,
    threads: int | None = None,
    log: str | os.PathLike | None = None,
    in_fd: int = 0,
    out_fd: int = 1,
) -> int:
    """Serve ``tracker`` (a registry name or variant) over TraX until the client quits.

    Returns the exit status: 0 when the client quit, 1 when the connection was closed for an
    error (the reason is logged on stderr and sent as ``trax.reason``). A bad tracker name or a
    missing ``vot-trax`` raises :class:`CaftrackError` before the handshake.
    """
    from ..foundation.interface import TrackResult
    from ..registry import make_tracker, parse

    spec = parse(tracker)  # an unknown name fails here, as one line, before any TraX traffic
    try:
        import trax
    except ImportError as exc:
        raise CaftrackError(f"caftrack vot needs vot-trax ({exc}); pip install 'caftrack[toolkits]'") from None

    # build the first tracker now: torch and the weights load before the handshake, and a broken
    # install fails here with its message rather than in the middle of a session
    current = make_tracker(spec.name, seed=seed, threads=threads)
    frame_log = _FrameLog(log, tuple(current.classifier_names))
    fresh = True

    guard = None
    saved_env = {k: os.environ.get(k) for k in ("TRAX_IN", "TRAX_OUT")}
    if not os.environ.get("TRAX_SOCKET"):
        if os.environ.get("TRAX_IN"):
            in_fd = int(os.environ["TRAX_IN"])
        if os.environ.get("TRAX_OUT"):
            out_fd = int(os.environ["TRAX_OUT"])
        guard = TraxGuard(in_fd)
        os.environ["TRAX_IN"] = str(guard.read_fd)
        os.environ["TRAX_OUT"] = str(out_fd)
    real_stdout = sys.stdout
    sys.stdout = sys.stderr  # a stray print must not corrupt the TraX stream on fd 1
    server = None
    try:
        server = trax.Server(
            [trax.Region.RECTANGLE], [trax.Image.PATH, trax.Image.MEMORY, trax.Image.BUFFER], ["color"],
            tracker_name=spec.name, tracker_description=spec.entry.description, tracker_family="caftrack",
            metadata={"caftrack.tracker": spec.name, "caftrack.seed": str(seed)},
        )
        if guard is not None:
            guard.start()
        _log(f"serving {spec.name} (seed {seed}) over TraX")
        n = 0
        initialized = False
        while True:
            try:
                req = server.wait()
            except trax.TraxException as exc:
                if guard is not None and guard.reason:
                    return _close(server, guard.reason)
                if guard is not None and guard.eof:
                    return _close(server, "the client closed the connection without quit")
                return _close(server, f"malformed TraX message: {_one_line(exc)}")
            if req.type == trax.TraxStatus.QUIT:
                _log(f"client quit after {n} frames")
                _quit(server, None)
                return 0
            n += 1
            try:
                if req.type == trax.TraxStatus.INITIALIZE:
                    if len(req.objects or []) != 1:
                        raise TraxRequestError(f"caftrack tracks one object, the client sent {len(req.objects or [])}")
                    box = region_box(req.objects[0][0])
                    frame = request_frame(req.image)
                    if not fresh:
                        current = make_tracker(spec.name, seed=seed, threads=threads)
                    fresh = False
                    t0 = time.perf_counter()
                    current.init(frame, box)
                    result = TrackResult(box=box)
                    initialized = True
                elif req.type == trax.TraxStatus.FRAME:
                    if not initialized:
                        raise TraxRequestError("a frame before initialize")
                    if req.objects:
                        raise TraxRequestError("new objects in a frame request (caftrack tracks one object)")
                    frame = request_frame(req.image)
                    t0 = time.perf_counter()
                    result = current.update(frame)
                else:  # pragma: no cover - libtrax returns only the statuses above
                    raise TraxRequestError(f"unexpected TraX request {req.type}")
                seconds = time.perf_counter() - t0
                x, y, w, h = (float(v) for v in result.box)
            except Exception as exc:  # noqa: BLE001 - every failure closes the session with its reason
                what = "bad request" if isinstance(exc, TraxRequestError) else "tracker error"
                return _close(server, f"{what} on frame {n}: {exc.__class__.__name__}: {_one_line(exc)}")
            frame_log.write(n, result, seconds)
            try:
                server.status([(trax.Rectangle.create(x, y, w, h), reply_properties(result))])
            except trax.TraxException as exc:
                return _close(server, f"cannot send the reply to frame {n}: {_one_line(exc)}")
    finally:
        sys.stdout = real_stdout
        frame_log.close()
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if guard is not None:
            guard.close()


def _quit(server, reason: str | None) -> None:
    try:
        server.quit(reason=reason)
    except Exception:  # noqa: BLE001 - the client may be gone; nothing more to tell it
        pass


def _close(server, reason: str) -> int:
    """Log ``reason``, quit the session with it as ``trax.reason``, return exit status 1."""
    _log(f"closing the connection: {reason}")
    _quit(server, reason)
    return 1


def main(argv: list[str] | None = None) -> int:
    """``python -m caftrack.integrations.vot [--tracker NAME] ...``: the ``caftrack vot`` command."""
    from ..cli import main as cli_main

    return cli_main(["vot", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":  # pragma: no cover - exercised through the VOT toolkit in tests
    sys.exit(main())
