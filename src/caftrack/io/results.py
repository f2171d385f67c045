"""Reading and writing box files (ground truth and tracker results) in the OTB text format.

OTB files hold one ``x,y,w,h`` line per frame, 1-based pixels; the official toolkit reads them
with ``dlmread``, so commas, tabs and spaces all occur as delimiters (and Windows line ends).
Inside caftrack boxes are 0-based (:mod:`caftrack.foundation.boxes`); these functions convert at the
boundary with :func:`~caftrack.foundation.boxes.from_otb` / :func:`~caftrack.foundation.boxes.to_otb`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from ..foundation.atomic import atomic_write_text
from ..foundation.boxes import from_otb, to_otb
from ..foundation.errors import AnnotationError

_SPLIT = re.compile(r"[,\s]+")


def _parse_line(path: Path, lineno: int, line: str) -> tuple[float, float, float, float]:
    parts = [p for p in _SPLIT.split(line.strip()) if p]
    if len(parts) != 4:
        raise AnnotationError(
            f"{path}: line {lineno}: expected 4 values x,y,w,h, got {len(parts)}: {line.strip()!r}"
        )
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise AnnotationError(
            f"{path}: line {lineno}: not 4 numbers x,y,w,h: {line.strip()!r}"
        ) from None
    if any(math.isinf(v) for v in vals):
        raise AnnotationError(f"{path}: line {lineno}: infinite value: {line.strip()!r}")
    return vals[0], vals[1], vals[2], vals[3]


def read_box_values(path: str | os.PathLike) -> np.ndarray:
    """The ``x, y, w, h`` lines of a box file as written, ``(n, 4)`` floats, no convention applied
    (:func:`read_boxes` for OTB's 1-based files). The parsing rules of :func:`read_boxes`."""
    path = Path(path)
    rows = [_parse_line(path, lineno, line) for lineno, line in enumerate(read_lines(path, "box", "box"), start=1)]
    return np.asarray(rows, dtype=float).reshape(-1, 4)


def read_boxes(path: str | os.PathLike) -> np.ndarray:
    """Read an OTB box file into an ``(n, 4)`` float array of 0-based ``x, y, w, h``.

    Accepts comma, tab or whitespace delimiters (what the toolkit's ``dlmread`` accepts) and
    CRLF line ends. Rows of ``NaN`` (published results mark lost frames so) are kept as NaN;
    trailing empty lines are ignored. A malformed line, or an empty line before the last box,
    raises :class:`AnnotationError` naming the file and line number.
    """
    values = read_box_values(path)
    return np.asarray([from_otb(v) for v in values], dtype=float).reshape(-1, 4)


def read_lines(path: Path, what: str, item: str = "value") -> list[str]:
    """The lines of the ``what`` file ``path`` (a UTF-8 BOM and CRLF accepted), trailing empty lines
    dropped; a missing or unreadable file, or an empty line before the last ``item`` (one a line),
    raises :class:`AnnotationError` naming the file (and the line)."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise AnnotationError(f"{path}: {what} file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AnnotationError(f"{path}: cannot read {what} file ({exc.__class__.__name__})") from None
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    for lineno, line in enumerate(lines, start=1):
        if not line.strip():
            raise AnnotationError(f"{path}: line {lineno}: empty line before the last {item}")
    return lines


def _fmt(v: float) -> str:
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        raise AnnotationError(f"cannot write infinite box value {v}")
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def format_box_line(box) -> str:
    """One OTB line (1-based) for a 0-based box: integral values as ``12``, others up to 4 decimals."""
    return ",".join(_fmt(v) for v in to_otb(box))


def write_boxes(path: str | os.PathLike, boxes) -> None:
    """Write ``(n, 4)`` 0-based boxes as an OTB results file (comma, 1-based), atomically.

    The text goes to a temporary file in the same folder which then replaces ``path``
    (``os.replace``), so a reader never sees a half-written file. NaN is written ``NaN``.
    """
    path = Path(path)
    atomic_write_text(path, format_boxes(boxes, path), mkdir=True)


def format_boxes(boxes, name: str | os.PathLike = "boxes") -> str:
    """The text of an OTB results file for ``(n, 4)`` 0-based boxes: one
    :func:`format_box_line` per box, each ending in ``\\n`` (what :func:`write_boxes` writes)."""
    arr = np.asarray(boxes, dtype=float)
    if arr.size == 0:
        arr = arr.reshape(0, 4)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise AnnotationError(f"{name}: boxes must be an (n, 4) array, got shape {arr.shape}")
    return "".join(format_box_line(row) + "\n" for row in arr)


# ----------------------------------------------------------------------------- per-frame side files
#
# A tracker's per-frame "present" answer and confidence go beside the OTB box file, one value a line
# in frame order, so that the box file stays what every OTB toolkit reads (VOT's toolkit keeps its
# per-frame values the same way: ``<seq>_001_confidence.value`` beside ``<seq>_001.txt``):
#
#     <Seq>.present.txt      1 where the tracker says the target is in the frame, 0 where it says not
#     <Seq>.confidence.txt   the tracker's score for its box, NaN where it gives none


def format_values(values, name: str = "values") -> str:
    """One number a line: ``nan`` as ``NaN``, booleans as ``1`` / ``0``, other numbers up to 6
    significant decimals (:class:`AnnotationError` for an infinite value)."""
    out = []
    for v in values:
        if isinstance(v, (bool, np.bool_)):
            out.append("1" if v else "0")
            continue
        f = float(v)
        if math.isinf(f):
            raise AnnotationError(f"{name}: cannot write infinite value {f}")
        out.append("NaN" if math.isnan(f) else f"{f:.6g}")
    return "".join(s + "\n" for s in out)


def write_present(path: str | os.PathLike, present) -> None:
    """Write per-frame present flags (``True`` -> ``1``, ``False`` -> ``0``) atomically."""
    atomic_write_text(Path(path), format_values([bool(p) for p in present], str(path)), mkdir=True)


def write_confidence(path: str | os.PathLike, confidence) -> None:
    """Write per-frame confidences (NaN kept as ``NaN``) atomically."""
    atomic_write_text(Path(path), format_values(confidence, str(path)), mkdir=True)


def _read_values(path: Path, what: str) -> list[str]:
    return [line.strip() for line in read_lines(path, what)]


def read_present(path: str | os.PathLike, n_frames: int | None = None) -> np.ndarray:
    """Per-frame present flags (``1`` / ``0`` a line) as a bool array; any other value, or a count
    other than ``n_frames`` (when given), raises :class:`AnnotationError` naming the file and line."""
    path = Path(path)
    vals = _read_values(path, "present")
    for lineno, v in enumerate(vals, start=1):
        if v not in ("0", "1"):
            raise AnnotationError(f"{path}: line {lineno}: a present flag is 0 or 1, got {v!r}")
    if n_frames is not None and len(vals) != n_frames:
        raise AnnotationError(f"{path}: {len(vals)} present flags for {n_frames} frames")
    return np.array([v == "1" for v in vals], dtype=bool)


def read_confidence(path: str | os.PathLike, n_frames: int | None = None) -> np.ndarray:
    """Per-frame confidences (a number or ``NaN`` a line) as a float array; a line that is not a
    number, an infinite value, or a count other than ``n_frames`` raises :class:`AnnotationError`."""
    path = Path(path)
    vals = _read_values(path, "confidence")
    out = []
    for lineno, v in enumerate(vals, start=1):
        try:
            f = float(v)
        except ValueError:
            raise AnnotationError(f"{path}: line {lineno}: not a number: {v!r}") from None
        if math.isinf(f):
            raise AnnotationError(f"{path}: line {lineno}: infinite value: {v!r}")
        out.append(f)
    if n_frames is not None and len(out) != n_frames:
        raise AnnotationError(f"{path}: {len(out)} confidences for {n_frames} frames")
    return np.array(out, dtype=float)
