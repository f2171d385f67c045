"""What is drawn onto a frame to show a track: the tracked box, the ground truth, the frame number,
one fusion-weight bar per classifier, the tracker's "present" answer and a live source's count of
dropped frames. Used by the annotated video (:mod:`caftrack.io.video`) and the live window
(:mod:`caftrack.io.live_view`), so that both show the same picture.

Frames are ``uint8`` gray ``(H, W)`` or **BGR** ``(H, W, 3)``; the result is always a BGR copy.
Boxes are the library's 0-based ``(x, y, w, h)``: a box covers pixels ``x .. x+w-1`` and
``y .. y+h-1``, and that is the rectangle drawn. Colours (BGR): tracked box red (2 px), ground truth
green (1 px); the weight bars in the colours of :mod:`caftrack.io.classifier_style` (the gray-image
model light gray, since Fig. 7's black would vanish on a dark frame), bottom left; the present flag
top right: ``present`` on green, ``absent`` on red, ``present ?`` on gray when the tracker does not
say (``TrackResult.present is None``).
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import cv2
import numpy as np

from ..foundation.errors import FrameError
from .classifier_style import style

TRACK_COLOR = (0, 0, 255)  # red
GT_COLOR = (0, 200, 0)  # green
TEXT_COLOR = (255, 255, 255)
#: the present flag's background: True, False, None (the tracker does not say)
PRESENT_COLORS = {True: (0, 160, 0), False: (0, 0, 200), None: (110, 110, 110)}
PRESENT_TEXT = {True: "present", False: "absent", None: "present ?"}
#: width and height of the present flag's box, top right
FLAG_SIZE = (84, 22)


def finite(v) -> bool:
    """Whether ``v`` is a finite number (``None``, NaN, text: no)."""
    try:
        return v is not None and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def rect(img: np.ndarray, box: Sequence[float] | None, color, thickness: int = 2) -> None:
    """Draw the 0-based ``box`` (pixels x .. x+w-1, y .. y+h-1) onto ``img``; no box, a NaN or an
    empty one draws nothing."""
    if box is None or not all(finite(v) for v in box):
        return
    x, y, w, h = (float(v) for v in box)
    if w <= 0 or h <= 0:
        return
    p1 = (int(round(x)), int(round(y)))
    p2 = (int(round(x + w - 1)), int(round(y + h - 1)))
    cv2.rectangle(img, p1, p2, color, thickness, lineType=cv2.LINE_AA)


def panel(img: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> None:
    """Darken a rectangle so that text and bars on it read on any frame."""
    h, w = img.shape[:2]
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 > x0 and y1 > y0:
        img[y0:y1, x0:x1] = (img[y0:y1, x0:x1].astype(np.uint16) * 3 // 10).astype(np.uint8)


def text(img: np.ndarray, words: str, org: tuple[int, int], color=TEXT_COLOR, scale: float = 0.45) -> None:
    cv2.putText(img, words, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, 1, cv2.LINE_AA)


def as_bgr(frame: np.ndarray, where: str = "a frame") -> np.ndarray:
    """A BGR copy of a gray or BGR frame (:class:`FrameError` naming ``where`` for another shape)."""
    if frame.ndim == 2:
        return cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    if frame.ndim == 3 and frame.shape[2] == 3:
        return frame.copy()
    raise FrameError(f"{where}: cannot draw on a frame of shape {frame.shape}")


def present_flag(img: np.ndarray, present: bool | None) -> None:
    """The present flag, top right (module docstring)."""
    w = img.shape[1]
    fw, fh = FLAG_SIZE
    cv2.rectangle(img, (w - fw, 0), (w - 1, fh - 1), PRESENT_COLORS[present], -1)
    text(img, PRESENT_TEXT[present], (w - fw + 6, 16))


def draw_track(
    frame: np.ndarray,
    box: Sequence[float] | None = None,
    gt_box: Sequence[float] | None = None,
    frame_number: int | None = None,
    weights: Mapping[str, float] | None = None,
    *,
    present: bool | None = None,
    show_present: bool = False,
    dropped: int | None = None,
    where: str = "a frame",
) -> np.ndarray:
    """A BGR copy of ``frame`` with the track drawn (module docstring).

    ``weights``: classifier name -> fusion weight a_j in [0, 1], one bar each in the tracker's
    order, skipped when NaN (the first frame); ``present``: the tracker's answer, drawn as a flag
    with ``show_present`` (the live window; the annotated video draws none); ``dropped``: shown
    as ``-N`` after the frame number (a live source's frames dropped so far).
    """
    img = as_bgr(frame, where)
    rect(img, gt_box, GT_COLOR, 1)
    rect(img, box, TRACK_COLOR, 2)
    label = f"#{int(frame_number):04d}" if frame_number is not None else ""
    if dropped is not None:
        label += f" dropped {int(dropped)}"
    if label:
        panel(img, 0, 0, max(56, 10 + 9 * len(label)), 22)
        text(img, label, (5, 16))
    if show_present:
        present_flag(img, present)
    H = img.shape[0]
    bar_len = 60
    bars = [(style(name, k).short, float(wv), style(name, k).bar)
            for k, (name, wv) in enumerate((weights or {}).items()) if wv is not None and finite(wv)]
    if bars:
        panel(img, 0, H - 4 - 14 * len(bars), 80 + bar_len + 6, H)
    for k, (label, wv, color) in enumerate(bars):
        y = H - 12 - 14 * (len(bars) - 1 - k)
        text(img, f"{label} {wv:.2f}", (5, y + 8), color, 0.4)
        x0 = 80
        fill = int(round(bar_len * min(max(wv, 0.0), 1.0)))
        if fill > 0:
            cv2.rectangle(img, (x0, y), (x0 + fill, y + 8), color, -1)
        cv2.rectangle(img, (x0, y), (x0 + bar_len, y + 8), (255, 255, 255), 1)
    return img
