"""The one box convention of caftrack, and the converters used at file boundaries.

Inside the library every box is a 0-based float ``(x, y, w, h)``: ``x, y`` is the top-left
pixel of the box, pixel ``(0, 0)`` is the top-left pixel of the image, and the box covers the
pixels ``x .. x+w-1`` and ``y .. y+h-1`` (the OTB convention, shifted by one). OTB files store
the same boxes 1-based; :func:`from_otb` and :func:`to_otb` convert, and nothing else in the
library adds or subtracts 1.
"""

from __future__ import annotations

import math
import re
from typing import Iterable, Sequence

import numpy as np

from .errors import BoxError

Box = tuple[float, float, float, float]


def as_box(values: Iterable[float]) -> Box:
    """Return ``values`` as a 4-tuple of floats, or raise :class:`BoxError`.

    A string is refused (``"1,2,3,4"`` is text, not a box: :func:`parse_box` parses it), and so
    is anything whose items are not numbers.
    """
    if isinstance(values, (str, bytes)):
        raise BoxError(f"a box is 4 numbers x,y,w,h, got the string {values!r} "
                       "(parse text with caftrack.foundation.boxes.parse_box)")
    try:
        vals = [float(v) for v in values]
    except (TypeError, ValueError):
        raise BoxError(f"a box is 4 numbers x,y,w,h, got {values!r}") from None
    if len(vals) != 4:
        raise BoxError(f"a box needs 4 values x,y,w,h, got {len(vals)}")
    return (vals[0], vals[1], vals[2], vals[3])


def parse_box(text: str) -> Box:
    """Parse ``"x,y,w,h"`` (commas, tabs or spaces) into a 0-based box."""
    parts = [p for p in text.replace("\t", ",").replace(" ", ",").split(",") if p]
    if not all(_NUMBER.fullmatch(p) for p in parts):  # float() also takes '1_00' (= 100)
        raise BoxError(f"box {text!r} is not 4 numbers x,y,w,h")
    return as_box([float(p) for p in parts])


#: a decimal number as a box is written, without digit separators; nan and inf pass here and are
#: refused by :func:`as_box`'s finiteness check, which names them
_NUMBER = re.compile(r"[+-]?((\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|nan|inf|infinity)", re.IGNORECASE)


def validate_box(box: Sequence[float], frame_shape: tuple[int, ...] | None = None) -> Box:
    """Check that ``box`` is finite, has ``w, h > 0`` and overlaps the frame; return it.

    A box that lies partly outside the frame is accepted (targets enter and leave the
    view), but one that does not overlap the frame at all is rejected, since no pixel of
    the target could be seen.
    """
    b = as_box(box)
    if not all(math.isfinite(v) for v in b):
        raise BoxError(f"box {b} has a NaN or infinite value")
    x, y, w, h = b
    if w <= 0 or h <= 0:
        raise BoxError(f"box {b} has width or height <= 0")
    if frame_shape is not None:
        fh, fw = int(frame_shape[0]), int(frame_shape[1])
        if x + w <= 0 or y + h <= 0 or x >= fw or y >= fh:
            raise BoxError(f"box {b} lies outside the {fw}x{fh} frame")
    return b


def from_otb(box: Sequence[float]) -> Box:
    """OTB file box (1-based) -> library box (0-based)."""
    x, y, w, h = as_box(box)
    return (x - 1.0, y - 1.0, w, h)


def to_otb(box: Sequence[float]) -> Box:
    """Library box (0-based) -> OTB file box (1-based)."""
    x, y, w, h = as_box(box)
    return (x + 1.0, y + 1.0, w, h)


def valid_ground_truth(gt: np.ndarray) -> np.ndarray:
    """Which rows of ``(n, 4)`` 0-based ground truth are valid frames (the OTB toolkit's rule,
    as :func:`caftrack.bench.scoring.score_sequence` applies it): every value of the 1-based
    file row is > 0; a row with any value <= 0 or NaN is invalid."""
    gt = np.asarray(gt, float).reshape(-1, 4)
    return ((gt + np.asarray(to_otb((0.0, 0.0, 0.0, 0.0)))) > 0).all(axis=1)


def centers(boxes: np.ndarray) -> np.ndarray:
    """Centres of ``(n, 4)`` boxes, ``(x + (w-1)/2, y + (h-1)/2)`` per row (OTB's rule)."""
    b = np.asarray(boxes, float).reshape(-1, 4)
    return np.stack([b[:, 0] + (b[:, 2] - 1) / 2, b[:, 1] + (b[:, 3] - 1) / 2], axis=1)


def center(box: Sequence[float]) -> tuple[float, float]:
    """Centre of one box in pixel coordinates (see :func:`centers`)."""
    cx, cy = centers(np.asarray([as_box(box)]))[0]
    return (float(cx), float(cy))


def iou(a: Sequence[float], b: Sequence[float]) -> float:
    """Overlap of two boxes on inclusive pixels (OTB toolkit rule)."""
    return float(iou_many(np.asarray([a], float), np.asarray([b], float))[0])


def iou_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise inclusive-pixel IoU of two ``(n, 4)`` arrays of ``x, y, w, h`` boxes.

    right = x + w - 1, bottom = y + h - 1, intersection width = max(0, min(right) - max(left) + 1),
    as in the official OTB toolkit v1.0 (``calcRectInt``).
    """
    a = np.asarray(a, float).reshape(-1, 4)
    b = np.asarray(b, float).reshape(-1, 4)
    left = np.maximum(a[:, 0], b[:, 0])
    top = np.maximum(a[:, 1], b[:, 1])
    right = np.minimum(a[:, 0] + a[:, 2] - 1, b[:, 0] + b[:, 2] - 1)
    bottom = np.minimum(a[:, 1] + a[:, 3] - 1, b[:, 1] + b[:, 3] - 1)
    iw = np.maximum(0.0, right - left + 1)
    ih = np.maximum(0.0, bottom - top + 1)
    inter = iw * ih
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(union > 0, inter / union, 0.0)
    return out
