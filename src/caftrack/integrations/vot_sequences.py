"""OTB-style sequences written in the VOT toolkit's sequence format, so that ``vot test
--sequence DIR`` and a VOT workspace (``vot evaluate``) run on them without a download.

A VOT sequence folder::

    DIR/sequence          channels.color=color/%08d.jpg, fps, name, width, height, length
    DIR/color/00000001.jpg ...     the frames (symbolic links to the originals by default)
    DIR/groundtruth.txt   one "x,y,w,h" rectangle per frame
    DIR/NAME.value        optional per-frame values, one a line (``values=``; e.g. ``anchor``, the
                          frames a multi-start experiment starts from: > 0 forward, < 0 backward)

VOT rectangles put ``(0, 0)`` at the top-left corner of the image, which is caftrack's 0-based
box (:mod:`caftrack.foundation.boxes`), so OTB's 1-based lines lose 1 on x and y, nothing else. A dataset
folder holds one such folder per sequence and a ``list.txt`` naming them.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import DatasetError


def _fmt(v: float) -> str:
    s = f"{float(v):.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def write_vot_sequence(sequence, folder: str | os.PathLike, copy: bool = False,
                       values: Mapping[str, Sequence[float]] | None = None) -> Path:
    """Write ``sequence`` (a :class:`caftrack.bench.datasets.Sequence`) as a VOT sequence in
    ``folder``; frames are symbolic links to the originals unless ``copy``. ``values`` maps a
    name to one number per frame, written as ``NAME.value`` (the toolkit's per-frame values:
    ``anchor`` marks where a multi-start experiment starts). Returns ``folder``."""
    folder = Path(folder)
    for key, vals in (values or {}).items():
        if not re.fullmatch(r"[A-Za-z0-9_-]+", key):
            raise DatasetError(f"sequence {sequence.name}: value name {key!r} is not a file name "
                               "(letters, digits, _ -)")
        if len(vals) != len(sequence):
            raise DatasetError(f"sequence {sequence.name}: {len(vals)} {key} values for {len(sequence)} frames")
    color = folder / "color"
    if color.exists():
        shutil.rmtree(color)
    color.mkdir(parents=True)
    suffixes = {p.suffix.lower() for p in sequence.frames}
    if len(suffixes) != 1:
        raise DatasetError(f"sequence {sequence.name}: frames of several image types ({', '.join(sorted(suffixes))})")
    ext = suffixes.pop().lstrip(".")
    for i, src in enumerate(sequence.frames, start=1):
        dst = color / f"{i:08d}.{ext}"
        if copy:
            shutil.copyfile(src, dst)
        else:
            os.symlink(Path(src).resolve(), dst)
    h, w = sequence.read_frame(0).shape[:2]
    meta = {
        "channels.color": f"color/%08d.{ext}",
        "fps": "30",
        "format": "default",
        "name": sequence.name,
        "width": str(w),
        "height": str(h),
        "length": str(len(sequence)),
    }
    atomic_write_text(folder / "sequence", "".join(f"{k}={v}\n" for k, v in meta.items()))
    gt = np.asarray(sequence.ground_truth, dtype=float).reshape(-1, 4)
    atomic_write_text(folder / "groundtruth.txt", "".join(",".join(_fmt(v) for v in row) + "\n" for row in gt))
    for key, vals in (values or {}).items():
        atomic_write_text(folder / f"{key}.value", "".join(_fmt(v) + "\n" for v in vals))
    return folder


def write_vot_dataset(sequences: Iterable, folder: str | os.PathLike, copy: bool = False) -> Path:
    """Write each sequence as ``folder/<name>/`` (:func:`write_vot_sequence`) plus ``list.txt``:
    a VOT workspace's ``sequences`` folder."""
    folder = Path(folder)
    names = []
    for s in sequences:
        write_vot_sequence(s, folder / s.name, copy=copy)
        names.append(s.name)
    if not names:
        raise DatasetError("no sequences to write")
    atomic_write_text(folder / "list.txt", "".join(n + "\n" for n in names), mkdir=True)
    return folder


def read_vot_rectangles(path: str | os.PathLike) -> np.ndarray:
    """A VOT results or ground-truth file as ``(n, 4)`` 0-based boxes: rectangles as they are,
    polygons as their bounds, special lines (``1`` init, ``0`` lost, ``2`` failure) as NaN."""
    rows = []
    for line in Path(path).read_text().splitlines():
        vals = [float(v) for v in line.replace("\t", ",").replace(" ", ",").split(",") if v]
        if len(vals) == 4:
            rows.append(vals)
        elif len(vals) >= 6 and len(vals) % 2 == 0:
            xs, ys = vals[0::2], vals[1::2]
            rows.append([min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)])
        else:
            rows.append([np.nan] * 4)
    return np.asarray(rows, dtype=float).reshape(-1, 4)
