"""OTB sequences (OTB-2013 / OTB-100) and users' own image folders as :class:`Sequence` objects.

Frame ranges follow the official toolkit v1.0 (``configSeqs.m`` and ``initOmit``), shipped as
``caftrack/data/otb2013.tsv``: ground-truth line ``k`` is image ``start_frame + k - 1`` and the
one-pass evaluation (OPE) starts at ``ope_start_frame``. A :class:`Sequence` holds the OPE
frames only, so ``frames[0]`` is the frame the tracker is initialised on and
``ground_truth[0]`` its box. Quirks handled (see the data README):

* delimiters: comma, tab or spaces in ground-truth files (:func:`caftrack.io.results.read_boxes`);
* gray and RGB JPEGs (``read_frame`` always returns BGR ``(H, W, 3)``);
* David: images 0001-0770, ground truth and OPE cover 300-770;
* Football1: 81 images, the benchmark uses frames 1-74;
* Jogging-1 / Jogging-2 (also Skating2-1/-2, Human4-2): one ``Jogging`` folder, ground truth in
  ``groundtruth_rect.1.txt`` / ``groundtruth_rect.2.txt``;
* Tiger1: OPE starts at image 6 (toolkit ``initOmit``), so frames and ground truth start there;
* no ground truth in the folder: falls back to a toolkit ``annotations/<name>.txt`` (full
  length, sliced as above).

Ground-truth rows with any value <= 0 mark invalid frames; they are kept (scoring skips them).
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping

import cv2
import numpy as np

from ..boxes import Box, as_box
from ..errors import AnnotationError, DatasetError, FrameError
from ..io.frames import IMAGE_SUFFIXES, _natural_key, read_image
from ..io.results import read_boxes

#: the 11 OTB attributes, in the order of the benchmark paper's tables
ATTRIBUTES = ("IV", "OPR", "SV", "OCC", "DEF", "MB", "FM", "IPR", "OV", "BC", "LR")
#: full names of :data:`ATTRIBUTES`
ATTRIBUTE_NAMES = {
    "IV": "illumination variation",
    "OPR": "out-of-plane rotation",
    "SV": "scale variation",
    "OCC": "occlusion",
    "DEF": "deformation",
    "MB": "motion blur",
    "FM": "fast motion",
    "IPR": "in-plane rotation",
    "OV": "out of view",
    "BC": "background clutters",
    "LR": "low resolution",
}
SUBSETS = ("otb2013", "otb100", "available")


@dataclass(frozen=True, eq=False)
class Sequence:
    """One tracking target: its OPE frames, 0-based ground truth and attribute flags."""

    name: str
    frames: tuple[Path, ...]
    ground_truth: np.ndarray  # (len(frames), 4) 0-based; invalid rows (any value <= 0 in the file) kept
    attributes: frozenset[str] = frozenset()

    def __post_init__(self):
        if not self.frames:
            raise DatasetError(f"sequence {self.name}: no frames")
        gt = np.array(self.ground_truth, dtype=float).reshape(-1, 4)
        if len(gt) != len(self.frames):
            raise DatasetError(
                f"sequence {self.name}: {len(gt)} ground-truth boxes for {len(self.frames)} frames"
            )
        gt.setflags(write=False)
        object.__setattr__(self, "ground_truth", gt)
        object.__setattr__(self, "frames", tuple(Path(f) for f in self.frames))
        object.__setattr__(self, "attributes", frozenset(self.attributes))

    def __len__(self) -> int:
        return len(self.frames)

    def __repr__(self) -> str:
        attrs = ",".join(a for a in ATTRIBUTES if a in self.attributes)
        return f"Sequence({self.name!r}, {len(self)} frames, attributes={attrs or '-'})"

    def init_box(self) -> Box:
        """The 0-based box of the first OPE frame (the toolkit's ``init_rect``)."""
        return as_box(self.ground_truth[0])

    def read_frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based) as a BGR ``uint8`` ``(H, W, 3)`` array; gray JPEGs are expanded.

        Raises :class:`FrameError` naming the file when it cannot be read or decoded.
        """
        try:
            img = read_image(self.frames[i])
        except FrameError as exc:
            raise FrameError(f"sequence {self.name}: {exc}") from None
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return img


# ----------------------------------------------------------------------------- tables


def _read_table(filename: str) -> list[dict[str, str]]:
    text = resources.files("caftrack").joinpath("data", filename).read_text(encoding="utf-8")
    return list(csv.DictReader(text.splitlines(), delimiter="\t"))


@lru_cache(maxsize=None)
def otb2013_frames() -> dict[str, tuple[int, int, int]]:
    """``name -> (start_frame, end_frame, ope_start_frame)`` for the 51 OTB-2013 targets.

    From toolkit v1.0 ``configSeqs.m`` (image range of the ground truth) and ``initOmit``
    (Tiger1's OPE starts at frame 6).
    """
    return {
        r["sequence"]: (int(r["start_frame"]), int(r["end_frame"]), int(r["ope_start_frame"]))
        for r in _read_table("otb2013.tsv")
    }


@lru_cache(maxsize=None)
def attributes_table(which: str = "otb2013") -> dict[str, frozenset[str]]:
    """``name -> frozenset of attribute codes`` from the toolkit's ``anno/att`` flags.

    ``which`` is ``"otb2013"`` (51 targets) or ``"otb100"`` (100 targets; differs on LR).
    """
    if which not in ("otb2013", "otb100"):
        raise DatasetError(f"unknown attribute table {which!r}; expected otb2013 or otb100")
    out = {}
    for r in _read_table(f"attributes_{which}.tsv"):
        out[r["sequence"]] = frozenset(a for a in ATTRIBUTES if r[a].strip() == "1")
    return out


def otb_names(subset: str | Iterable[str] = "otb2013", root: str | os.PathLike | None = None) -> list[str]:
    """Target names of a subset, in benchmark order.

    ``"otb2013"``: the 51 OTB-2013 targets (order of ``otb2013.tsv``); ``"otb100"``: the 100
    OTB-100 targets (from ``attributes_otb100.tsv``); ``"available"``: the OTB-2013 and OTB-100
    targets whose folder exists under ``root``; otherwise a comma-separated string or a list
    of names, returned as given (duplicates dropped).
    """
    if isinstance(subset, str):
        key = subset.strip()
        if key == "otb2013":
            return list(otb2013_frames())
        if key == "otb100":
            return list(attributes_table("otb100"))
        if key == "available":
            names, skipped = available_targets(root)
            if not names:
                why = "; ".join(f"{d}: {r}" for d, r in skipped.items())
                raise DatasetError(f"no sequences to run: {root} holds no OTB-2013 / OTB-100 sequence folder"
                                   + (f" (skipped {why})" if why else ""))
            return names
        items = key.split(",")
    else:
        items = list(subset)
    names = [str(n).strip() for n in items if str(n).strip()]
    if not names:
        raise DatasetError(f"subset {subset!r} names no sequences")
    return list(dict.fromkeys(names))


#: sub-folders of a sequences root that are not sequences (toolkit annotations)
NOT_SEQUENCES = ("annotations",)


def available_targets(root: str | os.PathLike | None) -> tuple[list[str], dict[str, str]]:
    """The OTB-2013 / OTB-100 targets with a folder under ``root``, in benchmark order, and the
    other sub-folders of ``root`` with the reason each was skipped (``{folder: reason}``).

    A folder counts when its name is a target's (``Jogging`` holds Jogging-1 and Jogging-2);
    hidden folders and ``annotations`` are not sequences and are not reported.
    """
    if root is None:
        raise DatasetError("subset 'available' needs the sequences root folder")
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"sequences root {root} is not a folder")
    pool = dict.fromkeys(list(otb2013_frames()) + list(attributes_table("otb100")))
    names, used = [], set()
    for n in pool:
        folder = _folder_and_gt(n, root)[0]
        if (root / folder).is_dir():
            names.append(n)
            used.add(folder)
    skipped = {}
    for d in sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: _natural_key(p.name)):
        if d.name in used or d.name.startswith(".") or d.name in NOT_SEQUENCES:
            continue
        if not (d / "img").is_dir():
            skipped[d.name] = "no img/ folder: not an OTB sequence"
        else:
            skipped[d.name] = f"not an OTB-2013 / OTB-100 target name (run it with --subset {d.name})"
    return names, skipped


# ----------------------------------------------------------------------------- loaders

_TARGET = re.compile(r"^(?P<base>.+?)[-.](?P<k>\d)$")


def _folder_and_gt(name: str, root: Path) -> tuple[str, str]:
    """Folder and ground-truth file name of a target: ``Jogging-2 -> (Jogging, groundtruth_rect.2.txt)``."""
    m = _TARGET.match(name)
    if m and not (root / name).is_dir():
        return m["base"], f"groundtruth_rect.{m['k']}.txt"
    return name, "groundtruth_rect.txt"


def _numbered_images(img_dir: Path) -> dict[int, Path]:
    out: dict[int, Path] = {}
    for p in img_dir.iterdir():
        if p.suffix.lower() in IMAGE_SUFFIXES and p.stem.isdigit():
            out.setdefault(int(p.stem), p)
    return out


def _annotation_candidates(root: Path, name: str, annotations) -> list[Path]:
    dirs = [Path(annotations)] if annotations is not None else [root / "annotations", root.parent / "annotations"]
    return [d / f"{name}.txt" for d in dirs]


def _attrs_for(name: str, attributes) -> frozenset[str]:
    if attributes is None:
        return frozenset()
    if isinstance(attributes, Mapping):
        return frozenset(attributes.get(name, frozenset()))
    return attributes_table(attributes).get(name, frozenset())


def load_otb_sequence(
    root: str | os.PathLike,
    name: str,
    attributes: str | Mapping[str, frozenset[str]] | None = "otb2013",
    annotations: str | os.PathLike | None = None,
) -> Sequence:
    """Load OTB target ``name`` from ``root/<folder>/img`` + ground truth, OPE frames only.

    Frame range per toolkit v1.0: ground-truth line ``k`` is image ``start_frame + k - 1``
    (David: 300), the benchmark ends at ``end_frame`` (Football1: 74 of 81 images) and OPE starts
    at ``ope_start_frame`` (Tiger1: 6). Targets not in the OTB-2013 table start at the
    lowest-numbered image in ``img/`` (some OTB-100 folders, e.g. BlurCar1, do not start at 1)
    and run for as many frames as the ground truth has lines. Ground truth is read from the folder
    (``groundtruth_rect.txt`` or ``groundtruth_rect.<k>.txt``), else from ``annotations/<name>.txt``
    (``annotations`` folder, default ``root/annotations`` or ``root/../annotations``).
    Missing images or a ground-truth/frame-count mismatch raise :class:`DatasetError`.
    """
    root = Path(root)
    folder, gt_name = _folder_and_gt(name, root)
    seq_dir = root / folder
    img_dir = seq_dir / "img"
    if not img_dir.is_dir():
        raise DatasetError(f"sequence {name}: image folder {img_dir} not found")
    gt_path = seq_dir / gt_name
    if not gt_path.is_file():
        for cand in _annotation_candidates(root, name, annotations):
            if cand.is_file():
                gt_path = cand
                break
        else:
            raise DatasetError(f"sequence {name}: no ground truth {gt_path} and no annotations/{name}.txt")
    try:
        gt = read_boxes(gt_path)
    except AnnotationError as exc:
        raise AnnotationError(f"sequence {name}: {exc}") from None
    if len(gt) == 0:
        raise DatasetError(f"sequence {name}: ground truth {gt_path} is empty")

    images = _numbered_images(img_dir)
    row = otb2013_frames().get(name)
    if row is None:
        first = min(images) if images else 1
        row = (first, first + len(gt) - 1, first)
    start, end, ope = row
    n_expected = end - start + 1
    if len(gt) != n_expected:
        raise DatasetError(
            f"sequence {name}: {gt_path} has {len(gt)} boxes, the benchmark expects "
            f"{n_expected} (frames {start}-{end})"
        )
    missing = [i for i in range(start, end + 1) if i not in images]
    if missing:
        few = ", ".join(str(i) for i in missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise DatasetError(
            f"sequence {name}: {len(missing)} of images {start}-{end} missing in {img_dir} ({few})"
        )
    frames = tuple(images[i] for i in range(ope, end + 1))
    return Sequence(name, frames, gt[ope - start:], _attrs_for(name, attributes))


def load_otb(
    root: str | os.PathLike,
    subset: str | Iterable[str] = "otb2013",
    attributes: str | Mapping[str, frozenset[str]] | None = "otb2013",
    annotations: str | os.PathLike | None = None,
) -> list[Sequence]:
    """Load every target of ``subset`` (see :func:`otb_names`) from ``root``."""
    return [
        load_otb_sequence(root, n, attributes=attributes, annotations=annotations)
        for n in otb_names(subset, root)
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
    frames = sorted(
        (p for p in frames_dir.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
        key=lambda p: _natural_key(p.name),
    )
    if not frames:
        raise DatasetError(f"sequence {name}: no images (jpg/jpeg/png/bmp) in {frames_dir}")
    gt = read_boxes(groundtruth_file)
    if len(gt) != len(frames):
        raise DatasetError(
            f"sequence {name}: {groundtruth_file} has {len(gt)} boxes for {len(frames)} images"
        )
    return Sequence(name, tuple(frames), gt, frozenset(attributes))
