"""One-pass evaluation (OPE) scoring, exactly as the official OTB toolkit v1.0.

The rules (``calcSeqErrRobust.m``, ``calcRectInt.m``, ``genPerfMat.m``):

1. result rows with a NaN, ``w <= 0`` or ``h <= 0`` take the previous frame's (already repaired)
   box, from frame 2 on; then frame 1 of the result is set to the ground truth;
2. overlap = inclusive-pixel IoU (:func:`caftrack.boxes.iou_many`); centre = ``x + (w-1)/2``,
   error = Euclidean centre distance;
3. ground-truth rows with any value <= 0 (in the 1-based file) are invalid: IoU -1 and error
   -1, and they stay in the denominator. (So an invalid frame never counts for success but,
   since ``-1 <= t``, always counts for precision, as in the toolkit.);
4. success(t) = fraction of frames with IoU ``>`` t for ``t = 0:0.05:1`` (21 thresholds),
   AUC = mean of the 21 values; precision(t) = fraction with error ``<=`` t for ``t = 0:50``,
   precision score = precision(20);
5. overall curves = mean of the per-sequence curves; an attribute's curves = mean over the
   sequences having that attribute.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from ..boxes import centers, iou_many, valid_ground_truth
from ..errors import AnnotationError, DatasetError
from ..io.results import read_boxes
from .datasets import ATTRIBUTES, Sequence, attributes_table, otb2013_frames, otb_names


def _matlab_colon(a: float, d: float, b: float) -> np.ndarray:
    """MATLAB's ``a:d:b``: the first half is ``a + k*d``, the second half ``b - k*d``, and the
    middle element of an odd-length range is ``(a+b)/2`` (MathWorks' ``colonop``)."""
    n = int(np.floor((b - a) / d + 1e-10))
    v = np.empty(n + 1)
    k = np.arange(n // 2 + 1)
    v[k] = a + k * d
    v[n - k] = b - k * d
    if n % 2 == 0:
        v[n // 2] = (a + b) / 2
    return v


#: overlap thresholds, bit-for-bit MATLAB's ``0:0.05:1`` (e.g. 0.6499999999999999, not 0.65000000000000002)
SUCCESS_THRESHOLDS = _matlab_colon(0.0, 0.05, 1.0)
#: centre-error thresholds in pixels, ``0:50``
PRECISION_THRESHOLDS = np.arange(51, dtype=float)
SUCCESS_THRESHOLDS.setflags(write=False)
PRECISION_THRESHOLDS.setflags(write=False)
#: index of the 20-pixel precision score in :data:`PRECISION_THRESHOLDS`
PRECISION_AT = 20



@dataclass(frozen=True, eq=False)
class SequenceScore:
    """Per-sequence OPE scores: the two curves and the per-frame IoU / centre error."""

    name: str
    success: np.ndarray  # (21,) fraction of frames with IoU > SUCCESS_THRESHOLDS
    precision: np.ndarray  # (51,) fraction of frames with error <= PRECISION_THRESHOLDS
    ious: np.ndarray  # (n,) -1 on invalid ground-truth frames
    errors: np.ndarray  # (n,) pixels, -1 on invalid ground-truth frames

    @property
    def auc(self) -> float:
        """Area under the success plot = mean success over the 21 thresholds."""
        return float(np.mean(self.success))

    @property
    def precision20(self) -> float:
        """Precision at 20 pixels."""
        return float(self.precision[PRECISION_AT])


@dataclass(frozen=True, eq=False)
class Curves:
    """Mean success and precision curves over ``n_sequences`` sequences (NaN when 0)."""

    success: np.ndarray
    precision: np.ndarray
    auc: float
    precision20: float
    n_sequences: int


def _repair(results: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Toolkit rule 1: carry the previous box over bad rows, then set frame 1 to the ground truth."""
    res = results.copy()
    bad = np.isnan(res).any(axis=1) | (res[:, 2] <= 0) | (res[:, 3] <= 0)
    bad &= ~np.isnan(gt).any(axis=1)
    for i in np.flatnonzero(bad):
        if i > 0:
            res[i] = res[i - 1]
    res[0] = gt[0]
    return res


def score_sequence(name: str, results, ground_truth) -> SequenceScore:
    """OPE scores of one sequence (toolkit ``calcSeqErrRobust`` + ``genPerfMat``).

    ``results`` and ``ground_truth`` are ``(n, 4)`` 0-based boxes of the same OPE frames (for
    Tiger1 frames 6-354, which is what published results hold). A different row count raises
    :class:`AnnotationError` naming the sequence.
    """
    res = np.array(results, dtype=float).reshape(-1, 4)
    gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
    if len(gt) == 0:
        raise AnnotationError(f"sequence {name}: empty ground truth")
    if len(res) != len(gt):
        raise AnnotationError(
            f"sequence {name}: results have {len(res)} boxes, ground truth has {len(gt)}"
        )
    res = _repair(res, gt)
    valid = valid_ground_truth(gt)
    with np.errstate(invalid="ignore"):
        errors = np.sqrt(((centers(res) - centers(gt)) ** 2).sum(axis=1))
    errors[~valid] = -1.0
    ious = np.full(len(gt), -1.0)
    ious[valid] = iou_many(res[valid], gt[valid])
    with np.errstate(invalid="ignore"):
        success = (ious[None, :] > SUCCESS_THRESHOLDS[:, None]).mean(axis=1)
        precision = (errors[None, :] <= PRECISION_THRESHOLDS[:, None]).mean(axis=1)
    return SequenceScore(name, success, precision, ious, errors)


@dataclass(frozen=True, eq=False)
class TrackerScore:
    """All per-sequence scores of one tracker, with each sequence's attribute flags."""

    tracker: str
    sequences: dict[str, SequenceScore]
    attributes: dict[str, frozenset[str]]

    def _mean(self, names: list[str]) -> Curves:
        if not names:
            nan_s = np.full(len(SUCCESS_THRESHOLDS), np.nan)
            nan_p = np.full(len(PRECISION_THRESHOLDS), np.nan)
            return Curves(nan_s, nan_p, float("nan"), float("nan"), 0)
        success = np.mean([self.sequences[n].success for n in names], axis=0)
        precision = np.mean([self.sequences[n].precision for n in names], axis=0)
        return Curves(success, precision, float(np.mean(success)), float(precision[PRECISION_AT]), len(names))

    def overall(self) -> Curves:
        """Mean of the per-sequence curves over all sequences (toolkit ``perfPlot``)."""
        return self._mean(list(self.sequences))

    def attribute(self, code: str) -> Curves:
        """Mean of the per-sequence curves over the sequences flagged ``code`` (e.g. ``"IV"``)."""
        if code not in ATTRIBUTES:
            raise DatasetError(f"unknown attribute {code!r}; expected one of {', '.join(ATTRIBUTES)}")
        return self._mean([n for n in self.sequences if code in self.attributes.get(n, ())])

    def attribute_counts(self) -> dict[str, int]:
        """Number of scored sequences per attribute, in :data:`ATTRIBUTES` order."""
        return {a: sum(a in self.attributes.get(n, ()) for n in self.sequences) for a in ATTRIBUTES}


def _attribute_lookup(attributes, names: Iterable[str], sequences: Mapping[str, Sequence] | None):
    if attributes is None:
        return {n: (sequences[n].attributes if sequences else frozenset()) for n in names}
    if isinstance(attributes, Mapping):
        return {n: frozenset(attributes.get(n, ())) for n in names}
    table = attributes_table(attributes)
    return {n: table.get(n, frozenset()) for n in names}


def _find_results_file(results_dir: Path, tracker: str, name: str, fmt: str = "otb") -> Path:
    from .formats import file_name

    path = results_dir / file_name(name, fmt)
    if path.is_file():
        return path
    lower = path.name.lower()
    for p in results_dir.iterdir():
        if p.name.lower() == lower and p.is_file():
            return p
    raise DatasetError(f"tracker {tracker}: no results for sequence {name} ({path} not found)")


def _toolkit_ground_truth(annotations: Path, name: str) -> np.ndarray:
    """A toolkit ``anno/<name>.txt`` (full length), sliced to the OPE frames (Tiger1: from 6)."""
    path = annotations / f"{name}.txt"
    if not path.is_file():
        raise DatasetError(f"sequence {name}: annotation {path} not found")
    gt = read_boxes(path)
    if name in otb2013_frames():
        start, end, ope = otb2013_frames()[name]
        if len(gt) != end - start + 1:
            raise AnnotationError(
                f"sequence {name}: {path} has {len(gt)} boxes, expected {end - start + 1} (frames {start}-{end})"
            )
        gt = gt[ope - start:]
    return gt


def score_results_dir(
    results_dir: str | os.PathLike,
    annotations: str | os.PathLike | Iterable[Sequence],
    subset: str | Iterable[str] = "otb2013",
    attributes: str | Mapping[str, frozenset[str]] | None = "otb2013",
    tracker: str | None = None,
    fmt: str = "otb",
) -> TrackerScore:
    """Score a folder of ``<Seq>.txt`` OPE results (1-based ``x,y,w,h`` lines, as published).

    ``fmt`` names the folder's layout (:mod:`caftrack.bench.formats`: ``otb``, ``got10k`` or
    ``pysot``), which decides the file name of each target (got10k says ``Jogging.1``).

    ``annotations`` is a folder of toolkit ``<Seq>.txt`` ground truth (full length; Tiger1 is
    sliced to its OPE frames 6-354) scored over ``subset`` (see :func:`otb_names`;
    ``"available"`` = the OTB targets having both an annotation and a results file), or a list
    of :class:`Sequence` objects, which are all scored and ``subset`` is ignored. ``attributes``
    names the flag table (``"otb2013"``/``"otb100"``), or is a mapping, or ``None`` to use the
    sequences' own flags. A missing results file raises :class:`DatasetError`.
    """
    from .formats import check_format, file_name

    check_format(fmt)
    results_dir = Path(results_dir)
    tracker = tracker or results_dir.name
    if not results_dir.is_dir():
        raise DatasetError(f"tracker {tracker}: results folder {results_dir} not found")
    if isinstance(annotations, (str, os.PathLike)):
        ann_dir = Path(annotations)
        if not ann_dir.is_dir():
            raise DatasetError(f"annotations folder {ann_dir} not found")
        if isinstance(subset, str) and subset.strip() == "available":
            pool = dict.fromkeys(otb_names("otb2013") + otb_names("otb100"))
            names = [
                n for n in pool
                if (ann_dir / f"{n}.txt").is_file() and (results_dir / file_name(n, fmt)).is_file()
            ]
            if not names:
                raise DatasetError(f"tracker {tracker}: no OTB results in {results_dir} with annotations in {ann_dir}")
        else:
            names = otb_names(subset)
        gts = {n: _toolkit_ground_truth(ann_dir, n) for n in names}
        seqs = None
    else:
        seqs = {s.name: s for s in annotations}
        if not seqs:
            raise DatasetError("no sequences to score")
        gts = {n: s.ground_truth for n, s in seqs.items()}
    scores = {}
    for name, gt in gts.items():
        path = _find_results_file(results_dir, tracker, name, fmt)
        try:
            boxes = read_boxes(path)
        except AnnotationError as exc:
            raise AnnotationError(f"tracker {tracker}: {exc}") from None
        try:
            scores[name] = score_sequence(name, boxes, gt)
        except AnnotationError as exc:
            raise AnnotationError(f"tracker {tracker}: {exc} ({path})") from None
    return TrackerScore(tracker, scores, _attribute_lookup(attributes, gts, seqs))


def score_tracker_boxes(
    tracker: str,
    boxes: Mapping[str, np.ndarray],
    sequences: Iterable[Sequence],
    attributes: str | Mapping[str, frozenset[str]] | None = None,
) -> TrackerScore:
    """Score in-memory results ``{sequence name: (n, 4) 0-based boxes}`` against ``sequences``.

    Every sequence needs results and every result a sequence (:class:`DatasetError`
    otherwise). Attribute flags are the sequences' own unless ``attributes`` names a table.
    """
    seqs = {s.name: s for s in sequences}
    extra = [n for n in boxes if n not in seqs]
    if extra:
        raise DatasetError(f"tracker {tracker}: results for unknown sequence {extra[0]}")
    missing = [n for n in seqs if n not in boxes]
    if missing:
        raise DatasetError(f"tracker {tracker}: no results for sequence {missing[0]}")
    scores = {}
    for name, s in seqs.items():
        try:
            scores[name] = score_sequence(name, boxes[name], s.ground_truth)
        except AnnotationError as exc:
            raise AnnotationError(f"tracker {tracker}: {exc}") from None
    return TrackerScore(tracker, scores, _attribute_lookup(attributes, seqs, seqs))
