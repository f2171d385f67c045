"""OTB targets (OTB-2013 / OTB-100) and users' own image folders as :class:`~.sequence.Sequence`
objects (the ``otb`` and ``folders`` layouts of :mod:`caftrack.bench.datasets`).

Which images and which ground-truth rows those are (David: 300-770, Football1: 1-74, Tiger1: from 6,
Jogging-1/-2 sharing one folder, the toolkit ``annotations`` fallback) is
:mod:`caftrack.io.otb`'s business; gray JPEGs come out as BGR ``(H, W, 3)`` (``expand_gray``),
so every tracker of a benchmark gets three channels.

Ground-truth rows with any value <= 0 mark invalid frames; they are kept (scoring skips them).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from ...foundation.errors import DatasetError
from ...foundation.images import image_files
from ...io import otb
from ...io.results import read_boxes
from .sequence import Sequence


def load_otb_sequence(
    root: str | os.PathLike,
    name: str,
    attributes: otb.AttributeSpec = "otb2013",
    annotations: str | os.PathLike | None = None,
) -> Sequence:
    """OTB target ``name`` under ``root``, OPE frames only (:func:`caftrack.io.otb.load_target`:
    the folder, ground-truth file, frame range and annotations fallback), with its flags from
    ``attributes`` (a table name, a mapping, or ``None``: :func:`caftrack.io.otb.attribute_flags`)."""
    frames, gt = otb.load_target(root, name, annotations)
    return Sequence(name, frames, gt, otb.attribute_flags(attributes, [name])[name])


def load_otb(
    root: str | os.PathLike,
    subset: str | Iterable[str] = "otb2013",
    attributes: otb.AttributeSpec = "otb2013",
    annotations: str | os.PathLike | None = None,
) -> list[Sequence]:
    """Load every target of ``subset`` (see :func:`caftrack.io.otb.otb_names`) from ``root``."""
    return [
        load_otb_sequence(root, n, attributes=attributes, annotations=annotations)
        for n in otb.otb_names(subset, root)
    ]


def load_folder_sequence(
    frames_dir: str | os.PathLike,
    groundtruth_file: str | os.PathLike,
    name: str | None = None,
    attributes: Iterable[str] = (),
) -> Sequence:
    """A user's own sequence: images in ``frames_dir`` (jpg/jpeg/png/bmp, sorted by name,
    numbers compared numerically) and one OTB-format ground-truth line per image.
    """
    frames_dir = Path(frames_dir)
    name = name or frames_dir.name
    if not frames_dir.is_dir():
        raise DatasetError(f"sequence {name}: frames folder {frames_dir} not found")
    frames = image_files(frames_dir)
    if not frames:
        raise DatasetError(f"sequence {name}: no images (jpg/jpeg/png/bmp) in {frames_dir}")
    gt = read_boxes(groundtruth_file)
    if len(gt) != len(frames):
        raise DatasetError(
            f"sequence {name}: {groundtruth_file} has {len(gt)} boxes for {len(frames)} images"
        )
    return Sequence(name, tuple(frames), gt, frozenset(attributes))
