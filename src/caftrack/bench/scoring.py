"""One-pass evaluation (OPE) scoring, exactly as the official OTB toolkit v1.0.

The rules (``calcSeqErrRobust.m``, ``calcRectInt.m``, ``genPerfMat.m``):

1. result rows with a NaN, ``w <= 0`` or ``h <= 0`` take the previous frame's (already repaired)
   box, from frame 2 on; then frame 1 of the result is set to the ground truth;
2. overlap = inclusive-pixel IoU (:func:`caftrack.foundation.boxes.iou_many`); centre = ``x + (w-1)/2``,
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
from enum import Enum
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from ..foundation.boxes import centers, iou_many, valid_ground_truth
from ..foundation.errors import AnnotationError, CaftrackError, DatasetError
from ..io import otb
from ..io.otb import ATTRIBUTES
from ..io.results import read_boxes
from .datasets.sequence import Sequence
from .formats import check_format, file_name, find_results_file


class Metric(str, Enum):
    """The two OPE scores: ``AUC`` (area under the success plot, Table 2) and ``PRECISION``
    (precision at 20 px, Table 1). A ``str`` enum: ``Metric("auc") is Metric.AUC``."""

    AUC = "auc"
    PRECISION = "precision"

    @classmethod
    def of(cls, value: "str | Metric") -> "Metric":
        """``value`` as a :class:`Metric`; anything else raises :class:`~caftrack.foundation.errors.CaftrackError`."""
        try:
            return cls(value)
        except ValueError:
            raise CaftrackError(f"unknown metric {value!r}; valid: {', '.join(m.value for m in cls)}") from None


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

    def score(self, metric: Metric | str) -> float:
        """:attr:`auc` or :attr:`precision20`."""
        return self.auc if Metric.of(metric) is Metric.AUC else self.precision20


@dataclass(frozen=True, eq=False)
class Curves:
    """Mean success and precision curves over ``n_sequences`` sequences (NaN when 0)."""

    success: np.ndarray
    precision: np.ndarray
    auc: float
    precision20: float
    n_sequences: int

    def score(self, metric: Metric | str) -> float:
        """:attr:`auc` or :attr:`precision20`."""
        return self.auc if Metric.of(metric) is Metric.AUC else self.precision20


def repair_results(results: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Toolkit rule 1: carry the previous box over bad rows, then set frame 1 to the ground truth
    (``calcSeqErrRobust.m``; the LaSOT toolkit's ``calc_seq_err_robust.m`` is the same). A row whose
    ground truth has a NaN is not repaired (the toolkit's ``& ~isnan(r_anno)``)."""
    res = results.copy()
    bad = np.isnan(res).any(axis=1) | (res[:, 2] <= 0) | (res[:, 3] <= 0)
    bad &= ~np.isnan(gt).any(axis=1)
    for i in np.flatnonzero(bad):
        if i > 0:
            res[i] = res[i - 1]
    res[0] = gt[0]
    return res


#: the name tests and scripts used before it was public
_repair = repair_results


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
    res = repair_results(res, gt)
    valid = valid_ground_truth(gt)
    with np.errstate(invalid="ignore"):
        errors = np.sqrt(((centers(res) - centers(gt)) ** 2).sum(axis=1))
    errors[~valid] = -1.0
    ious = np.full(len(gt), -1.0)
    ious[valid] = iou_many(res[valid], gt[valid])
    return score_frames(name, ious, errors)


def score_frames(name: str, ious: np.ndarray, errors: np.ndarray) -> SequenceScore:
    """The curves of rule 4 from per-frame overlaps and centre errors (-1 on invalid ground-truth
    frames), as :func:`score_sequence` computes them after rules 1-3."""
    ious, errors = np.asarray(ious, dtype=float), np.asarray(errors, dtype=float)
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


def _attribute_lookup(attributes: otb.AttributeSpec, names: Iterable[str],
                      sequences: Mapping[str, Sequence] | None) -> dict[str, frozenset[str]]:
    """Flags per name: from ``attributes`` (:func:`caftrack.io.otb.attribute_flags`), or with
    ``None`` the sequences' own flags (none without sequences)."""
    if attributes is None and sequences:
        return {n: sequences[n].attributes for n in names}
    return otb.attribute_flags(attributes, names)


def score_folder(
    folder: str | os.PathLike,
    ground_truth: Mapping[str, np.ndarray],
    attributes: Mapping[str, frozenset[str]],
    tracker: str,
    fmt: str = "otb",
    seed: int | None = None,
) -> TrackerScore:
    """Score the results files in ``folder`` (:func:`caftrack.bench.formats.find_results_file`:
    layout ``fmt``, names matched case-insensitively) against ``ground_truth`` (name -> OPE
    boxes). Every error names the tracker (and ``seed``), the file and the sequence: a missing
    file is a :class:`DatasetError`, a malformed or wrong-length one an :class:`AnnotationError`.
    """
    folder = Path(folder)
    who = f"tracker {tracker}" + (f", seed {seed}" if seed is not None else "")
    scores = {}
    for name, gt in ground_truth.items():
        path = find_results_file(folder, name, fmt)
        if path is None:
            raise DatasetError(f"{who}: no results for sequence {name} ({folder / file_name(name, fmt)} not found)")
        try:
            scores[name] = score_sequence(name, read_boxes(path), gt)
        except CaftrackError as exc:
            text = str(exc)
            raise AnnotationError(f"{who}: {text if str(path) in text else f'{path}: {text}'}") from None
    return TrackerScore(tracker, scores, {n: frozenset(attributes.get(n, ())) for n in ground_truth})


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
    sliced to its OPE frames 6-354) scored over ``subset`` (see :func:`caftrack.io.otb.otb_names`;
    ``"available"`` = the OTB targets having both an annotation and a results file), or a list
    of :class:`Sequence` objects, which are all scored and ``subset`` is ignored. ``attributes``
    names the flag table (``"otb2013"``/``"otb100"``), or is a mapping, or ``None`` to use the
    sequences' own flags. A missing results file raises :class:`DatasetError`.
    """
    check_format(fmt)
    results_dir = Path(results_dir)
    tracker = tracker or results_dir.name
    if not results_dir.is_dir():
        raise DatasetError(f"tracker {tracker}: results folder {results_dir} not found")
    seqs: dict[str, Sequence] | None = None
    if isinstance(annotations, (str, os.PathLike)):
        ann_dir = Path(annotations)
        if not ann_dir.is_dir():
            raise DatasetError(f"annotations folder {ann_dir} not found")
        if isinstance(subset, str) and subset.strip() == "available":
            names = [
                n for n in otb.known_targets()
                if (ann_dir / f"{n}.txt").is_file() and find_results_file(results_dir, n, fmt) is not None
            ]
            if not names:
                raise DatasetError(f"tracker {tracker}: no OTB results in {results_dir} with annotations in {ann_dir}")
        else:
            names = otb.otb_names(subset)
        gts = {n: otb.annotation_ground_truth(ann_dir, n) for n in names}
    else:
        seqs = {s.name: s for s in annotations}
        if not seqs:
            raise DatasetError("no sequences to score")
        gts = {n: s.ground_truth for n, s in seqs.items()}
    return score_folder(results_dir, gts, _attribute_lookup(attributes, gts, seqs), tracker, fmt)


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
