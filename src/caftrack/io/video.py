"""Annotated output video: tracked box, ground truth, frame number and the fusion weights.

Frames are ``uint8`` gray ``(H, W)`` or **BGR** ``(H, W, 3)``; gray frames are written as BGR.
Boxes are the library's 0-based ``(x, y, w, h)``: a box covers pixels ``x .. x+w-1`` and
``y .. y+h-1``, and that is the rectangle drawn. Colours (BGR): tracked box red, ground truth
green; one fusion-weight bar per classifier in the colours of :mod:`caftrack.io.classifier_style`
(the gray-image model light gray here, since Fig. 7's black would vanish on a dark frame).

The frames go into a hidden ``.<name>.partial<suffix>`` beside the target (``.cardark.mp4.partial.mp4``:
OpenCV picks the container from the suffix) and :meth:`AnnotatedVideoWriter.close` moves it onto the
target once at least one frame was written, so an existing video is replaced only by a run that
wrote a frame, and a killed run leaves the old video as it was (and its own frames in the
partial file).

Usage::

    with AnnotatedVideoWriter("out.mp4", fps=30, frame_size=(360, 240)) as vw:
        vw.write(frame, box, gt_box=gt, frame_number=1, weights={"gray": .5, "gradient": .5})
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import cv2
import numpy as np

from ..foundation.atomic import check_target, clear_link
from ..foundation.errors import FrameError, OutputError
from ..foundation.native_stderr import captured_stderr
from .classifier_style import style

#: file suffix -> fourcc
FOURCCS = {".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".avi": "MJPG"}

TRACK_COLOR = (0, 0, 255)  # red
GT_COLOR = (0, 200, 0)  # green
TEXT_COLOR = (255, 255, 255)


def _finite(v) -> bool:
    try:
        return v is not None and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def _rect(img: np.ndarray, box: Sequence[float] | None, color, thickness: int = 2) -> None:
    if box is None or not all(_finite(v) for v in box):
        return
    x, y, w, h = (float(v) for v in box)
    if w <= 0 or h <= 0:
        return
    p1 = (int(round(x)), int(round(y)))
    p2 = (int(round(x + w - 1)), int(round(y + h - 1)))
    cv2.rectangle(img, p1, p2, color, thickness, lineType=cv2.LINE_AA)


def _panel(img: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> None:
    """Darken a rectangle so that text and bars on it read on any frame."""
    h, w = img.shape[:2]
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 > x0 and y1 > y0:
        img[y0:y1, x0:x1] = (img[y0:y1, x0:x1].astype(np.uint16) * 3 // 10).astype(np.uint8)


def _text(img: np.ndarray, text: str, org: tuple[int, int], color=TEXT_COLOR, scale: float = 0.45) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, 1, cv2.LINE_AA)


class AnnotatedVideoWriter:
    """Write annotated frames to ``path`` (``.mp4/.m4v/.mov`` -> 'mp4v', ``.avi`` -> 'MJPG').

    ``frame_size`` is ``(width, height)`` (OpenCV's order, not numpy's ``(H, W)``). Opening a
    writer that OpenCV cannot open, an unknown suffix, or writing a frame of another size
    raises :class:`FrameError`. Use as a context manager (closes on errors too, so the frames
    written so far make a playable file); ``frames_written`` counts them. Frames are written to
    :attr:`partial` (``.<name>.partial<suffix>`` beside ``path``); :meth:`close` moves it onto
    ``path`` when a frame was written and removes it otherwise, leaving an existing ``path`` alone.
    """

    def __init__(self, path: str | Path, fps: float, frame_size: tuple[int, int]) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in FOURCCS:
            raise FrameError(
                f"video {self.path}: unsupported suffix {suffix or '(none)'!r}, use one of {', '.join(sorted(FOURCCS))}"
            )
        w, h = (int(v) for v in frame_size)
        if w <= 0 or h <= 0:
            raise FrameError(f"video {self.path}: bad frame size {w}x{h}")
        fps = float(fps) if _finite(fps) and float(fps) > 0 else 30.0
        self.fps = fps
        self.frame_size = (w, h)
        self.frames_written = 0
        #: whether :meth:`close` moved the frames onto :attr:`path`
        self.committed = False
        #: a frame FFmpeg could not write: :meth:`close` keeps the partial file and the target
        self._failed = False
        #: where the frames go until :meth:`close` (same suffix: OpenCV picks the container by it)
        self.partial = self.path.with_name(f".{self.path.name}.partial{self.path.suffix}")
        self._writer: cv2.VideoWriter | None = None
        if self.path.is_dir():
            raise FrameError(f"video {self.path} cannot be written: it is a folder")
        check_target(self.path, "video")  # a device or FIFO is refused, never replaced
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            clear_link(self.partial, f"video {self.path}")  # OpenCV must not write through a planted link
        except OSError as exc:
            raise FrameError(f"video {self.path} cannot be opened for writing: {exc.strerror or exc}") from None
        writer = cv2.VideoWriter(str(self.partial), cv2.VideoWriter.fourcc(*FOURCCS[suffix]), fps, (w, h), True)
        if not writer.isOpened():
            writer.release()
            self.partial.unlink(missing_ok=True)
            raise FrameError(f"video {self.path} cannot be opened for writing (fourcc {FOURCCS[suffix]})")
        self._writer = writer

    def annotate(
        self,
        frame: np.ndarray,
        box: Sequence[float] | None = None,
        gt_box: Sequence[float] | None = None,
        frame_number: int | None = None,
        weights: Mapping[str, float] | None = None,
    ) -> np.ndarray:
        """Return a BGR copy of ``frame`` with the overlays drawn (see :meth:`write`)."""
        if frame.ndim == 2:
            img = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        elif frame.ndim == 3 and frame.shape[2] == 3:
            img = frame.copy()
        else:
            raise FrameError(f"video {self.path}: cannot write a frame of shape {frame.shape}")
        _rect(img, gt_box, GT_COLOR, 1)
        _rect(img, box, TRACK_COLOR, 2)
        if frame_number is not None:
            _panel(img, 0, 0, 56, 22)
            _text(img, f"#{int(frame_number):04d}", (5, 16))
        # fusion weights: text + one bar per classifier that has a weight, bottom-left
        H = img.shape[0]
        bar_len = 60
        bars = [(style(name, k).short, float(wv), style(name, k).bar)
                for k, (name, wv) in enumerate((weights or {}).items()) if wv is not None and _finite(wv)]
        if bars:
            _panel(img, 0, H - 4 - 14 * len(bars), 80 + bar_len + 6, H)
        for k, (label, wv, color) in enumerate(bars):
            y = H - 12 - 14 * (len(bars) - 1 - k)
            _text(img, f"{label} {wv:.2f}", (5, y + 8), color, 0.4)
            x0 = 80
            fill = int(round(bar_len * min(max(wv, 0.0), 1.0)))
            if fill > 0:
                cv2.rectangle(img, (x0, y), (x0 + fill, y + 8), color, -1)
            cv2.rectangle(img, (x0, y), (x0 + bar_len, y + 8), (255, 255, 255), 1)
        return img

    def write(
        self,
        frame: np.ndarray,
        box: Sequence[float] | None = None,
        gt_box: Sequence[float] | None = None,
        frame_number: int | None = None,
        weights: Mapping[str, float] | None = None,
    ) -> None:
        """Draw and write one frame.

        ``box``/``gt_box``: 0-based ``(x, y, w, h)`` or ``None``; ``frame_number``: shown as
        ``#0001`` (1-based by convention); ``weights``: classifier name -> CAF's a_j in [0, 1],
        one bar each in the tracker's order (:mod:`caftrack.io.classifier_style`), skipped when
        NaN (e.g. the first frame).
        """
        if self._writer is None:
            raise FrameError(f"video {self.path} is already closed")
        h, w = frame.shape[:2]
        if (w, h) != self.frame_size:
            raise FrameError(
                f"video {self.path}: frame {self.frames_written + 1} is {w}x{h}, "
                f"the video is {self.frame_size[0]}x{self.frame_size[1]}"
            )
        image = self.annotate(frame, box, gt_box, frame_number, weights)
        with captured_stderr() as said:  # OpenCV's FFmpeg writer reports a failed write only there
            self._writer.write(image)
        if b"Failed to write" in said[0] or b"ould not write" in said[0]:
            self._failed = True
            first = said[0].decode("utf-8", "replace").strip().splitlines()[0].split("FFmpeg:")[-1].strip()
            raise OutputError(f"video {self.path}: frame {self.frames_written + 1} could not be written (FFmpeg: "
                              f"{first}); the {self.frames_written} frames before are in {self.partial}")
        self.frames_written += 1

    def close(self) -> None:
        """Finish the file: move :attr:`partial` onto :attr:`path` if a frame was written (an
        :class:`OutputError` naming the partial file if that fails), else remove it. Idempotent."""
        if self._writer is None:
            return
        self._writer.release()
        self._writer = None
        if self._failed:  # a frame was lost: the partial file stays, the target too
            return
        if not self.frames_written:
            self.partial.unlink(missing_ok=True)
            return
        try:
            os.chmod(self.partial, 0o644)
            os.replace(self.partial, self.path)
            self.committed = True
        except OSError as exc:
            kept = f"; its {self.frames_written} frames are in {self.partial}" if self.partial.exists() else ""
            raise OutputError(f"video {self.path} cannot be written ({exc.strerror or exc}){kept}") from None

    def release(self) -> None:
        """Finish the partial file and leave it where it is, the target untouched (an interrupted
        run whose target already exists: the old video is kept)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> "AnnotatedVideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - safety net: release, keep the partial file
        try:
            if self._writer is not None:
                self._writer.release()
                self._writer = None
        except Exception:
            pass
