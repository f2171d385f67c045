"""Annotated output video: tracked box, ground truth, frame number and the fusion weights.

Frames are ``uint8`` gray ``(H, W)`` or **BGR** ``(H, W, 3)``; gray frames are written as BGR.
Boxes are the library's 0-based ``(x, y, w, h)``. What is drawn (tracked box red, ground truth
green, one fusion-weight bar per classifier) is :func:`caftrack.io.overlay.draw_track`, shared with
the live window.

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

import os
from pathlib import Path
from typing import Mapping, Sequence

import cv2
import numpy as np

from ..foundation.atomic import check_target, clear_link
from ..foundation.errors import FrameError, OutputError
from ..foundation.native_stderr import captured_stderr
from .overlay import GT_COLOR, TRACK_COLOR, draw_track, finite

__all__ = ["AnnotatedVideoWriter", "FOURCCS", "GT_COLOR", "TRACK_COLOR"]

#: file suffix -> fourcc
FOURCCS = {".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".avi": "MJPG"}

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
        fps = float(fps) if finite(fps) and float(fps) > 0 else 30.0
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
        """Return a BGR copy of ``frame`` with the overlays drawn (see :meth:`write`;
        :func:`caftrack.io.overlay.draw_track`)."""
        return draw_track(frame, box, gt_box, frame_number, weights, where=f"video {self.path}")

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
