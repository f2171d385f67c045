"""Frame sources: image folders, OTB sequence folders and video files (cameras and stream URLs:
:mod:`caftrack.io.camera`, opened by :func:`open_source` too).

Every frame is a ``numpy`` ``uint8`` array, gray ``(H, W)`` or colour ``(H, W, 3)`` in **BGR**
order (what OpenCV reads), exactly what :class:`caftrack.foundation.interface.Tracker` takes. Boxes are the
library's 0-based float ``(x, y, w, h)`` (:mod:`caftrack.foundation.boxes`); OTB ground-truth files are
1-based and are converted with :func:`caftrack.foundation.boxes.from_otb` when read.

Frame *numbers* in messages are 1-based (frame 1 = the first frame, like OTB's ``0001.jpg``) and
are followed by the 0-based *index*, e.g. ``frame 5 (index 4, img/0005.jpg)``.

Usage::

    src = open_source("data/clips/CarDark-100")  # folder, OTB folder or video file
    src.init_box, src.ground_truth               # OTB folder only, 0-based; else None
    for frame in src: ...                        # raises FrameError on a corrupt/resized frame
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..foundation.errors import AnnotationError, FrameError
from ..foundation.images import image_files, read_image_file
from . import otb
from .frame_source import DEFAULT_FPS, FrameSource, as_frame, native_stderr_silenced
from .results import read_boxes

__all__ = ["DEFAULT_FPS", "FrameSource", "ImageFolderSource", "VideoSource", "as_frame", "open_source",
           "read_ground_truth", "read_image"]


def read_image(path: str | Path) -> np.ndarray:
    """Read one image as stored: ``uint8`` gray ``(H, W)`` or BGR ``(H, W, 3)``.

    An alpha channel is dropped (BGRA -> BGR) and 16-bit images are scaled to 8 bits.
    A missing, empty, truncated (:func:`caftrack.foundation.images.check_image_bytes`) or undecodable
    file raises :class:`FrameError` naming the file.
    """
    p = Path(path)
    return as_frame(read_image_file(p, cv2.IMREAD_UNCHANGED), str(p))


def read_ground_truth(path: str | Path) -> np.ndarray:
    """Read an OTB ground-truth file into an ``(n, 4)`` float array of **0-based** boxes.

    The parsing is :func:`caftrack.io.results.read_boxes` (comma, tab or space delimiters, CRLF
    line ends; a malformed line raises :class:`AnnotationError` naming the file and line); a
    file with no boxes is an :class:`AnnotationError` too. Rows are not validated: OTB-100 marks
    invalid frames with values <= 0, and those are kept (converted like the others).
    """
    gt = read_boxes(path)
    if len(gt) == 0:
        raise AnnotationError(f"{path}: ground truth has no boxes")
    return gt


class ImageFolderSource(FrameSource):
    """Image files (``.jpg/.jpeg/.png/.bmp``) read in the order given (:func:`open_source` sorts a
    folder's names naturally); ``expand_gray`` gives gray images as BGR (see :class:`FrameSource`)."""

    def __init__(self, path: Path, files, name: str | None = None, ground_truth: np.ndarray | None = None,
                 expand_gray: bool = False) -> None:
        super().__init__(path, name or Path(path).name, ground_truth)
        self.files = tuple(Path(f) for f in files)
        self.expand_gray = bool(expand_gray)

    def __len__(self) -> int:
        return len(self.files)

    def read_frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based) alone; :class:`FrameError` names its number, index and file."""
        try:
            frame = read_image(self.files[i])
        except FrameError as exc:
            raise FrameError(f"frame {i + 1} (index {i}): {exc}") from None
        if self.expand_gray and frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        return frame

    def __iter__(self) -> Iterator[np.ndarray]:
        first_shape = None
        for i in range(len(self.files)):
            frame = self.read_frame(i)
            if first_shape is not None and len(first_shape) == 3 and frame.ndim == 2 \
                    and frame.shape == first_shape[:2]:
                # one gray image among colour frames (a JPEG saved gray): given as BGR, as the benchmark does
                frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
            first_shape = self._check_shape(frame, first_shape, i, str(self.files[i]))
            yield frame

    def __repr__(self) -> str:
        return f"ImageFolderSource({str(self.path)!r}, {len(self)} frames)"


class VideoSource(FrameSource):
    """A video file read with ``cv2.VideoCapture`` (frames come out BGR, ``(H, W, 3)``)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, path.stem)
        with native_stderr_silenced():
            cap = cv2.VideoCapture(str(path))
        try:
            if not cap.isOpened():
                raise FrameError(f"video {path} cannot be opened (not a video or unsupported codec)")
            fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
            self.fps = fps if np.isfinite(fps) and fps > 0 else DEFAULT_FPS
            count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
            self._len = count if count > 0 else None
            ok, frame = cap.read()
            if not ok or frame is None:
                raise FrameError(f"video {path} has no readable frames")
        finally:
            cap.release()

    def __len__(self) -> int:
        if self._len is None:
            raise TypeError("the number of frames of this video is not known")
        return self._len

    def __iter__(self) -> Iterator[np.ndarray]:
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise FrameError(f"video {self.path} cannot be opened")
        try:
            first_shape = None
            i = 0
            while True:
                ok, frame = cap.read()
                if not ok or frame is None:
                    break
                first_shape = self._check_shape(frame, first_shape, i, str(self.path))
                yield frame
                i += 1
        finally:
            cap.release()

    def __repr__(self) -> str:
        return f"VideoSource({str(self.path)!r})"


def _count_warning(gt_file: Path, n_boxes: int, n_images: int) -> str:
    """The warning for an OTB-style folder whose ground truth does not have one box per image."""
    if n_boxes < n_images:
        return (f"{gt_file} has {n_boxes} boxes for {n_images} images: all {n_images} frames are tracked, "
                f"frames {n_boxes + 1}-{n_images} without ground truth (the mean IoU covers frames 1-{n_boxes})")
    return (f"{gt_file} has {n_boxes} boxes for {n_images} images: the {n_boxes - n_images} boxes after "
            f"the last image are ignored")


def open_source(source: str | Path) -> FrameSource:
    """Open ``source``: an image folder, an OTB sequence folder, or a video file.

    * a folder holding ``img/`` is an OTB sequence. If its name is an OTB-2013 / OTB-100 target
      (``Jogging``: Jogging-1, from ``groundtruth_rect.1.txt``; :func:`caftrack.io.otb.target_of_folder`)
      with its ground truth in the folder, frames and ground truth are the benchmark's OPE
      range (:func:`caftrack.io.otb.load_target`, as the benchmark loads them: David: images
      300-770; Tiger1: from image 6), so the first frame and ``init_box`` belong together. Any
      other such folder: all of ``img/``, and if it holds a ``groundtruth_rect*.txt``
      (``groundtruth_rect.txt`` preferred), ``ground_truth`` is that file as 0-based boxes
      and ``init_box`` its first row (a file without one box per image gives a warning in
      :attr:`FrameSource.warnings`);
    * any other folder: its ``.jpg/.jpeg/.png/.bmp`` files in natural order;
    * a file: a video opened with ``cv2.VideoCapture``;
    * a string of digits (``"0"``: a camera index) or a stream URL (``rtsp://``, ``http(s)://``,
      ...): a :class:`caftrack.io.camera.CaptureSource` (a live source for a camera or a stream
      without a frame count: frames are dropped rather than fallen behind). A folder named ``0``
      is ``./0``.

    A missing path, a folder without images, a video, camera or stream that cannot be opened or a
    URL of another scheme raises
    :class:`FrameError`; a malformed ground-truth line raises :class:`AnnotationError`; an OTB
    target whose images or ground-truth length do not fit the benchmark's frame range raises
    :class:`~caftrack.foundation.errors.DatasetError`.
    Frames are read lazily while iterating.
    """
    text = str(source)
    from .camera import CaptureSource, live_target  # camera.py builds on this module

    target = live_target(text) if isinstance(source, str) else None
    if target is not None:
        return CaptureSource(target)
    p = Path(text[len("file://"):] if text.startswith("file://") else text)
    if not p.exists():
        raise FrameError(f"source {p} does not exist")
    if p.is_dir():
        img_dir = p / "img"
        if img_dir.is_dir():
            src = _otb_folder_source(p, img_dir)
            src.annotation_files = tuple(sorted(f for f in p.glob("groundtruth*") if f.is_file()))
            return src
        files = image_files(p)
        if not files:
            raise FrameError(f"folder {p} holds no .jpg/.jpeg/.png/.bmp images")
        return ImageFolderSource(p, files)
    if p.is_file():
        return VideoSource(p)
    raise FrameError(f"source {p} is neither a folder nor a file")


def _otb_folder_source(p: Path, img_dir: Path) -> "ImageFolderSource":
    """An OTB sequence folder as :func:`open_source` reads it (its docstring)."""
    target = otb.target_of_folder(p.resolve())
    if target is not None:
        frames, gt = otb.load_target(p.resolve().parent, target)
        return ImageFolderSource(p, frames, name=p.name, ground_truth=gt)
    files = image_files(img_dir)
    if not files:
        raise FrameError(f"OTB sequence folder {img_dir} holds no .jpg/.jpeg/.png/.bmp images")
    gt_file = otb.ground_truth_file(p)
    if gt_file is None:
        return ImageFolderSource(p, files, name=p.name)
    boxes = read_ground_truth(gt_file)
    src = ImageFolderSource(p, files, name=p.name, ground_truth=boxes)
    if len(boxes) != len(files):
        src.warnings = (_count_warning(gt_file, len(boxes), len(files)),)
    return src
