"""VOT's measures for a one-pass run of a rectangle tracker, following vot-toolkit 0.9 (the
``vot2020/shortterm`` stack and later ones of the same form).

What is computed, and what is not:

* **unsupervised average overlap** (the ``unsupervised`` experiment, analysis ``average_accuracy``
  with ``burnin: 1``): per sequence, the mean overlap over the frames after the first
  (``gather_overlaps``: the initialisation frame is masked, and so is a frame whose ground truth is
  empty: a ``NaN`` or ``0`` line reads as ``Special(0)``, "unknown", which ``ignore_unknown``
  drops), then the mean over sequences weighted by their lengths
  (``AverageAccuracy(weighted=True)``). This is exactly the experiment a one-pass run is;
* **accuracy, robustness and EAO of the first-frame anchor**: the ``baseline`` experiment's
  analyses (``multistart_average_ar``, ``multistart_eao_curve``, ``multistart_eao_score``) with the
  run from frame 1 as the sequence's only anchor. A failure is the first frame of ``grace = 10``
  frames in a row with overlap ``<= 0.1`` on a non-empty ground truth (the initialisation frame's
  overlap is 0: the toolkit's trajectory holds no region there); robustness = frames before the
  failure / frames; accuracy = mean overlap before it; the EAO curve averages, for each length
  ``j``, the mean overlap of frames ``1..j`` (``compute_eao_partial``: overlaps zeroed from the
  failure on; a run that did not fail and is shorter than ``j`` does not count), and EAO is the
  curve's mean over ``[low, high]`` (115..755 for VOT2020). **Not** the full VOT2020 EAO: the
  stack's anchors every ~50 frames each need their own run, forward or backward, which a one-pass
  benchmark does not make; nor the re-initialising VOT2013-2019 ``supervised`` EAO;
* **overlap**: the area of intersection over union of the predicted box and the ground-truth
  polygon, both clipped to the image (``bounds``), computed exactly on the polygons
  (``cv2.intersectConvexConvex``). vot-toolkit rasterises both regions to pixels first
  (``vot.region.raster.calculate_overlap``, coordinates rounded): the two agree exactly for
  rectangles on integer coordinates and differ by the pixels along the edges otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ...foundation.errors import AnnotationError


@dataclass(frozen=True)
class VOTSettings:
    """The analyses' parameters (vot-toolkit 0.9 defaults, ``vot2020/shortterm`` stack)."""

    burnin: int = 1  # unsupervised average_accuracy: frames masked after the initialisation
    grace: int = 10  # multistart: frames in a row below threshold that make a failure
    threshold: float = 0.1  # multistart: the failure overlap
    low: int = 115  # EAO interval, frames
    high: int = 755


def _area(poly: np.ndarray) -> float:
    return float(cv2.contourArea(poly.astype(np.float32))) if len(poly) >= 3 else 0.0


def _clip(poly: np.ndarray, image: np.ndarray) -> np.ndarray:
    area, inter = cv2.intersectConvexConvex(poly.astype(np.float32), image)
    return inter.reshape(-1, 2) if inter is not None and area > 0 else np.zeros((0, 2), np.float32)


def region_overlap(box, polygon, bounds: tuple[float, float] | None = None) -> float:
    """Overlap of a predicted box ``(x, y, w, h)`` (``None`` or NaN: the tracker reports no region) with a
    ground-truth polygon ``[x1, y1, ..., xk, yk]`` (NaN: empty), both clipped to ``bounds = (W, H)``.
    Two empty regions overlap 1, one empty region 0 (vot-toolkit's convention)."""
    gt_empty = polygon is None or np.isnan(np.asarray(polygon, float)).any()
    pr_empty = box is None or np.isnan(np.asarray(box, float)).any() or box[2] <= 0 or box[3] <= 0
    if gt_empty or pr_empty:
        return 1.0 if gt_empty and pr_empty else 0.0
    x, y, w, h = (float(v) for v in box)
    p = np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], np.float32)
    g = np.asarray(polygon, np.float32).reshape(-1, 2)
    g = cv2.convexHull(g).reshape(-1, 2).astype(np.float32)  # corner order as the file gives it, either winding
    if bounds is not None:
        image = np.array([[0, 0], [bounds[0], 0], [bounds[0], bounds[1]], [0, bounds[1]]], np.float32)
        p, g = _clip(p, image), _clip(g, image)
    a_p, a_g = _area(p), _area(g)
    if a_p <= 0 or a_g <= 0:
        return 0.0
    inter, _ = cv2.intersectConvexConvex(p, g)
    union = a_p + a_g - float(inter)
    return float(inter) / union if union > 0 else 0.0


def sequence_overlaps(boxes, polygons, bounds: tuple[float, float] | None, present=None) -> np.ndarray:
    """Per-frame :func:`region_overlap` of ``(n, 4)`` boxes with ``(n, 2k)`` polygons; where
    ``present`` is given and False the tracker's region is empty."""
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    polygons = np.asarray(polygons, float).reshape(len(boxes), -1)
    flags = np.ones(len(boxes), bool) if present is None else np.asarray(present, bool)
    return np.array([region_overlap(b if f else None, g, bounds) for b, g, f in zip(boxes, polygons, flags)])


@dataclass(frozen=True, eq=False)
class VOTSequence:
    """One sequence's VOT numbers (module docstring)."""

    name: str
    frames: int
    accuracy_unsupervised: float  # mean overlap after the burn-in
    accuracy: float  # anchor-0 run: mean overlap before the failure
    robustness: float  # anchor-0 run: fraction of frames before the failure
    progress: int  # frames before the failure (all of them when none)
    eao_curve: np.ndarray = field(repr=False)  # (high,) anchor-0 EAO curve
    eao_active: np.ndarray = field(repr=False)  # (high,) 1 where the run counts for that length


def vot_sequence(name: str, overlaps, polygons_empty, settings: VOTSettings = VOTSettings()) -> VOTSequence:
    """The VOT numbers of one sequence from its per-frame ``overlaps`` (frame 1 included; its value is
    ignored: the toolkit's initialisation frame has overlap 0) and which frames have an empty
    ground truth."""
    o = np.array(overlaps, dtype=float).reshape(-1)
    empty = np.asarray(polygons_empty, bool).reshape(-1)
    if len(o) != len(empty) or len(o) == 0:
        raise AnnotationError(f"sequence {name}: {len(o)} overlaps for {len(empty)} ground-truth regions")
    o[0] = 0.0  # Special(INITIALIZATION) has no region
    after = o[settings.burnin:][~empty[settings.burnin:]]  # an empty ground truth is Special(0), UNKNOWN: masked
    acc_u = float(after.mean()) if len(after) else 0.0
    grace, progress = settings.grace, len(o)
    for j, v in enumerate(o):
        if v <= settings.threshold and not empty[j]:
            grace -= 1
            if grace == 0:
                progress = j + 1 - settings.grace
                break
        else:
            grace = settings.grace
    accuracy = float(o[:progress].sum() / progress) if progress > 0 else 0.0
    failed = progress < len(o)
    run = o.copy()
    run[progress:] = 0.0
    phi, active = np.zeros(settings.high), np.zeros(settings.high)
    cum = np.cumsum(run[1:])
    total = float(cum[-1]) if len(cum) else 0.0
    for j in range(1, settings.high):
        if j < len(run):
            phi[j], active[j] = cum[j - 1] / j, 1
        elif failed:
            phi[j], active[j] = total / (j - 1), 1
    return VOTSequence(name, len(o), acc_u, accuracy, progress / len(o), progress, phi, active)


@dataclass(frozen=True)
class VOTOverall:
    """A tracker's VOT numbers over sequences (module docstring)."""

    accuracy_unsupervised: float
    accuracy: float
    robustness: float
    eao: float
    n_sequences: int


def vot_overall(per_sequence: list[VOTSequence], settings: VOTSettings = VOTSettings()) -> VOTOverall:
    """Length-weighted unsupervised accuracy (``AverageAccuracy``), progress-weighted accuracy and
    frame-weighted robustness (``AverageAccuracyRobustness``), and EAO over ``[low, high]``
    (``EAOCurve``: each length's mean over the sequences active there; ``EAOScore``)."""
    if not per_sequence:
        nan = float("nan")
        return VOTOverall(nan, nan, nan, nan, 0)
    frames = np.array([s.frames for s in per_sequence], float)
    prog = np.array([s.progress for s in per_sequence], float)
    acc_u = float(np.sum([s.accuracy_unsupervised for s in per_sequence] * frames) / frames.sum())
    acc = float(np.sum([s.accuracy for s in per_sequence] * prog) / prog.sum()) if prog.sum() > 0 else 0.0
    rob = float(prog.sum() / frames.sum())
    weights = np.sum([s.eao_active for s in per_sequence], axis=0)
    curve = np.sum([s.eao_curve * s.eao_active for s in per_sequence], axis=0)
    curve = np.divide(curve, weights, out=np.zeros_like(curve), where=weights > 0)
    eao = float(np.mean(curve[settings.low: settings.high + 1]))
    return VOTOverall(acc_u, acc, rob, eao, len(per_sequence))
