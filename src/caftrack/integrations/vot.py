"""A TraX server: the VOT toolkit (``vot test``, ``vot evaluate``) drives any caftrack tracker.

``caftrack vot [--tracker NAME]`` (or ``python -m caftrack.integrations.vot``, tracker from
``$CAFTRACK_TRACKER``) speaks the TraX protocol (``vot-trax``, libtrax 4) on its standard input
and output, which is how the VOT toolkit runs ``trax`` and ``traxpython`` trackers. The tracker is
:data:`DEFAULT_TRACKER` (``caf-plus``, the recommended preset) unless one is named. It serves one
object per sequence, a **rectangle** region (a polygon is taken as its bounds), **colour** images
(sent as file paths, raw memory or encoded buffers). A ``trackers.ini`` entry::

    [caf_plus]
    label = CAF+
    protocol = trax
    command = /path/to/.venv/bin/caftrack vot --tracker caf-plus

or, with the ``traxpython`` protocol (the toolkit builds ``python -m caftrack.integrations.vot``)::

    [caf]
    label = CAF
    protocol = traxpython
    command = caftrack.integrations.vot
    python = /path/to/.venv/bin/python
    env_caftrack_tracker = caf

Boxes: TraX rectangles are ``x, y, width, height`` with ``(0, 0)`` the top-left corner of the
image, which is caftrack's 0-based box (:mod:`caftrack.foundation.boxes`): no conversion. Every
``initialize`` request builds a fresh tracker (:func:`caftrack.registry.make_tracker`, same seed),
so a VOT re-initialisation never sees the previous state, on one connection as with the toolkit's
``restart = true`` (a process per initialization). TraX 4 clients re-initialise with an empty
``initialize`` line, then one per object, then the ``frame`` line. Each reply carries the
tracker's ``confidence`` and, for CAF, its fusion weights as TraX properties.

Errors close the connection, never hang:

* a **tracker error** (an unreadable image, a box outside the frame, an exception in
  ``init``/``update``) and a **bad request** (a frame before ``initialize``, several objects, a
  mask, a special code or a NaN region, an image URL scheme other than ``file``, ``image`` and
  ``data``, a path longer than :data:`MAX_PATH`) are logged on stderr and the server quits with
  ``trax.reason`` set to the same one line (at most :data:`MAX_REASON` characters, quoting at most
  :data:`SHOWN` of the client's), exit status 1;
* a **malformed TraX message**: libtrax itself waits for the rest of a truncated ``initialize``
  message and, at end of input, spins for ever; it reads ``abc`` or ``nan,...`` as a special
  region, a mask as a wrong rectangle and fails on most other faults with the reason
  ``Unknown``. So the server does not let libtrax read the client directly. A guard thread reads
  the client's bytes, checks each line as libtrax reads it (:func:`check_line`: the grammar
  ``@@TRAX:initialize|frame|quit`` with quoted arguments and ``key=value`` properties, the number
  of arguments, each region and image) and hands libtrax only complete requests (``initialize``
  lines are held back until their ``frame`` line has arrived; a CR before the LF is dropped). A
  line that breaks the grammar, or a connection closed in the middle of a request, ends the
  input libtrax reads at a request boundary, where libtrax fails cleanly; the server then quits
  with the guard's reason (exit status 1). The guard covers the pipe transport the toolkit uses
  by default; with ``TRAX_SOCKET`` (``socket = true`` in ``trackers.ini``) libtrax reads the
  socket itself.

``--log FILE`` appends one CSV row per reply in the columns of :mod:`caftrack.io.track_log`
(``frame`` counts replies since the process started; the header is written when the file is new),
flushed as it goes, so that a run the toolkit kills still leaves its boxes.
"""

from __future__ import annotations

import base64
import binascii
import math
import os
import re
import sys
import threading
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..foundation.errors import CaftrackError
from ..io.track_log import WEIGHT_PREFIX
from ..registry import RECOMMENDED

#: environment variable naming the tracker when none is given (``env_caftrack_tracker`` in trackers.ini)
ENV_TRACKER = "CAFTRACK_TRACKER"
#: the tracker served when neither ``--tracker`` nor :data:`ENV_TRACKER` names one: the recommended
#: preset (the paper's ``caf`` is ``--tracker caf``)
DEFAULT_TRACKER = RECOMMENDED
#: the image channels the server asks for (one image argument each in a ``frame`` line)
CHANNELS = ("color",)
#: the longest TraX line the guard accepts (a memory image of a large frame fits)
MAX_LINE = 16 * 1024 * 1024
#: the initialize lines a request may hold before its frame (a toolkit sends one region, at most a
#: few; a million without a frame grew the guard's list to 439 MB, issue 29 case 22)
MAX_PENDING = 64
#: the longest image path accepted (Linux's PATH_MAX: no file system opens a longer one)
MAX_PATH = 4096
#: how many characters of the client's text a reason quotes (then an ellipsis and the length)
SHOWN = 200
#: the longest ``trax.reason`` sent
MAX_REASON = 1000

_LINE = re.compile(r'@@TRAX:([A-Za-z]+)((?: +"(?:[^"\\]|\\.)*")*) *')
_ARG = re.compile(r'"((?:[^"\\]|\\.)*)"')
_KEY = re.compile(r"[A-Za-z0-9._]*")  # libtrax's property keys (an empty one too)
_MAX_SCHEME = 16  # libtrax looks this far for a URI scheme's ':'
_MEMORY_BYTES = {"rgb": 3, "gray8": 1, "gray16": 2}  # bytes per pixel of TraX memory images
_RESET = b"@@TRAX:initialize"  # TraX 4: an initialize line without a region resets the objects


class TraxRequestError(CaftrackError):
    """A TraX request caftrack cannot serve (frame before initialize, several objects, a mask)."""


def _log(msg: str) -> None:
    print(f"caftrack vot: {msg}", file=sys.stderr, flush=True)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


# ----------------------------------------------------------------------------- the guard


class TraxLine(NamedTuple):
    """One client line: its command, positional arguments and ``key=value`` properties
    (both unescaped as libtrax reads them)."""

    command: str
    arguments: list[str]
    properties: dict[str, str]


def shown(text: str, limit: int = SHOWN) -> str:
    """``text`` quoted for a reason: at most ``limit`` characters, then an ellipsis and its length."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def _split_argument(raw: str) -> tuple[str, str | None]:
    """A quoted argument's text as libtrax reads it: ``(text, None)`` for a positional argument,
    ``(key, value)`` for a property (an unescaped ``=`` after a valid key). An ``=`` after text that
    is not a key (``data:...9k=``, base64 padding; ``file:///a=b.jpg``) is part of a positional
    argument, as libtrax reads it (measured: its server tracks such frames)."""
    key: list[str] = []
    value: list[str] | None = None
    data = False
    i = 0
    while i < len(raw):
        c = raw[i]
        if c == "\\" and i + 1 < len(raw):
            i += 1
            c = "\n" if raw[i] == "n" else raw[i]
        elif c == "=" and value is None and not data:
            k = "".join(key)
            if not _KEY.fullmatch(k):  # base64 padding of a data: or image: argument, a path with '='
                data = True  # libtrax keeps it, and the rest of the argument, as data (issue 29 case 5)
                key.append(c)
                i += 1
                continue
            value = []
            i += 1
            continue
        (key if value is None else value).append(c)
        i += 1
    return ("".join(key), None) if value is None else ("".join(key), "".join(value))


def check_line(line: bytes) -> TraxLine:
    """Parse one TraX line (without its newline; a CR before it is dropped).

    Raises :class:`ValueError` with the reason when the line breaks the grammar
    ``@@TRAX:<command> "<arg>" "<key>=<value>" ...``, names a command a client may not send or
    has the wrong number of arguments for it (TraX 4: ``initialize`` carries one region, or none
    to reset the objects; ``frame`` one image per channel, here ``color``; ``quit`` none); a
    region or image that is malformed raises :class:`ValueError` too, one caftrack does not serve
    (a mask, a URL) :class:`TraxRequestError` (:func:`check_region`, :func:`check_image`).
    """
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("a TraX line that is not UTF-8") from None
    text = text.rstrip("\r")
    m = _LINE.fullmatch(text)
    if m is None:
        raise ValueError(f"not a TraX message: {shown(text, 80)}")
    cmd = m.group(1)
    if cmd not in ("initialize", "frame", "quit"):
        raise ValueError(f"unknown TraX command {shown(cmd, 40)} (a client sends initialize, frame or quit)")
    args: list[str] = []
    props: dict[str, str] = {}
    for raw in _ARG.findall(m.group(2)):
        key, value = _split_argument(raw)
        if value is None:
            args.append(key)
        else:
            props[key] = value
    if cmd == "initialize":
        if len(args) > 1:
            raise ValueError(f"an initialize line with {len(args)} arguments: TraX 4 sends one region per line "
                             "and the image in the frame line after it (is the client older than TraX 4?)")
        if args:
            check_region(args[0])
    elif cmd == "frame":
        if len(args) != len(CHANNELS):
            raise ValueError(f"a frame line with {len(args)} images (caftrack asks for {len(CHANNELS)}: "
                             f"{', '.join(CHANNELS)})")
        for a in args:
            check_image(a)
    elif args:
        raise ValueError(f"a quit line with {len(args)} arguments (it carries only properties)")
    return TraxLine(cmd, args, props)


def check_region(text: str) -> str:
    """The kind of a TraX region (``"rectangle"``, ``"polygon"``) caftrack can track.

    Raises :class:`TraxRequestError` for a mask or a special code, whose reason names the region,
    and :class:`ValueError` for text that is no region (not 4 or an even number >= 6 numbers).
    """
    t = text.strip()
    if t.startswith("m"):
        raise TraxRequestError(f"mask region {shown(text)} is not served: caftrack takes rectangles "
                               "(x,y,w,h) and polygons (their bounds)")
    try:
        values = [float(v) for v in t.split(",")]
    except ValueError:
        raise ValueError(f"region {shown(text)} is not a list of numbers (a rectangle is x,y,w,h)") from None
    if not all(math.isfinite(v) for v in values):
        raise TraxRequestError(f"region {shown(text)} has a NaN or infinite value")
    if len(values) == 1:
        raise TraxRequestError(f"region {shown(text)} is a special code, not a region to track")
    if len(values) == 4:
        return "rectangle"
    if len(values) >= 6 and len(values) % 2 == 0:
        return "polygon"
    raise ValueError(f"region {shown(text)} has {len(values)} numbers (a rectangle has 4, a polygon an even "
                     "number from 6)")


def _uri_scheme(text: str) -> tuple[str | None, str]:
    """libtrax's URI split: a scheme of lower-case letters, ``+``, ``.``, ``-`` (at most 16
    characters) before a ``:``, else no scheme (a legacy bare path)."""
    for i, c in enumerate(text[:_MAX_SCHEME]):
        if c == ":":
            return text[:i], text[i + 1:]
        if not ("a" <= c <= "z" or c in "+.-"):
            break
    return None, text


def _base64(data: str, what: str) -> bytes:
    try:
        return base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise ValueError(f"{what} is not base64 ({exc})") from None


def check_image(text: str) -> str:
    """The kind of a TraX image argument (``"path"``, ``"memory"``, ``"buffer"``), checked as
    libtrax decodes it: ``file://PATH`` (or a bare path), ``image:W;H;FORMAT;BASE64`` (raw
    pixels: ``rgb``, ``gray8``, ``gray16``) or ``data:MIME;BASE64`` (an encoded JPEG or PNG).

    Raises :class:`ValueError` naming the problem for a malformed one, and
    :class:`TraxRequestError` for one caftrack does not read (another URL scheme, another MIME
    type, a path longer than a file system opens).
    """
    scheme, rest = _uri_scheme(text)
    if scheme is None or scheme == "file":
        path = text if scheme is None else (rest[2:] if rest.startswith("//") else rest)
        if not path:
            raise ValueError("an empty image path")
        if len(path.encode("utf-8")) > MAX_PATH:
            raise TraxRequestError(f"image path of {len(path.encode('utf-8'))} bytes, longer than the {MAX_PATH} "
                                   f"a file system opens: {shown(path)}")
        return "path"
    if scheme == "image":
        m = re.fullmatch(r"(\d+);(\d+);([^;]{0,32});(.*)", rest, re.S)
        if m is None:
            raise ValueError(f"memory image {shown(text)} is not image:WIDTH;HEIGHT;FORMAT;BASE64")
        w, h, fmt = int(m.group(1)), int(m.group(2)), m.group(3).lower()
        if fmt not in _MEMORY_BYTES:
            raise ValueError(f"memory image format {shown(m.group(3), 40)} is not one of {', '.join(_MEMORY_BYTES)}")
        if w < 1 or h < 1:
            raise ValueError(f"memory image of {w}x{h} pixels")
        want = w * h * _MEMORY_BYTES[fmt]
        n = len(_base64(m.group(4), "memory image data"))
        if n != want:
            raise ValueError(f"memory image of {w}x{h} {fmt} pixels holds {n} bytes, {want} expected")
        return "memory"
    if scheme == "data":
        mime, sep, data = rest.partition(";")
        if not sep or len(mime) > 32:
            raise ValueError(f"buffer image {shown(text)} is not data:MIME;BASE64")
        if mime.lower() not in ("image/jpeg", "image/png"):
            raise TraxRequestError(f"buffer image of type {shown(mime, 40)} (caftrack reads image/jpeg and image/png)")
        if not _base64(data, "buffer image data"):
            raise ValueError("an empty buffer image")
        return "buffer"
    raise TraxRequestError(f"image URL scheme {shown(scheme, 40)} is not served: caftrack reads file paths, "
                           f"image: (memory) and data: (buffer) images, not {shown(text)}")


class TraxGuard:
    """Reads the client's bytes from ``in_fd`` and passes libtrax only complete, well-formed
    requests through a pipe (:attr:`read_fd`, given to libtrax as ``TRAX_IN``).

    A request is a ``frame`` line, or the ``initialize`` lines of a TraX 4 initialization (an
    empty one resets the objects, one per object with its region) with the ``frame`` line that
    ends them; lines end in LF or CRLF (CR dropped). Every line is checked (:func:`check_line`).
    An initialization that does not begin with the reset line after an earlier one (as a TraX 1-3
    client or a hand-written session sends a second ``initialize``) gets it, so libtrax reads a
    re-initialization, not a new object that a one-object server could not answer.

    On a malformed or unserved line, or when the client closes the connection inside a request,
    it sets :attr:`reason` and closes the pipe at a request boundary, so libtrax's ``wait`` fails
    instead of spinning. :attr:`eof` tells a clean close (the client went away between requests);
    :attr:`last_request` is the request forwarded last, for a reason when libtrax refuses it.
    """

    def __init__(self, in_fd: int = 0):
        self.in_fd = in_fd
        self.read_fd, self._write_fd = os.pipe()
        self.reason: str | None = None
        self.eof = False
        self.lines = 0
        self._last: list[bytes] = []
        self._initialized = False
        self._thread = threading.Thread(target=self._run, name="caftrack-trax-guard", daemon=True)

    def start(self) -> "TraxGuard":
        self._thread.start()
        return self

    @property
    def last_request(self) -> str:
        """The request forwarded last, its lines quoted (each cut to 120 characters)."""
        return " | ".join(shown(ln.decode("utf-8", "replace"), 120) for ln in self._last)

    def _forward(self, lines: list[bytes]) -> None:
        self._last = lines
        data = b"".join(line + b"\n" for line in lines)
        view = memoryview(data)
        while view:
            n = os.write(self._write_fd, view)
            view = view[n:]

    def _request(self, pending: list[tuple[bytes, TraxLine]], frame: bytes) -> list[bytes]:
        """The lines of one request to forward (``pending`` initialize lines, then ``frame``)."""
        if not pending:
            return [frame]
        regions = [ln for ln, parsed in pending if parsed.arguments]
        if not regions:
            raise ValueError("an initialize request without a region")
        if len(regions) > 1:
            raise TraxRequestError(f"an initialize request with {len(regions)} regions (caftrack tracks one object)")
        lines = [ln for ln, _ in pending]
        if self._initialized and pending[0][1].arguments:
            lines.insert(0, _RESET)
        self._initialized = True
        return lines + [frame]

    def _run(self) -> None:
        buf = bytearray()
        searched = 0
        pending: list[tuple[bytes, TraxLine]] = []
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
                while True:
                    end = buf.find(b"\n", searched)
                    if end < 0:
                        searched = len(buf)
                        break
                    line = bytes(buf[:end]).rstrip(b"\r")
                    del buf[: end + 1]
                    searched = 0
                    self.lines += 1
                    if not line.strip():
                        continue
                    try:
                        parsed = check_line(line)
                        if parsed.command == "initialize":
                            if len(pending) >= MAX_PENDING:
                                raise ValueError(f"more than {MAX_PENDING} initialize lines without a frame")
                            pending.append((line, parsed))
                            continue
                        if parsed.command == "quit" and pending:
                            raise ValueError("quit inside an initialize request")
                        self._forward(self._request(pending, line) if parsed.command == "frame" else [line])
                    except TraxRequestError as exc:
                        self.reason = f"bad request (line {self.lines}): {exc}"
                        return
                    except ValueError as exc:
                        self.reason = f"malformed TraX message (line {self.lines}): {exc}"
                        return
                    pending = []
                    if parsed.command == "quit":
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
    """``--log``: one CSV row per reply (the columns of :mod:`caftrack.io.track_log`), flushed,
    appended to the file (the header only when it is new or empty), so that the processes of a
    toolkit that restarts the tracker (``restart = true``, one process per sequence) add to one
    log instead of each replacing the last one's rows."""

    def __init__(self, path: str | os.PathLike | None, names: tuple[str, ...] = ()):
        self._fh = None
        self._names = names
        if path is None:
            return
        from ..foundation.atomic import check_target
        from ..io.track_log import header_line

        p = Path(path)
        check_target(p, "--log")  # a FIFO or device would block or be appended to for ever
        p.parent.mkdir(parents=True, exist_ok=True)
        header = header_line(names)
        if p.is_file() and p.stat().st_size:
            with open(p, "rb") as raw:
                first = raw.readline(4096).decode("utf-8", "replace").replace("\r\n", "\n")
            if first != header:
                raise CaftrackError(f"--log {p} holds a log with other columns ({first.strip()[:120]}); "
                                    f"give another file")
        self._fh = open(p, "a", newline="", encoding="utf-8")
        if self._fh.tell() == 0:
            self._fh.write(header)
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


def _trax_fd(name: str, mode: int) -> int:
    """The file descriptor the environment variable ``name`` (``TRAX_IN`` / ``TRAX_OUT``) names: a
    whole number of an open descriptor readable (``os.R_OK``) or writable (``os.W_OK``) as needed,
    else a one-line :class:`CaftrackError` (a closed ``TRAX_OUT`` used to lose every reply and exit 0)."""
    import fcntl

    text = os.environ[name].strip()
    if not text.isdecimal():
        raise CaftrackError(f"{name}={os.environ[name]!r} is not a file descriptor number")
    fd = int(text)
    try:
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
    except OSError:
        raise CaftrackError(f"{name}={fd} is not an open file descriptor") from None
    access = flags & os.O_ACCMODE
    if (mode == os.R_OK and access == os.O_WRONLY) or (mode == os.W_OK and access == os.O_RDONLY):
        raise CaftrackError(f"{name}={fd} is open only for {'writing' if access == os.O_WRONLY else 'reading'}")
    return fd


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
    error (the reason is logged on stderr and sent as ``trax.reason``). A bad tracker name, a
    ``threads`` below 1 or a missing ``vot-trax`` raises :class:`CaftrackError` before the
    handshake.
    """
    from ..foundation.interface import TrackResult
    from ..registry import make_tracker, parse

    spec = parse(tracker)  # an unknown name fails here, as one line, before any TraX traffic
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise CaftrackError(f"threads must be a whole number >= 1 (or None for torch's default), got {threads!r}")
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
            in_fd = _trax_fd("TRAX_IN", os.R_OK)
        if os.environ.get("TRAX_OUT"):
            out_fd = _trax_fd("TRAX_OUT", os.W_OK)
        guard = TraxGuard(in_fd)
        os.environ["TRAX_IN"] = str(guard.read_fd)
        os.environ["TRAX_OUT"] = str(out_fd)
    real_stdout = sys.stdout
    sys.stdout = sys.stderr  # a stray print must not corrupt the TraX stream on fd 1
    server = None
    try:
        server = trax.Server(
            [trax.Region.RECTANGLE], [trax.Image.PATH, trax.Image.MEMORY, trax.Image.BUFFER], list(CHANNELS),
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
                if guard is not None and guard.last_request:
                    return _close(server, f"malformed TraX message: libtrax refused the request "
                                          f"{guard.last_request} ({_one_line(exc)})")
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
                    if req.objects:  # only over a socket: the guard turns a second initialize into a reset
                        raise TraxRequestError("new objects in a frame request (caftrack tracks one object; "
                                               "a TraX 4 client re-initialises with an empty initialize line first)")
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
    """Log ``reason`` (one line, at most :data:`MAX_REASON` characters), quit the session with it
    as ``trax.reason``, return exit status 1."""
    reason = _one_line(reason)
    if len(reason) > MAX_REASON:
        reason = reason[: MAX_REASON - 3] + "..."
    _log(f"closing the connection: {reason}")
    _quit(server, reason)
    return 1


def main(argv: list[str] | None = None) -> int:
    """``python -m caftrack.integrations.vot [--tracker NAME] [--seed N] [--threads N] [--log CSV]``:
    what the VOT toolkit's ``traxpython`` protocol runs; the same server and options as ``caftrack
    vot`` (:mod:`caftrack.cli.vot`), parsed here with the standard library so that the protocol's
    entry point does not reach up into the CLI."""
    import argparse
    import os

    def at_least_one(text: str) -> int:
        value = int(text)
        if value < 1:
            raise argparse.ArgumentTypeError(f"{value} is not >= 1")
        return value

    parser = argparse.ArgumentParser(prog="python -m caftrack.integrations.vot",
                                     description="Serve a caftrack tracker over TraX (see caftrack vot --help).")
    parser.add_argument("--tracker", default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=at_least_one, default=None)
    parser.add_argument("--log", type=Path, default=None)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    name = args.tracker or os.environ.get(ENV_TRACKER) or DEFAULT_TRACKER
    try:
        return serve(name, seed=args.seed, threads=args.threads, log=args.log)
    except CaftrackError as exc:  # one line and exit 2, as the CLI's
        print(f"caftrack: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover - exercised through the VOT toolkit in tests
    sys.exit(main())
