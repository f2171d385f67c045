"""The benchmark's sequences: OTB targets (OTB-2013 / OTB-100) and users' own image folders as
:class:`Sequence` objects.

A :class:`Sequence` is a frame source (:class:`caftrack.io.frames.FrameSource`, the contract
every tracking loop reads) of one target's OPE frames, so ``frames[0]`` is the frame the tracker
is initialised on and ``ground_truth[0]`` its box, plus the target's attribute flags. Which
images and which ground-truth rows those are (David: 300-770, Football1: 1-74, Tiger1: from 6,
Jogging-1/-2 sharing one folder, the toolkit ``annotations`` fallback) is
:mod:`caftrack.io.otb`'s business; gray JPEGs come out as BGR ``(H, W, 3)`` (``expand_gray``),
so every tracker of a benchmark gets three channels.

Ground-truth rows with any value <= 0 mark invalid frames; they are kept (scoring skips them).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..foundation.errors import DatasetError, FrameError
from ..foundation.images import image_files
from ..io import otb
from ..io.frames import ImageFolderSource
from ..io.results import read_boxes


class Sequence(ImageFolderSource):
    """One tracking target: its OPE frames, 0-based ground truth and attribute flags. Read-only.

    ``Sequence(name, frames, ground_truth, attributes=frozenset())``: ``frames`` are image
    paths and ``ground_truth`` has one row per frame (:class:`DatasetError` otherwise).
    """

    frames: tuple[Path, ...]
    ground_truth: np.ndarray  # (len(frames), 4) 0-based; invalid rows (any value <= 0 in the file) kept
    attributes: frozenset[str]

    def __init__(self, name: str, frames: Iterable[str | os.PathLike], ground_truth,
                 attributes: Iterable[str] = frozenset()) -> None:
        files = tuple(Path(f) for f in frames)
        if not files:
            raise DatasetError(f"sequence {name}: no frames")
        gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
        if len(gt) != len(files):
            raise DatasetError(f"sequence {name}: {len(gt)} ground-truth boxes for {len(files)} frames")
        gt.setflags(write=False)
        super().__init__(files[0].parent, files, name=name, ground_truth=gt, expand_gray=True)
        self.frames = self.files
        self.attributes = frozenset(attributes)
        self._frozen = True

    def __setattr__(self, key: str, value: Any) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"a Sequence is read-only: cannot set {key}")
        super().__setattr__(key, value)

    def read_frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based) as a BGR ``uint8`` ``(H, W, 3)`` array; gray JPEGs are expanded.

        Raises :class:`FrameError` naming the sequence, the frame and the file when it cannot be
        read or decoded.
        """
        try:
            return super().read_frame(i)
        except FrameError as exc:
            raise FrameError(f"sequence {self.name}: {exc}") from None

    def __repr__(self) -> str:
        attrs = ",".join(a for a in otb.ATTRIBUTES if a in self.attributes)
        return f"Sequence({self.name!r}, {len(self)} frames, attributes={attrs or '-'})"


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
