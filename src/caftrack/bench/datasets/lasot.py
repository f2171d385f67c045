"""The LaSOT layout (Fan et al., "LaSOT: A High-quality Benchmark for Large-scale Single Object
Tracking", CVPR 2019), as its download unpacks::

    ROOT/<class>/<class>-<n>/img/00000001.jpg ...   the frames
    ROOT/<class>/<class>-<n>/groundtruth.txt        one 1-based "x,y,w,h" line per frame, comma separated
    ROOT/<class>/<class>-<n>/full_occlusion.txt     one line of comma-separated 0/1, one per frame
    ROOT/<class>/<class>-<n>/out_of_view.txt        the same for out of view
    ROOT/<class>/<class>-<n>/nlp.txt                the language description (not read)

``ROOT`` may also be one class folder, or a flat folder of ``<class>-<n>`` folders. A frame is
absent (:attr:`Sequence.absent`) where either flag is 1, the rule of pytracking's LaSOT dataset
(``target_visible = ~full_occlusion & ~out_of_view``) and of the LaSOT toolkit's ``annos/absent``
files; both flags are kept in :attr:`Sequence.labels`.
"""

from __future__ import annotations

import os
from pathlib import Path

from ...foundation.errors import AnnotationError, DatasetError
from ...io.results import read_boxes
from .annotation_files import image_files_in, read_flags, sub_folders
from .sequence import Sequence

FLAGS = ("full_occlusion", "out_of_view")


def _is_sequence(d: Path) -> bool:
    return (d / "img").is_dir() and (d / "groundtruth.txt").is_file() and (d / "full_occlusion.txt").is_file()


def _sequence_dirs(root: Path) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for d in sub_folders(root):
        if _is_sequence(d):
            out.setdefault(d.name, d)
        else:
            for s in sub_folders(d):
                if _is_sequence(s):
                    out.setdefault(s.name, s)
    return out


def detect(root: str | os.PathLike) -> bool:
    """Whether ``root`` holds LaSOT sequence folders (``img/``, ``groundtruth.txt``,
    ``full_occlusion.txt``), directly or one class folder down."""
    return bool(_sequence_dirs(Path(root)))


def available(root: str | os.PathLike) -> tuple[list[str], dict[str, str]]:
    """``(names, skipped)``: every LaSOT sequence under ``root`` (``airplane-1`` ...)."""
    return list(_sequence_dirs(Path(root))), {}


def load(root: str | os.PathLike, name: str) -> Sequence:
    """Sequence ``name`` (``<class>-<n>``): frames, ground truth, both flags, absent = either."""
    root = Path(root)
    d = root / name.rsplit("-", 1)[0] / name
    if not _is_sequence(d):
        d = root / name
    if not _is_sequence(d):
        raise DatasetError(f"LaSOT sequence {name}: no folder with img/, groundtruth.txt and full_occlusion.txt "
                           f"under {root}")
    frames = image_files_in(d / "img")
    try:
        gt = read_boxes(d / "groundtruth.txt")
    except AnnotationError as exc:
        raise AnnotationError(f"LaSOT sequence {name}: {exc}") from None
    if len(frames) < len(gt):
        raise DatasetError(f"LaSOT sequence {name}: {len(gt)} boxes for {len(frames)} images in {d / 'img'}")
    flags = {f: read_flags(d / f"{f}.txt", len(gt), f"LaSOT sequence {name}") > 0 for f in FLAGS}
    return Sequence(name, frames[: len(gt)], gt, absent=flags["full_occlusion"] | flags["out_of_view"],
                    labels=flags, benchmark="lasot")
