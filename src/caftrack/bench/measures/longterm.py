"""VOT's long-term tracking measures: tracking precision, recall and F-score (Lukezic, Cehovin
Zajc, Vojir, Matas, Kristan, "Performance Evaluation Methodology for Long-Term Single-Object
Tracking", IEEE Trans. Cybernetics 2021 / arXiv 2019; vot-toolkit 0.9 ``vot.analysis.longterm``).

For a confidence threshold ``tau``, with ``Omega_t`` the overlap of the tracker's region with the
ground truth (0 where one of them is empty, 1 where both are: :func:`caftrack.bench.measures.vot.region_overlap`):

* tracking precision ``Pr(tau)`` = the mean ``Omega_t`` over the frames the tracker reports with
  confidence ``>= tau`` (1 when there are none);
* tracking recall ``Re(tau)`` = the sum of those ``Omega_t`` / the number of frames where the target
  is visible;
* ``F(tau) = 2 Pr Re / (Pr + Re)``; the tracker's score is the maximum over ``tau`` of the curves
  averaged over sequences, with ``Pr`` and ``Re`` read at that threshold.

As in the toolkit: the thresholds are ``determine_thresholds`` of all the tracker's confidences
(``resolution = 100``: ``inf``, 98 quantiles from the highest down, ``-inf``); the per-sequence
curves are ``compute_tpr_curves``; the curves' mean over sequences is ``PrecisionRecallCurve``, F is
``FScoreCurve``, the maximum ``PrecisionRecall``. A frame where the tracker says the target is absent
(``present = False``) is reported at no confidence (it enters no threshold's set, as an empty region
would not overlap); a tracker without a confidence has confidence 0 on every frame (the toolkit's
``properties.get('confidence', 0)``). The initialisation frame (frame 1: the given box) is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def determine_thresholds(scores, resolution: int = 100) -> np.ndarray:
    """``inf``, then up to ``resolution - 2`` scores taken at even steps down the sorted finite
    (non-NaN) scores, then ``-inf`` (vot-toolkit's ``determine_thresholds``)."""
    vals = np.sort(np.asarray([s for s in scores if not math.isnan(s)], float))[::-1]
    if len(vals) > resolution - 2:
        delta = math.floor(len(vals) / (resolution - 2))
        idx = np.round(np.linspace(delta, len(vals) - delta, num=resolution - 2)).astype(int)
        vals = vals[idx]
    return np.concatenate([[math.inf], vals, [-math.inf]])


def tpr_curves(overlaps, confidence, visible, thresholds) -> tuple[np.ndarray, np.ndarray]:
    """One sequence's ``(precision, recall)`` at each threshold (``compute_tpr_curves``)."""
    o = np.asarray(overlaps, float)
    c = np.asarray(confidence, float)
    n_visible = int(np.asarray(visible, bool).sum())
    pr, re = np.zeros(len(thresholds)), np.zeros(len(thresholds))
    for i, t in enumerate(thresholds):
        subset = c >= t  # NaN (absent answers) is in no subset
        if not subset.any():
            pr[i], re[i] = 1.0, 0.0
        else:
            pr[i] = o[subset].mean()
            re[i] = o[subset].sum() / n_visible if n_visible else 0.0
    return pr, re


@dataclass(frozen=True, eq=False)
class LongTermScore:
    """The averaged curves, F, and the maximum's precision, recall and threshold."""

    thresholds: np.ndarray
    precision_curve: np.ndarray
    recall_curve: np.ndarray

    @property
    def f_curve(self) -> np.ndarray:
        p, r = self.precision_curve, self.recall_curve
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(p + r > 0, 2 * p * r / (p + r), 0.0)

    @property
    def best(self) -> int:
        return int(np.argmax(self.f_curve))  # the first maximum, as list.index(max(...))

    @property
    def f(self) -> float:
        return float(self.f_curve[self.best])

    @property
    def precision(self) -> float:
        return float(self.precision_curve[self.best])

    @property
    def recall(self) -> float:
        return float(self.recall_curve[self.best])


def answer_confidence(confidence, present) -> np.ndarray:
    """The confidences the measure uses: NaN where ``present`` is False, 0 where the tracker gave none."""
    c = np.asarray(confidence, float).copy()
    c[np.isnan(c)] = 0.0
    if present is not None:
        c[~np.asarray(present, bool)] = np.nan
    return c


def longterm_score(overlaps_runs, confidence_runs, visible_runs, resolution: int = 100) -> LongTermScore:
    """The long-term score of a tracker from per-sequence overlaps, confidences (as
    :func:`answer_confidence` gives them) and target-visible flags, frame 1 first (left out)."""
    overlaps = [np.asarray(o, float)[1:] for o in overlaps_runs]
    confs = [np.asarray(c, float)[1:] for c in confidence_runs]
    visible = [np.asarray(v, bool)[1:] for v in visible_runs]
    thresholds = determine_thresholds(np.concatenate(confs) if confs else [], resolution)
    curves = [tpr_curves(o, c, v, thresholds) for o, c, v in zip(overlaps, confs, visible)]
    if not curves:
        nan = np.full(len(thresholds), np.nan)
        return LongTermScore(thresholds, nan, nan)
    return LongTermScore(thresholds, np.mean([p for p, _ in curves], axis=0), np.mean([r for _, r in curves], axis=0))
