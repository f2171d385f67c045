"""Per-frame log of a tracker run, as CSV.

Columns, in this order::

    frame,x0,y0,w,h,confidence,updated,seconds,weight_<name>,...

* ``frame``: 1-based frame number (1 = the first frame, the one the tracker was started on);
* ``x0,y0,w,h``: the tracked box in the library's **0-based** pixel convention
  (:mod:`caftrack.foundation.boxes`; the ``0`` in ``x0``/``y0`` is there to say so). OTB results
  files are 1-based; those are written by :mod:`caftrack.io.results`, not here;
* ``confidence``: the tracker's confidence (CAF: max fused confidence); ``nan`` when unknown,
  e.g. on the first frame;
* ``updated``: ``1`` if the classifiers were fine-tuned on this frame, else ``0``;
* ``seconds``: time the tracker spent on this frame (``init`` for frame 1, ``update`` after);
* ``weight_<name>``: one column per classifier of the tracker's fusion, in its order
  (:attr:`caftrack.foundation.interface.Tracker.classifier_names`; CAF: ``weight_gray``,
  ``weight_gradient``, caf-plus also ``weight_dcf``, ``weight_color``): the fusion weights a_j of
  Eq. (5); ``nan`` when unknown (the first frame). Trackers without a fusion have none;
* ``present`` (in the logs of trackers that answer whether the target is in the frame,
  :attr:`caftrack.foundation.interface.Tracker.reports_presence`: caf-plus since 0.10): ``1`` where the
  tracker says the target is present, ``0`` where it says absent (its box is still its estimate);
  frame 1 (the given box) is ``1``;
* ``dropped`` (last, in the logs of live sources only: a camera or a stream,
  :mod:`caftrack.io.camera`): the camera frames dropped just before this one (the tracker was busy);
  their sum is the run's count of dropped frames.

Reading goes by the header, so logs of caftrack 0.1 (whose columns were ``frame,x0,y0,w,h,
confidence,weight_gray,weight_gradient,updated,seconds[,weight_dcf,weight_color]``) read too.
Files are written atomically (a temporary file in the same folder, then ``os.replace``).
:func:`read_track_log` also accepts ``x,y`` as column names for ``x0,y0``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..foundation.atomic import atomic_path
from ..foundation.boxes import Box
from ..foundation.errors import AnnotationError

#: the columns every log has, in order; the fusion-weight columns follow
BASE_COLUMNS: tuple[str, ...] = ("frame", "x0", "y0", "w", "h", "confidence", "updated", "seconds")
#: prefix of a fusion-weight column (``weight_gray``)
WEIGHT_PREFIX = "weight_"
#: the last column of a live source's log
DROPPED_COLUMN = "dropped"
#: the column of a tracker's present / absent answer (before ``dropped``)
PRESENT_COLUMN = "present"

NAN = float("nan")


@dataclass(frozen=True)
class LogRow:
    """One frame of a run. ``x, y, w, h`` is the 0-based box; ``frame`` is 1-based; ``weights``
    maps classifier names to fusion weights (``row.weight_gray`` reads ``weights["gray"]``, nan
    if absent); ``dropped``: a live source's frames dropped just before this one (``None``: not live);
    ``present``: the tracker's answer whether the target is in the frame (``None``: it does not say)."""

    frame: int
    x: float
    y: float
    w: float
    h: float
    confidence: float = NAN
    updated: bool = False
    seconds: float = NAN
    weights: Mapping[str, float] = field(default_factory=dict)
    dropped: int | None = None
    present: bool | None = None

    @property
    def box(self) -> Box:
        """The 0-based ``(x, y, w, h)`` box."""
        return (self.x, self.y, self.w, self.h)

    def __getattr__(self, name: str) -> float:
        if name.startswith(WEIGHT_PREFIX):
            return float(self.weights.get(name[len(WEIGHT_PREFIX):], NAN))
        raise AttributeError(name)


def _float(v: Any) -> float:
    return NAN if v is None else float(v)


def weights_of(info: Mapping[str, Any]) -> dict[str, float]:
    """``{name: weight}`` of the ``weight_<name>`` entries of a result's ``info``, in order."""
    return {k[len(WEIGHT_PREFIX):]: _float(v) for k, v in info.items() if k.startswith(WEIGHT_PREFIX)}


def row_from_result(frame: int, result: Any, seconds: float = NAN) -> LogRow:
    """A :class:`LogRow` from a :class:`caftrack.foundation.interface.TrackResult` (``frame`` 1-based).

    Reads ``result.box``, ``result.confidence`` (falling back to ``info["confidence"]``), every
    ``info["weight_<name>"]`` and ``info["updated"]``; missing -> nan/False.
    """
    info = dict(getattr(result, "info", None) or {})
    x, y, w, h = (float(v) for v in result.box)
    conf = _float(getattr(result, "confidence", None))
    if math.isnan(conf) and "confidence" in info:
        conf = _float(info["confidence"])
    present = getattr(result, "present", None)
    return LogRow(frame=int(frame), x=x, y=y, w=w, h=h, confidence=conf, updated=bool(info.get("updated", False)),
                  seconds=_float(seconds), weights=weights_of(info), present=None if present is None else bool(present))


def _as_row(r: LogRow | Mapping[str, Any]) -> LogRow:
    if isinstance(r, LogRow):
        return r
    if isinstance(r, Mapping):
        d = dict(r)
        if "box" in d:
            d["x"], d["y"], d["w"], d["h"] = d.pop("box")
        x = d.get("x", d.get("x0"))
        y = d.get("y", d.get("y0"))
        weights = dict(d.get("weights") or {}) | weights_of(d)
        return LogRow(frame=int(d["frame"]), x=_float(x), y=_float(y), w=_float(d["w"]), h=_float(d["h"]),
                      confidence=_float(d.get("confidence")), updated=bool(d.get("updated", False)),
                      seconds=_float(d.get("seconds")), weights=weights,
                      dropped=None if d.get("dropped") is None else int(d["dropped"]),
                      present=None if d.get("present") is None else bool(d["present"]))
    raise TypeError(f"a log row must be a LogRow or a mapping, got {type(r).__name__}")


def _fmt(v: float) -> str:
    return "nan" if math.isnan(v) else format(v, ".10g")


def columns(names: Sequence[str], live: bool = False, present: bool = False) -> tuple[str, ...]:
    """The columns of a log of a tracker fusing the classifiers ``names`` (``present``: with the
    column of its present / absent answer; ``live``: with the ``dropped`` column of a live source's log)."""
    return (*BASE_COLUMNS, *(WEIGHT_PREFIX + n for n in names), *((PRESENT_COLUMN,) if present else ()),
            *((DROPPED_COLUMN,) if live else ()))


def header_line(names: Sequence[str], live: bool = False, present: bool = False) -> str:
    """The CSV header line (with its line end) of a log of the classifiers ``names``."""
    return ",".join(columns(names, live, present)) + "\n"


def format_log_line(row: LogRow | Mapping[str, Any], names: Sequence[str], live: bool = False,
                    present: bool = False) -> str:
    """One CSV line (with its line end) for ``row`` under :func:`header_line` of ``names``, ``live``
    and ``present``; for logs written as a run goes (:class:`caftrack.foundation.atomic.PartialFile`).
    A row without an answer is written present (``1``: frame 1's given box)."""
    r = _as_row(row)
    return ",".join([
        str(r.frame), _fmt(r.x), _fmt(r.y), _fmt(r.w), _fmt(r.h), _fmt(r.confidence), "1" if r.updated else "0",
        _fmt(r.seconds), *(_fmt(_float(r.weights.get(n))) for n in names),
        *(("0" if r.present is False else "1",) if present else ()),
        *((str(int(r.dropped or 0)),) if live else ()),
    ]) + "\n"


def weight_names(rows: Iterable[LogRow | Mapping[str, Any]]) -> tuple[str, ...]:
    """The classifier names that have a weight in some row, in order of first appearance."""
    return tuple(dict.fromkeys(n for r in rows for n in _as_row(r).weights))


def format_track_log(rows: Iterable[LogRow | Mapping[str, Any]], names: Sequence[str] | None = None) -> str:
    """The whole CSV text of ``rows`` (weight columns ``names``; default :func:`weight_names`; the
    ``dropped`` column if a row has a count)."""
    rows_ = [_as_row(r) for r in rows]
    names = weight_names(rows_) if names is None else tuple(names)
    live = any(r.dropped is not None for r in rows_)
    present = any(r.present is not None for r in rows_)
    return header_line(names, live, present) + "".join(format_log_line(r, names, live, present) for r in rows_)


def write_track_log(path: str | Path, rows: Iterable[LogRow | Mapping[str, Any]],
                    names: Sequence[str] | None = None) -> Path:
    """Write ``rows`` (:class:`LogRow` or mappings with the same keys, ``weight_<name>`` keys or a
    ``weights`` mapping; ``x0/y0`` or ``box`` accepted) as CSV with the columns of the module
    docstring, atomically. Returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = format_track_log(rows, names)
    with atomic_path(p) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        fh.write(text)
    return p


_TRUE = {"1", "true", "yes", "y", "t"}
_FALSE = {"0", "false", "no", "n", "f", ""}


def _flag(text: str) -> bool:
    v = text.strip().lower()
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise ValueError(v)


def read_track_log(path: str | Path) -> list[LogRow]:
    """Read a CSV written by :func:`write_track_log` into :class:`LogRow` objects.

    A missing column or a malformed value raises :class:`AnnotationError` naming the file and
    the (1-based) line.
    """
    p = Path(path)
    try:
        return _read_track_log(p)
    except UnicodeDecodeError as exc:
        raise AnnotationError(f"track log {p} is not UTF-8 text (byte {exc.start}): not a caftrack log") from None
    except csv.Error as exc:
        raise AnnotationError(f"track log {p} is not a CSV file ({exc})") from None


def _read_track_log(p: Path) -> list[LogRow]:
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
        missing = [c for c in BASE_COLUMNS if c not in header]
        if missing:
            raise AnnotationError(f"track log {p} line 1: missing column(s) {','.join(missing)}")
        idx = {c: header.index(c) for c in BASE_COLUMNS}
        weight_idx = {h[len(WEIGHT_PREFIX):]: k for k, h in enumerate(header) if h.startswith(WEIGHT_PREFIX)}
        dropped_idx = header.index(DROPPED_COLUMN) if DROPPED_COLUMN in header else None
        present_idx = header.index(PRESENT_COLUMN) if PRESENT_COLUMN in header else None
        out: list[LogRow] = []
        for lineno, rec in enumerate(rd, start=2):
            if not rec or all(not v.strip() for v in rec):
                continue
            if len(rec) < len(header):
                raise AnnotationError(f"track log {p} line {lineno}: {len(rec)} values, expected {len(header)}")
            try:
                updated = _flag(rec[idx["updated"]])
                out.append(LogRow(
                    frame=int(rec[idx["frame"]]),
                    x=float(rec[idx["x0"]]), y=float(rec[idx["y0"]]),
                    w=float(rec[idx["w"]]), h=float(rec[idx["h"]]),
                    confidence=float(rec[idx["confidence"]]),
                    updated=updated,
                    seconds=float(rec[idx["seconds"]]),
                    weights={n: float(rec[k]) for n, k in weight_idx.items()},
                    dropped=None if dropped_idx is None else int(rec[dropped_idx]),
                    present=None if present_idx is None else _flag(rec[present_idx]),
                ))
            except ValueError:
                raise AnnotationError(
                    f"track log {p} line {lineno}: malformed value in {','.join(rec)[:80]!r}") from None
    return out
