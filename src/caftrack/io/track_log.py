"""Per-frame log of a tracker run, as CSV.

Columns, in this order::

    frame,x0,y0,w,h,confidence,weight_gray,weight_gradient,updated,seconds,weight_dcf,weight_color

* ``frame``: 1-based frame number (1 = the first frame, the one the tracker was started on);
* ``x0,y0,w,h``: the tracked box in the library's **0-based** pixel convention
  (:mod:`caftrack.boxes`; the ``0`` in ``x0``/``y0`` is there to say so). OTB results files are
  1-based; those are written by :mod:`caftrack.io.results`, not here;
* ``confidence``: the tracker's confidence (CAF: max fused confidence); ``nan`` when unknown,
  e.g. on the first frame;
* ``weight_gray``, ``weight_gradient``: CAF's fusion weights a_j of Eq. (5) for the gray-image
  and gradient-image networks; ``nan`` when unknown;
* ``updated``: ``1`` if the classifiers were fine-tuned on this frame, else ``0``;
* ``seconds``: time the tracker spent on this frame (``init`` for frame 1, ``update`` after);
* ``weight_dcf``, ``weight_color``: caf-plus's fusion weights of its correlation filter and
  colour model (``nan`` for the paper's tracker). Logs written before caf-plus existed lack
  these two columns; :func:`read_track_log` reads them as ``nan``.

Files are written atomically (a temporary file in the same folder, then ``os.replace``).
:func:`read_track_log` also accepts ``x,y`` as column names for ``x0,y0``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..foundation.atomic import atomic_path
from ..foundation.boxes import Box
from ..foundation.errors import AnnotationError

COLUMNS: tuple[str, ...] = (
    "frame", "x0", "y0", "w", "h", "confidence", "weight_gray", "weight_gradient", "updated", "seconds",
    "weight_dcf", "weight_color",
)
#: columns a log may lack (written since caf-plus); read as nan
OPTIONAL_COLUMNS: tuple[str, ...] = ("weight_dcf", "weight_color")
#: the fusion-weight columns, one per classifier that CAF can fuse (``info["weight_<name>"]``)
WEIGHT_COLUMNS: tuple[str, ...] = ("weight_gray", "weight_gradient", "weight_dcf", "weight_color")

NAN = float("nan")


@dataclass(frozen=True)
class LogRow:
    """One frame of a run. ``x, y, w, h`` is the 0-based box; ``frame`` is 1-based."""

    frame: int
    x: float
    y: float
    w: float
    h: float
    confidence: float = NAN
    weight_gray: float = NAN
    weight_gradient: float = NAN
    updated: bool = False
    seconds: float = NAN
    weight_dcf: float = NAN
    weight_color: float = NAN

    @property
    def box(self) -> Box:
        """The 0-based ``(x, y, w, h)`` box."""
        return (self.x, self.y, self.w, self.h)


def _float(v: Any) -> float:
    return NAN if v is None else float(v)


def row_from_result(frame: int, result: Any, seconds: float = NAN) -> LogRow:
    """A :class:`LogRow` from a :class:`caftrack.interface.TrackResult` (``frame`` 1-based).

    Reads ``result.box``, ``result.confidence`` (falling back to ``info["confidence"]``) and
    ``info["weight_<name>"]`` for :data:`WEIGHT_COLUMNS` and ``info["updated"]``; missing -> nan/False.
    """
    info = dict(getattr(result, "info", None) or {})
    x, y, w, h = (float(v) for v in result.box)
    conf = _float(getattr(result, "confidence", None))
    if math.isnan(conf) and "confidence" in info:
        conf = _float(info["confidence"])
    return LogRow(
        frame=int(frame), x=x, y=y, w=w, h=h, confidence=conf, updated=bool(info.get("updated", False)),
        seconds=_float(seconds), **{c: _float(info.get(c)) for c in WEIGHT_COLUMNS},
    )


def _as_row(r: LogRow | Mapping[str, Any]) -> LogRow:
    if isinstance(r, LogRow):
        return r
    if isinstance(r, Mapping):
        d = dict(r)
        if "box" in d:
            d["x"], d["y"], d["w"], d["h"] = d.pop("box")
        d.setdefault("x", d.pop("x0", None))
        d.setdefault("y", d.pop("y0", None))
        d.pop("x0", None)
        d.pop("y0", None)
        return LogRow(
            frame=int(d["frame"]), x=_float(d["x"]), y=_float(d["y"]), w=_float(d["w"]), h=_float(d["h"]),
            confidence=_float(d.get("confidence")), updated=bool(d.get("updated", False)),
            seconds=_float(d.get("seconds")), **{c: _float(d.get(c)) for c in WEIGHT_COLUMNS},
        )
    raise TypeError(f"a log row must be a LogRow or a mapping, got {type(r).__name__}")


def _fmt(v: float) -> str:
    return "nan" if math.isnan(v) else format(v, ".10g")


#: the CSV header line (with its line end)
HEADER_LINE = ",".join(COLUMNS) + "\n"


def format_log_line(row: LogRow | Mapping[str, Any]) -> str:
    """One CSV line (with its line end) for ``row``, as :func:`write_track_log` writes it; for
    logs written as a run goes (:class:`caftrack.atomic.PartialFile`)."""
    r = _as_row(row)
    return ",".join([
        str(r.frame), _fmt(r.x), _fmt(r.y), _fmt(r.w), _fmt(r.h), _fmt(r.confidence),
        _fmt(r.weight_gray), _fmt(r.weight_gradient), "1" if r.updated else "0", _fmt(r.seconds),
        _fmt(r.weight_dcf), _fmt(r.weight_color),
    ]) + "\n"


def format_track_log(rows: Iterable[LogRow | Mapping[str, Any]]) -> str:
    """The whole CSV text of ``rows``: :data:`HEADER_LINE` and one :func:`format_log_line` each."""
    return HEADER_LINE + "".join(format_log_line(r) for r in rows)


def write_track_log(path: str | Path, rows: Iterable[LogRow | Mapping[str, Any]]) -> Path:
    """Write ``rows`` (:class:`LogRow` or mappings with the same keys; ``x0/y0`` or ``box``
    accepted) as CSV with the columns of the module docstring, atomically. Returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = format_track_log(rows)
    with atomic_path(p) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        fh.write(text)
    return p


_TRUE = {"1", "true", "yes", "y", "t"}
_FALSE = {"0", "false", "no", "n", "f", ""}


def read_track_log(path: str | Path) -> list[LogRow]:
    """Read a CSV written by :func:`write_track_log` into :class:`LogRow` objects.

    A missing column or a malformed value raises :class:`AnnotationError` naming the file and
    the (1-based) line.
    """
    p = Path(path)
    try:
        fh = open(p, newline="", encoding="utf-8")
    except OSError as exc:
        raise AnnotationError(f"track log {p} cannot be read: {exc.strerror or exc}") from None
    with fh:
        rd = csv.reader(fh)
        header = next(rd, None)
        if header is None:
            raise AnnotationError(f"track log {p} is empty (no header line)")
        header = [h.strip() for h in header]
        alias = {"x": "x0", "y": "y0"}
        header = [alias.get(h, h) for h in header]
        missing = [c for c in COLUMNS if c not in header and c not in OPTIONAL_COLUMNS]
        if missing:
            raise AnnotationError(f"track log {p} line 1: missing column(s) {','.join(missing)}")
        idx = {c: header.index(c) for c in COLUMNS if c in header}
        out: list[LogRow] = []
        for lineno, rec in enumerate(rd, start=2):
            if not rec or all(not v.strip() for v in rec):
                continue
            if len(rec) < len(header):
                raise AnnotationError(f"track log {p} line {lineno}: {len(rec)} values, expected {len(header)}")
            try:
                upd = rec[idx["updated"]].strip().lower()
                if upd in _TRUE:
                    updated = True
                elif upd in _FALSE:
                    updated = False
                else:
                    raise ValueError(upd)
                out.append(LogRow(
                    frame=int(rec[idx["frame"]]),
                    x=float(rec[idx["x0"]]), y=float(rec[idx["y0"]]),
                    w=float(rec[idx["w"]]), h=float(rec[idx["h"]]),
                    confidence=float(rec[idx["confidence"]]),
                    weight_gray=float(rec[idx["weight_gray"]]),
                    weight_gradient=float(rec[idx["weight_gradient"]]),
                    updated=updated,
                    seconds=float(rec[idx["seconds"]]),
                    **{c: float(rec[idx[c]]) for c in OPTIONAL_COLUMNS if c in idx},
                ))
            except ValueError:
                raise AnnotationError(
                    f"track log {p} line {lineno}: malformed value in {','.join(rec)[:80]!r}") from None
    return out
