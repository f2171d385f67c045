"""The GOT-10k layout (Huang, Zhao, Huang, "GOT-10k: A Large High-Diversity Benchmark for Generic
Object Tracking in the Wild", TPAMI 2021), as its download unpacks and the got10k toolkit
(``got10k.datasets.GOT10k``) reads it::

    ROOT/<split>/list.txt                        the sequence names (optional here)
    ROOT/<split>/GOT-10k_Val_000001/00000001.jpg ...
    ROOT/<split>/GOT-10k_Val_000001/groundtruth.txt    one 0-based "x,y,w,h" line per frame (test: the first only)
    ROOT/<split>/GOT-10k_Val_000001/absence.label      one 0/1 a line: 1 = the target is absent
    ROOT/<split>/GOT-10k_Val_000001/cover.label        0..8 a line: the visible fraction in eighths (0 = none)
    ROOT/<split>/GOT-10k_Val_000001/cut_by_image.label one 0/1 a line
    ROOT/<split>/GOT-10k_Val_000001/meta_info.ini      "key: value" lines: resolution, object_class, ...

``ROOT`` is the split folder (``val``) or the dataset folder holding ``val/`` (then ``val`` is read;
``split`` picks another). Boxes are GOT-10k's continuous 0-based coordinates, caftrack's boxes as
they are. :attr:`Sequence.absent` is ``absence.label``; ``cover``, ``absence`` and ``cut_by_image`` are
in :attr:`Sequence.labels` (the got10k toolkit scores frames with ``cover > 0``:
:mod:`caftrack.bench.measures.got10k`) and ``meta_info.ini`` in :attr:`Sequence.meta`. The test
split's ground truth holds only the first box: such a sequence is skipped (its scores come from the
GOT-10k server).
"""

from __future__ import annotations

import os
from pathlib import Path

from ...foundation.errors import AnnotationError, DatasetError
from ...io.results import read_box_values
from .annotation_files import image_files_in, read_flags, read_key_values, sub_folders
from .sequence import Sequence

LABELS = ("absence", "cover", "cut_by_image")


def _split_dir(root: Path, split: str = "val") -> Path:
    return root / split if (root / split).is_dir() and not _sequences(root) else root


def _sequences(folder: Path) -> list[Path]:
    return [d for d in sub_folders(folder) if (d / "groundtruth.txt").is_file() and
            ((d / "absence.label").is_file() or (d / "meta_info.ini").is_file())]


def detect(root: str | os.PathLike) -> bool:
    """Whether ``root`` (or its ``val/``) holds GOT-10k sequence folders (``groundtruth.txt`` with
    ``absence.label`` or ``meta_info.ini``)."""
    return bool(_sequences(_split_dir(Path(root))))


def available(root: str | os.PathLike, split: str = "val") -> tuple[list[str], dict[str, str]]:
    """``(names, skipped)``: the sequences of ``list.txt`` (else every sequence folder) whose ground
    truth has a box per frame; the others skipped with the reason."""
    folder = _split_dir(Path(root), split)
    dirs = {d.name: d for d in _sequences(folder)}
    listed = folder / "list.txt"
    order = [n.strip() for n in listed.read_text(encoding="utf-8").splitlines() if n.strip()] \
        if listed.is_file() else list(dirs)
    names, skipped = [], {}
    for n in order:
        d = dirs.get(n)
        if d is None:
            skipped[n] = f"listed in {listed} but no sequence folder {folder / n}"
            continue
        n_boxes = sum(1 for line in (d / "groundtruth.txt").read_text(encoding="utf-8").splitlines() if line.strip())
        if n_boxes == 1 and len(image_files_in(d)) > 1:
            skipped[n] = "its ground truth holds the first box only (the test split: scored by the GOT-10k server)"
        else:
            names.append(n)
    return names, skipped


def load(root: str | os.PathLike, name: str, split: str = "val") -> Sequence:
    """Sequence ``name``: frames, ground truth, the three label files, ``meta_info.ini``."""
    d = _split_dir(Path(root), split) / name
    if not (d / "groundtruth.txt").is_file():
        raise DatasetError(f"GOT-10k sequence {name}: {d / 'groundtruth.txt'} not found")
    frames = image_files_in(d)
    try:
        # 0-based already ((0, 0) is the image's top-left corner): caftrack's boxes as written
        gt = read_box_values(d / "groundtruth.txt")
    except AnnotationError as exc:
        raise AnnotationError(f"GOT-10k sequence {name}: {exc}") from None
    if len(gt) != len(frames):
        raise DatasetError(f"GOT-10k sequence {name}: {len(gt)} boxes for {len(frames)} images in {d}")
    labels = {k: read_flags(d / f"{k}.label", len(gt), f"GOT-10k sequence {name}")
              for k in LABELS if (d / f"{k}.label").is_file()}
    absent = labels["absence"] > 0 if "absence" in labels else None
    return Sequence(name, frames, gt, absent=absent, labels=labels, benchmark="got10k",
                    meta=read_key_values(d / "meta_info.ini", f"GOT-10k sequence {name}"))
