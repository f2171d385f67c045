"""The frame-source contract (:class:`FrameSource`) and what every source shares: the frame
format (:func:`as_frame`), the size text of messages, FFmpeg's stderr silenced while a capture opens.

Its own module so that the sources built on it (:mod:`caftrack.io.frames`: folders and files;
:mod:`caftrack.io.camera`: cameras and streams) import it without importing each other.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..foundation.boxes import Box, as_box
from ..foundation.errors import FrameError

#: frames per second assumed for image folders
DEFAULT_FPS = 30.0


def shape_text(shape: tuple[int, ...]) -> str:
    """``(240, 360)`` -> ``360x240``; ``(240, 360, 3)`` -> ``360x240x3`` (width first)."""
    text = f"{shape[1]}x{shape[0]}"
    return text + (f"x{shape[2]}" if len(shape) == 3 else "")


def as_frame(img: np.ndarray, name: str) -> np.ndarray:
    """A decoded image as a frame: ``uint8`` ``(H, W)`` or ``(H, W, 3)``, channels in the order given.

    16-bit values are scaled to 8 bits, a single channel is squeezed and a fourth (alpha)
    channel dropped; other pixel types or channel counts raise :class:`FrameError` naming ``name``.
    """
    if img.dtype == np.uint16:
        img = (img // 257).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise FrameError(f"image {name} has unsupported pixel type {img.dtype}")
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
        elif img.shape[2] != 3:
            raise FrameError(f"image {name} has {img.shape[2]} channels")
    return np.ascontiguousarray(img)


@contextlib.contextmanager
def native_stderr_silenced():
    """Point file descriptor 2 at /dev/null for a moment.

    FFmpeg prints its own complaints about a file that is not a video (``moov atom not found``)
    straight to fd 2, next to the one-line :class:`FrameError` that says the same. Its log level
    is read only once per process, so an environment variable cannot silence it reliably.
    """
    try:
        saved = os.dup(2)
    except OSError:  # no fd 2 at all
        yield
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            sys.stderr.flush()
            os.dup2(devnull, 2)
        finally:
            os.close(devnull)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class FrameSource:
    """The one frame-source contract: what every tracking loop reads
    (:func:`caftrack.io.run_loop.run_tracker`, behind ``caftrack track``, ``caftrack bench`` and
    ``examples/demo.py``).

    * ``name``: the sequence's name (folder or file stem, or the benchmark target's name);
    * ``path``: the folder or file it reads; ``fps``: the video's frame rate, else 30;
    * ``ground_truth``: ``(n, 4)`` 0-based boxes, one per frame the source yields, or ``None``;
      ``init_box``: its first row as a box (``None`` without ground truth);
    * ``len(source)``: the number of frames (``TypeError`` for a video that does not say);
    * iterating yields every frame, ``uint8`` gray ``(H, W)`` or BGR ``(H, W, 3)``, and raises
      :class:`FrameError` at a frame that cannot be read or whose shape differs from the first
      frame's, naming the frame (1-based number and 0-based index) and the file.

    Image sources yield gray images as stored (``(H, W)``) unless made with ``expand_gray=True``,
    which gives them as three equal BGR channels (the benchmark's sequences do, so that every
    tracker of a benchmark gets three channels, as OpenCV reads a JPEG in colour).
    """

    name: str
    path: Path
    fps: float = DEFAULT_FPS
    ground_truth: np.ndarray | None = None
    #: one-line warnings about the source that do not stop it (``caftrack track`` prints them)
    warnings: tuple[str, ...] = ()
    #: whether frames come at a camera's rate and are dropped rather than fallen behind
    #: (:class:`caftrack.io.camera.CaptureSource` of a camera or stream); files and folders are not
    live: bool = False
    #: how many frames a live source dropped just before the last one it yielded (its total:
    #: :attr:`caftrack.io.camera.CaptureSource.dropped`)
    last_gap: int = 0
    #: the annotation files beside the frames (an OTB folder's ``groundtruth*`` files): inputs
    #: that no output may overwrite
    annotation_files: tuple[Path, ...] = ()

    def __init__(self, path: Path, name: str, ground_truth: np.ndarray | None = None) -> None:
        self.path = Path(path)
        self.name = name
        self.ground_truth = ground_truth

    @property
    def init_box(self) -> Box | None:
        """The first ground-truth box (0-based), or ``None`` without ground truth."""
        return None if self.ground_truth is None else as_box(self.ground_truth[0])

    def __len__(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def __iter__(self) -> Iterator[np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _check_shape(self, frame: np.ndarray, first_shape: tuple | None, index: int, where: str) -> tuple:
        if first_shape is None:
            return frame.shape
        if frame.shape != first_shape:
            raise FrameError(
                f"frame {index + 1} (index {index}, {where}) is {shape_text(frame.shape)} "
                f"but the first frame is {shape_text(first_shape)}"
            )
        return first_shape
