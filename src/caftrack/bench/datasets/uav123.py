"""The UAV123 layout (Mueller, Smith, Ghanem, "A Benchmark and Simulator for UAV Tracking",
ECCV 2016), as its download unpacks::

    ROOT/data_seq/UAV123/<seq>/000001.jpg ...   the frames
    ROOT/anno/UAV123/<seq>.txt                  one 1-based "x,y,w,h" line per frame, comma separated;
                                                "NaN,NaN,NaN,NaN" where the target is fully occluded
                                                or out of view

(``UAV20L`` and ``UAV123_10fps`` sit beside ``UAV123`` in the same layout: pass ``ROOT/data_seq/UAV20L``'s
parent with ``version``.) The ``NaN`` rows make :attr:`Sequence.absent`; the frames are tracked
through and left out of the score (:mod:`caftrack.bench.measures.uav123`).

Gap: UAV123 cuts a few long videos into sub-sequences (``bird1_1``, ``bird1_2``, ... share the
folder ``bird1``; the image range of each is in the toolkit's ``configSeqs.m``, not in the
download). caftrack does not ship that table: an annotation whose folder is missing is reported as
skipped, with the reason.
"""

from __future__ import annotations

import os
from pathlib import Path

from ...foundation.errors import AnnotationError, DatasetError
from ...io.results import read_boxes
from .annotation_files import image_files_in
from .sequence import Sequence

VERSIONS = ("UAV123", "UAV20L", "UAV123_10fps")


def _dirs(root: Path, version: str | None) -> tuple[Path, Path]:
    versions = [version] if version else [v for v in VERSIONS if (root / "anno" / v).is_dir()] or ["UAV123"]
    return root / "data_seq" / versions[0], root / "anno" / versions[0]


def detect(root: str | os.PathLike) -> bool:
    """Whether ``root`` holds ``data_seq/`` and ``anno/`` (the UAV123 download)."""
    root = Path(root)
    return (root / "data_seq").is_dir() and (root / "anno").is_dir()


def available(root: str | os.PathLike, version: str | None = None) -> tuple[list[str], dict[str, str]]:
    """``(names, skipped)``: every annotated sequence with its image folder, by annotation name,
    and the annotations skipped with the reason."""
    seq_dir, anno_dir = _dirs(Path(root), version)
    if not anno_dir.is_dir():
        raise DatasetError(f"UAV123 layout: annotation folder {anno_dir} not found")
    names, skipped = [], {}
    for f in sorted(anno_dir.glob("*.txt")):
        if (seq_dir / f.stem).is_dir():
            names.append(f.stem)
        else:
            skipped[f.stem] = (f"no image folder {seq_dir / f.stem} (a sub-sequence: its frame range is in "
                               "UAV123's configSeqs.m, which caftrack does not ship)")
    return names, skipped


def load(root: str | os.PathLike, name: str, version: str | None = None) -> Sequence:
    """Sequence ``name``: its images and annotation, ``NaN`` rows marked absent."""
    seq_dir, anno_dir = _dirs(Path(root), version)
    frames = image_files_in(seq_dir / name)
    if not frames:
        raise DatasetError(f"UAV123 sequence {name}: no images in {seq_dir / name}")
    try:
        gt = read_boxes(anno_dir / f"{name}.txt")
    except AnnotationError as exc:
        raise AnnotationError(f"UAV123 sequence {name}: {exc}") from None
    if len(gt) > len(frames):
        raise DatasetError(f"UAV123 sequence {name}: {len(gt)} boxes for {len(frames)} images in {seq_dir / name}")
    return Sequence(name, frames[: len(gt)], gt, benchmark="uav123")
