"""The VOT layout (the VOT challenges' sequence format, as the VOT toolkit ``vot-toolkit`` downloads
it and :mod:`caftrack.integrations.vot_sequences` writes it)::

    ROOT/list.txt                      the sequence names (optional here)
    ROOT/<seq>/sequence                "key=value" lines: channels.color=color/%08d.jpg, width, height, ...
    ROOT/<seq>/color/00000001.jpg ...  the frames (or ROOT/<seq>/*.jpg, VOT2013-2015)
    ROOT/<seq>/groundtruth.txt         one region a line, 0-based ((0, 0) = the image's top-left corner):
                                       "x,y,w,h" (a rectangle) or "x1,y1,x2,y2,...,xk,yk" (a polygon);
                                       "0" or NaN values where the target is not in the frame

A polygon's box is its axis-aligned bounding box, ``(min x, min y, max x - min x, max y - min y)``,
what the VOT toolkit gives a rectangle tracker (``vot.region.shapes.Rectangle.convert``); the
polygons are kept in :attr:`Sequence.regions` (rectangles as their 4 corners,
``Polygon.convert``) for the overlap (:mod:`caftrack.bench.measures.vot`). Frames without a region
are :attr:`Sequence.absent`. Segmentation masks (``m...`` lines, VOT2020-2021 short-term) are not
read: use the sequences' box version (VOT2022 ``shorttermbox``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ...foundation.errors import AnnotationError, DatasetError
from ...io.results import read_lines
from .annotation_files import image_files_in, read_key_values, sub_folders
from .sequence import Sequence


def _is_sequence(d: Path) -> bool:
    return (d / "groundtruth.txt").is_file() and ((d / "color").is_dir() or (d / "sequence").is_file())


def detect(root: str | os.PathLike) -> bool:
    """Whether ``root`` holds VOT sequence folders (``groundtruth.txt`` with ``color/`` or a
    ``sequence`` file)."""
    return any(_is_sequence(d) for d in sub_folders(Path(root)))


def available(root: str | os.PathLike) -> tuple[list[str], dict[str, str]]:
    """``(names, skipped)``: the sequences of ``list.txt`` (else every sequence folder)."""
    root = Path(root)
    dirs = [d.name for d in sub_folders(root) if _is_sequence(d)]
    listed = root / "list.txt"
    if not listed.is_file():
        return dirs, {}
    order = [n.strip() for n in listed.read_text(encoding="utf-8").splitlines() if n.strip()]
    return [n for n in order if n in dirs], {n: f"listed in {listed} but no sequence folder" for n in order
                                             if n not in dirs}


def parse_regions(path: Path) -> np.ndarray:
    """The regions of a VOT ``groundtruth.txt`` as an ``(n, 2k)`` array of polygon corners
    (rectangles as their 4 corners), NaN rows where a frame has no region (a one-value special
    line such as ``0``, or NaN values). A mask line, a polygon of another corner count than the
    others, or an odd number of values raise :class:`AnnotationError` naming the line."""
    rows: list[list[float] | None] = []
    # one region a line: an empty line before the last is refused (skipping it would shift every
    # later region onto the frame before its own)
    for lineno, line in enumerate(read_lines(path, "VOT ground-truth"), start=1):
        text = line.strip()
        if text.startswith("m"):
            raise AnnotationError(f"{path}: line {lineno}: a segmentation mask; caftrack reads rectangles and "
                                  "polygons (use the sequences' box version)")
        try:
            vals = [float(v) for v in text.replace("\t", ",").replace(" ", ",").split(",") if v]
        except ValueError:
            raise AnnotationError(f"{path}: line {lineno}: not a list of numbers: {text!r}") from None
        if len(vals) == 1 or any(math.isnan(v) for v in vals):
            rows.append(None)
        elif len(vals) == 4:
            x, y, w, h = vals
            rows.append([x, y, x + w, y, x + w, y + h, x, y + h])
        elif len(vals) >= 6 and len(vals) % 2 == 0:
            rows.append(vals)
        else:
            raise AnnotationError(f"{path}: line {lineno}: {len(vals)} values: neither x,y,w,h nor a polygon")
    sizes = {len(r) for r in rows if r is not None} or {8}
    if len(sizes) > 1:
        raise AnnotationError(f"{path}: polygons of {' and '.join(str(s // 2) for s in sorted(sizes))} corners")
    k = sizes.pop()
    return np.array([r if r is not None else [math.nan] * k for r in rows], dtype=float).reshape(-1, k)


def polygon_boxes(regions: np.ndarray) -> np.ndarray:
    """The axis-aligned bounding boxes ``(x, y, w, h)`` of ``(n, 2k)`` polygons (NaN rows stay NaN)."""
    xs, ys = regions[:, 0::2], regions[:, 1::2]
    x0, y0 = xs.min(axis=1), ys.min(axis=1)
    return np.stack([x0, y0, xs.max(axis=1) - x0, ys.max(axis=1) - y0], axis=1)


def _frames(d: Path, meta: dict[str, str]) -> list[Path]:
    pattern = meta.get("channels.color")
    if pattern and "%" in pattern:
        files, i = [], 1
        while (d / (pattern % i)).is_file():
            files.append(d / (pattern % i))
            i += 1
        if files:
            return files
    return image_files_in(d / "color") or image_files_in(d)


def load(root: str | os.PathLike, name: str) -> Sequence:
    """Sequence ``name``: frames, boxes (polygons' bounding boxes), polygons, ``sequence`` metadata."""
    d = Path(root) / name
    if not _is_sequence(d):
        raise DatasetError(f"VOT sequence {name}: no groundtruth.txt with color/ or a sequence file in {d}")
    meta = read_key_values(d / "sequence", f"VOT sequence {name}")
    frames = _frames(d, meta)
    try:
        regions = parse_regions(d / "groundtruth.txt")
    except AnnotationError as exc:
        raise AnnotationError(f"VOT sequence {name}: {exc}") from None
    if len(frames) < len(regions):
        raise DatasetError(f"VOT sequence {name}: {len(regions)} regions for {len(frames)} images in {d}")
    with np.errstate(invalid="ignore"):
        boxes = polygon_boxes(regions)
    return Sequence(name, frames[: len(regions)], boxes, absent=np.isnan(regions).any(axis=1), regions=regions,
                    benchmark="vot", meta=meta)
