"""Everything caftrack knows about the OTB benchmark's files, in one place.

OTB-2013 / OTB-100 (Wu, Lim, Yang, CVPR 2013 / TPAMI 2015) as the official toolkit v1.0 lays it
out, and every quirk a reader has to know (the data README lists them):

* **targets**: the 51 OTB-2013 targets (``otb2013.tsv``, toolkit ``configSeqs.m``) and the 100
  OTB-100 ones (``attributes_otb100.tsv``), in benchmark order: :func:`otb_names`;
* **folders and ground-truth files**: target ``Jogging-2`` lives in folder ``Jogging`` with its
  ground truth in ``groundtruth_rect.2.txt`` (also Jogging-1, Skating2-1/-2, Human4-2); every
  other target in ``<name>/groundtruth_rect.txt``: :func:`target_folder`, and back from a folder
  to its target: :func:`target_of_folder`;
* **frame ranges**: ground-truth line ``k`` is image ``start_frame + k - 1`` (David: 300), the
  benchmark ends at ``end_frame`` (Football1: 74 of 81 images) and the one-pass evaluation (OPE)
  starts at ``ope_start_frame`` (Tiger1: 6, toolkit ``initOmit``); a target outside the
  OTB-2013 table starts at its lowest-numbered image (OTB-100's BlurCar1: 247):
  :func:`frame_range`, :func:`ope_ground_truth`;
* **the annotations fallback**: the toolkit's ``anno/<name>.txt`` (full length, one file per
  target, ``Jogging-1.txt``) in an ``annotations`` folder beside the sequences or beside the
  results: :func:`annotation_folders`, :func:`annotation_ground_truth`;
* **attribute tables**: the 11 attribute flags per target (toolkit ``anno/att``; OTB-2013 and
  OTB-100 differ on LR), or a user's TSV in the same layout: :func:`attributes_table`,
  :func:`read_attribute_tsv`, :func:`resolve_attributes`, :func:`attribute_flags`.

:func:`load_target` puts these together: the OPE frames and 0-based ground truth of one target
under a sequences root. The frame sources (:func:`caftrack.io.frames.open_source`), the
benchmark's sequences (:mod:`caftrack.bench.datasets`), the scorer, the report and the command
line all read OTB through this module. It imports only :mod:`caftrack.foundation.images`,
:mod:`caftrack.io.results` and :mod:`caftrack.foundation.errors`.
"""

from __future__ import annotations

import csv
import os
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping, Union

import numpy as np

from ..foundation.errors import AnnotationError, DatasetError, FrameRangeError
from ..foundation.images import IMAGE_SUFFIXES, natural_key
from .results import read_boxes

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
#: the attribute tables shipped with caftrack
TABLES = ("otb2013", "otb100")
#: sub-folders of a sequences root that are not sequences (toolkit annotations)
NOT_SEQUENCES = ("annotations",)
#: the ground-truth file of a target that has its folder to itself
GROUND_TRUTH_FILE = "groundtruth_rect.txt"

#: attribute flags: a table name (:data:`TABLES`), ``{name: flags}``, or ``None`` (no flags)
AttributeSpec = Union[str, Mapping[str, Iterable[str]], None]

_TARGET = re.compile(r"^(?P<base>.+?)[-.](?P<k>\d)$")


# ----------------------------------------------------------------------------- tables


def _read_table(filename: str) -> list[dict[str, str]]:
    text = (resources.files("caftrack") / "data" / filename).read_text(encoding="utf-8")
    return list(csv.DictReader(text.splitlines(), delimiter="\t"))


def _flags(rows: Iterable[Mapping[str, str]]) -> dict[str, frozenset[str]]:
    """``sequence<TAB>IV<TAB>OPR ...`` rows (1 = flagged) as ``name -> frozenset of codes``: the
    one reader of attribute tables, shipped or a user's."""
    return {r["sequence"]: frozenset(a for a in ATTRIBUTES if str(r.get(a, "0")).strip() == "1") for r in rows}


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
    if which not in TABLES:
        raise DatasetError(f"unknown attribute table {which!r}; expected otb2013 or otb100")
    return _flags(_read_table(f"attributes_{which}.tsv"))


def read_attribute_tsv(path: str | os.PathLike) -> dict[str, frozenset[str]]:
    """A ``sequence<TAB>IV<TAB>OPR ...`` flag table (the layout of the toolkit-derived
    ``attributes_otb2013.tsv``) as ``name -> frozenset of codes``."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise DatasetError(f"attribute table {path} cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise DatasetError(f"attribute table {path} is not UTF-8 text (byte {exc.start}): save it as UTF-8") from None
    rows = list(csv.DictReader(lines, delimiter="\t"))
    if not rows or "sequence" not in rows[0]:
        raise DatasetError(f"attribute table {path} needs a header 'sequence<TAB>IV<TAB>...'")
    unknown = [c for c in rows[0] if c is not None and c != "sequence" and c not in ATTRIBUTES]
    if unknown:
        raise DatasetError(f"attribute table {path}: unknown column(s) {', '.join(unknown)}; the attributes are "
                           f"{', '.join(ATTRIBUTES)}")
    for lineno, r in enumerate(rows, start=2):
        bad = [f"{a}={r[a]!r}" for a in ATTRIBUTES if a in r and str(r[a]).strip() not in ("0", "1")]
        if bad:
            raise DatasetError(f"attribute table {path} line {lineno}: {', '.join(bad)}: each flag is 0 or 1")
    return _flags(rows)


def resolve_attributes(spec: str | None) -> AttributeSpec:
    """``otb2013``/``otb100`` (table name, returned as is), a TSV path (read), or ``None``."""
    if spec is None or spec in TABLES:
        return spec
    return read_attribute_tsv(spec)


def attribute_flags(spec: AttributeSpec, names: Iterable[str]) -> dict[str, frozenset[str]]:
    """``name -> flags`` for ``names`` from ``spec`` (a table name, a mapping, or ``None`` for
    no flags); a name the table lacks has none."""
    if spec is None:
        return {n: frozenset() for n in names}
    table = spec if isinstance(spec, Mapping) else attributes_table(spec)
    return {n: frozenset(table.get(n, ())) for n in names}


# ----------------------------------------------------------------------------- targets


def otb_names(subset: str | Iterable[str] = "otb2013", root: str | os.PathLike | None = None) -> list[str]:
    """Target names of a subset, in benchmark order.

    ``"otb2013"``: the 51 OTB-2013 targets (order of ``otb2013.tsv``); ``"otb100"``: the 100
    OTB-100 targets (from ``attributes_otb100.tsv``); ``"available"``: the OTB-2013 and OTB-100
    targets whose folder exists under ``root``; otherwise a comma-separated string or a list
    of names, each made canonical (:func:`canonical_target`; duplicates dropped, the first kept).
    A name is a folder of the sequences root: an entry that is a path (``/data/otb/Tiny``,
    ``../x/Tiny``) raises :class:`DatasetError` saying which root and name to give instead.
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
                raise DatasetError(f"no sequences to run: {root} holds no OTB-style sequence folder (img/ and a "
                                   "ground truth)"
                                   + (f" (skipped {why})" if why else ""))
            return names
        items: list = key.split(",")
    else:
        items = list(subset)
    names = [canonical_target(str(n)) for n in items if str(n).strip()]
    if not names:
        raise DatasetError(f"subset {subset!r} names no sequences")
    return list(dict.fromkeys(names))


def canonical_target(name: str) -> str:
    """The benchmark's name of subset entry ``name``: stripped, and ``<base>.<k>`` written
    ``<base>-<k>`` where that is an OTB target (got10k's ``Jogging.1`` is ``Jogging-1``).

    A sequence is named by its folder under the sequences root, never by a path: an entry holding
    ``/`` or ``\\`` (but at its end: ``Crossing/`` is ``Crossing``), or ``.`` / ``..``, raises
    :class:`DatasetError` naming the root and the name to give instead (nothing is read from, or
    written beside, a folder outside the root)."""
    n = str(name).strip()
    bare = n.rstrip("/\\")
    if bare and "/" not in bare and "\\" not in bare and bare not in (".", ".."):
        n = bare  # a folder name with a trailing slash (shell completion): the name
    if "/" in n or "\\" in n or n in (".", ".."):
        p = Path(n.replace("\\", "/"))
        hint = (f": give its folder's parent as the root and its name in the subset (--root {p.parent} "
                f"--subset {p.name})") if p.name not in ("", ".", "..") else ""
        raise DatasetError(f"subset entry {n[:200]!r} is a path, not a sequence name{hint}")
    m = _TARGET.match(n)
    if m and "." in n[len(m["base"]):] and f"{m['base']}-{m['k']}" in set(known_targets()):
        return f"{m['base']}-{m['k']}"
    return n


def known_targets() -> list[str]:
    """Every OTB-2013 and OTB-100 target, OTB-2013's first (the pool ``available`` draws from)."""
    return list(dict.fromkeys(list(otb2013_frames()) + list(attributes_table("otb100"))))


def target_folder(name: str, root: str | os.PathLike) -> tuple[str, str]:
    """Folder and ground-truth file name of target ``name`` under ``root``:
    ``Jogging-2 -> ("Jogging", "groundtruth_rect.2.txt")``, ``Car4 -> ("Car4", "groundtruth_rect.txt")``.

    A name ending in ``-<k>`` / ``.<k>`` (one digit) is a target sharing its folder, unless a
    folder of that very name exists."""
    m = _TARGET.match(name)
    if m and not (Path(root) / name).is_dir():
        return m["base"], f"groundtruth_rect.{m['k']}.txt"
    return name, GROUND_TRUTH_FILE


def target_of_folder(folder: str | os.PathLike) -> str | None:
    """The OTB target an OTB sequence folder stands for, or ``None``.

    ``folder``'s name when that is an OTB-2013 / OTB-100 target with its ``groundtruth_rect.txt``
    in the folder; else the first ``<name>-<k>`` target (Jogging-1, Jogging-2, Skating2-1,
    Human4-2, ...) whose ``groundtruth_rect.<k>.txt`` is there.
    """
    folder = Path(folder)
    known = set(known_targets())
    name = folder.name
    if name in known and (folder / GROUND_TRUTH_FILE).is_file():
        return name
    for k in range(1, 10):
        if f"{name}-{k}" in known and (folder / f"groundtruth_rect.{k}.txt").is_file():
            return f"{name}-{k}"
    return None


def ground_truth_file(folder: str | os.PathLike) -> Path | None:
    """The ground truth of a sequence folder that is not a known target: ``groundtruth_rect.txt``
    if present, else the first ``groundtruth_rect*.txt`` (Jogging's ``.1``), else ``None``."""
    folder = Path(folder)
    exact = folder / GROUND_TRUTH_FILE
    if exact.is_file():
        return exact
    cands = sorted(folder.glob("groundtruth_rect*.txt"), key=lambda f: natural_key(f.name))
    return cands[0] if cands else None


def available_targets(root: str | os.PathLike | None) -> tuple[list[str], dict[str, str]]:
    """The sequences under ``root``: the OTB-2013 / OTB-100 targets with a folder there, in benchmark
    order, then every other OTB-style folder (``img/`` and a ground truth, in the folder or in an
    ``annotations`` folder beside it) by name, as its own sequence with all its annotated frames; and
    the sub-folders skipped, with the reason (``{folder: reason}``).

    A folder of an OTB target's name holds that target (``Jogging`` holds Jogging-1 and Jogging-2);
    hidden folders and ``annotations`` are not sequences and are not reported.
    """
    if root is None:
        raise DatasetError("subset 'available' needs the sequences root folder")
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"sequences root {root} is not a folder")
    names, used = [], set()
    for n in known_targets():
        folder = target_folder(n, root)[0]
        if (root / folder).is_dir():
            names.append(n)
            used.add(folder)
    skipped = {}
    own = []  # OTB-style folders of any other name: all their images, one ground-truth box each
    for d in sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: natural_key(p.name)):
        if d.name in used or d.name.startswith(".") or d.name in NOT_SEQUENCES:
            continue
        if not (d / "img").is_dir():
            skipped[d.name] = "no img/ folder: not an OTB sequence"
        elif ground_truth_file(d) is None and not any((a / f"{d.name}.txt").is_file()
                                                      for a in annotation_folders(root)):
            skipped[d.name] = "no groundtruth_rect*.txt and no annotations/<name>.txt"
        else:
            own.append(d.name)
    return names + own, skipped


# ----------------------------------------------------------------------------- frame ranges


def frame_range(name: str, first_image: int = 1, n_boxes: int = 0) -> tuple[int, int, int]:
    """``(start_frame, end_frame, ope_start_frame)`` of target ``name`` (image numbers).

    From the OTB-2013 table; any other target starts at ``first_image`` (its lowest-numbered
    image) and runs for its ``n_boxes`` ground-truth lines, OPE from the start."""
    row = otb2013_frames().get(name)
    if row is None:
        return (first_image, first_image + n_boxes - 1, first_image)
    return row


def ope_ground_truth(name: str, gt: np.ndarray, path: str | os.PathLike, first_image: int = 1) -> np.ndarray:
    """The rows of ``gt`` (target ``name``'s full ground truth, read from ``path``) that belong to
    the OPE frames (Tiger1: from line 6). A row count that does not fit the benchmark's frame
    range raises :class:`~caftrack.foundation.errors.FrameRangeError` naming the file."""
    start, end, ope = frame_range(name, first_image, len(gt))
    n_expected = end - start + 1
    if len(gt) != n_expected:
        raise FrameRangeError(
            f"sequence {name}: {path} has {len(gt)} boxes, the benchmark expects {n_expected} "
            f"(frames {start}-{end}): a folder named like an OTB target is read with the benchmark's frame "
            f"range; to track a folder of your own under this name, rename the folder (any other name "
            f"takes all its images and one box per image)"
        )
    return gt[ope - start:]


# ----------------------------------------------------------------------------- annotations


def annotation_folders(near: str | os.PathLike) -> list[Path]:
    """The toolkit ``annotations`` folders beside ``near``: ``near/annotations`` and
    ``near/../annotations``, those that exist, in that order.

    A sequences root finds its own (``sequences/../annotations`` in the OTB layout); a results
    folder ``results/<Tracker>`` passes its parent (``results/../annotations``)."""
    near = Path(near)
    return [d for d in (near / "annotations", near.parent / "annotations") if d.is_dir()]


def annotation_ground_truth(annotations: str | os.PathLike, name: str) -> np.ndarray:
    """A toolkit ``anno/<name>.txt`` (full length) as 0-based boxes of the OPE frames (Tiger1: 6-354)."""
    path = Path(annotations) / f"{name}.txt"
    if not path.is_file():
        raise DatasetError(f"sequence {name}: annotation {path} not found")
    return ope_ground_truth(name, read_boxes(path), path)


def _numbered_images(img_dir: Path) -> dict[int, Path]:
    out: dict[int, Path] = {}
    for p in img_dir.iterdir():
        if p.suffix.lower() in IMAGE_SUFFIXES and p.stem.isdecimal():
            out.setdefault(int(p.stem), p)
    return out


def count_images(root: str | os.PathLike, name: str) -> int:
    """How many numbered images target ``name``'s ``img/`` folder under ``root`` holds (0 if none)."""
    img_dir = Path(root) / target_folder(name, root)[0] / "img"
    return len(_numbered_images(img_dir)) if img_dir.is_dir() else 0


def load_target(
    root: str | os.PathLike, name: str, annotations: str | os.PathLike | None = None
) -> tuple[tuple[Path, ...], np.ndarray]:
    """``(frames, ground_truth)`` of OTB target ``name`` under ``root``: the image files of the
    OPE frames and their 0-based boxes (one row per frame).

    Images are ``root/<folder>/img/<number>.<ext>`` (:func:`target_folder`); the ground truth is
    the folder's file, else ``annotations/<name>.txt`` (``annotations`` given, else
    :func:`annotation_folders` of ``root``). Frame range per :func:`frame_range`. Missing images
    or ground truth raise :class:`DatasetError`, a ground truth that does not fit the frame range
    :class:`~caftrack.foundation.errors.FrameRangeError`, a malformed line :class:`AnnotationError`.
    """
    root = Path(root)
    folder, gt_name = target_folder(name, root)
    seq_dir = root / folder
    img_dir = seq_dir / "img"
    if not img_dir.is_dir():
        raise DatasetError(f"sequence {name}: image folder {img_dir} not found")
    gt_path = seq_dir / gt_name
    if not gt_path.is_file():
        dirs = [Path(annotations)] if annotations is not None else annotation_folders(root)
        for cand in (d / f"{name}.txt" for d in dirs):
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
    first = min(images) if images else 1
    ope_gt = ope_ground_truth(name, gt, gt_path, first)
    start, end, ope = frame_range(name, first, len(gt))
    missing = [i for i in range(start, end + 1) if i not in images]
    if missing:
        few = ", ".join(str(i) for i in missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise DatasetError(
            f"sequence {name}: {len(missing)} of images {start}-{end} missing in {img_dir} ({few})"
        )
    return tuple(images[i] for i in range(ope, end + 1)), ope_gt
