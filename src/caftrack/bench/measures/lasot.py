"""LaSOT's measures: success (AUC), precision at 20 px and normalised precision, as the official
LaSOT evaluation toolkit (MATLAB, github.com/HengLan/LaSOT_Evaluation_Toolkit) computes them.

Per sequence (``utils/calc_seq_err_robust.m``, ``utils/eval_tracker.m``):

1. result rows with a NaN, ``w <= 0`` or ``h <= 0`` take the previous box (from frame 2 on, where
   the annotation has no NaN); frame 1 is set to the ground truth (OTB's rule);
2. the frames where the target is **absent** (the toolkit's ``annos/absent`` flag: full occlusion or
   out of view, :mod:`caftrack.bench.datasets.lasot`) are **removed** before the errors are computed...
3. ...but the curves are divided by **all** the sequence's frames (``len_all = size(anno, 1)``), so an
   absent frame counts as a failure at every threshold (pytracking's LaSOT evaluation gives the same:
   overlap -1 and centre error ``inf`` on invisible frames, ``seq_length`` = every frame);
4. overlap: inclusive-pixel IoU (``calc_rect_int``); a remaining frame whose box has a value <= 0 has
   overlap -1 and centre error -1 (so, as in OTB, it counts for precision);
5. centre ``x + (w-1)/2``; the normalised error divides both centres by the ground truth's ``w, h``
   before the distance (``norm_dst``);
6. success(t) = fraction with overlap ``> t``, ``t = 0:0.05:1``; precision(t) = fraction with error
   ``<= t``, ``t = 0:50`` px, and ``(0:50)/100`` normalised.

Over sequences (``utils/plot_draw_save.m``): the mean of the per-sequence curves **over the
sequences whose curve is not all zero** (``aa = aa(sum(aa,2)>eps, :)``). Scores: success AUC = the
curve's mean; precision = the curve at 20 px; normalised precision at 0.2 (the toolkit's
``rank_idx = 21``, which pytracking reports as "Norm Precision") and its AUC over ``0..0.5`` (the
mean of the 51 values, the ranking the LaSOT paper states, Sec. 4.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...foundation.boxes import centers, iou_many, valid_ground_truth
from ...foundation.errors import AnnotationError
from ..scoring import PRECISION_THRESHOLDS, SUCCESS_THRESHOLDS, repair_results

#: normalised-precision thresholds, MATLAB's ``(0:50) / 100``
NORM_THRESHOLDS = np.arange(51, dtype=float) / 100
NORM_THRESHOLDS.setflags(write=False)
#: the index of the ranking threshold of precision plots (MATLAB ``rank_idx = 21``): 20 px, or 0.2
RANK_INDEX = 20


@dataclass(frozen=True, eq=False)
class LaSOTCurves:
    """Success, precision and normalised-precision curves (of a sequence, or their mean)."""

    success: np.ndarray  # (21,)
    precision: np.ndarray  # (51,)
    norm_precision: np.ndarray  # (51,)
    n_sequences: int = 1

    @property
    def auc(self) -> float:
        return float(np.mean(self.success))

    @property
    def precision20(self) -> float:
        return float(self.precision[RANK_INDEX])

    @property
    def norm_precision20(self) -> float:
        """Normalised precision at 0.2 (the toolkit's ranking index, pytracking's "Norm Precision")."""
        return float(self.norm_precision[RANK_INDEX])

    @property
    def norm_precision_auc(self) -> float:
        """Area under the normalised precision plot over 0..0.5: the mean of its 51 values."""
        return float(np.mean(self.norm_precision))


def lasot_sequence(name: str, results, ground_truth, absent) -> LaSOTCurves:
    """The LaSOT curves of one sequence (module docstring, steps 1-6). ``results`` and
    ``ground_truth`` are ``(n, 4)`` 0-based boxes, ``absent`` ``n`` flags."""
    res = np.array(results, dtype=float).reshape(-1, 4)
    gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
    absent = np.asarray(absent, dtype=bool).reshape(-1)
    if len(res) > len(gt):  # the toolkit cuts longer results (monkey-17)
        res = res[: len(gt)]
    if len(res) != len(gt) or len(absent) != len(gt):
        raise AnnotationError(f"sequence {name}: {len(res)} result boxes and {len(absent)} absent flags for "
                              f"{len(gt)} ground-truth boxes")
    res = repair_results(res, gt)
    keep = ~absent
    r, g = res[keep], gt[keep]
    valid = valid_ground_truth(g)  # every value of the 1-based file row > 0
    overlap = np.full(len(g), -1.0)
    overlap[valid] = iou_many(r[valid], g[valid])
    with np.errstate(invalid="ignore", divide="ignore"):
        err = np.sqrt(((centers(r) - centers(g)) ** 2).sum(axis=1))
        norm = np.sqrt(((centers(r) / g[:, 2:] - centers(g) / g[:, 2:]) ** 2).sum(axis=1))
    err[~valid] = -1.0
    norm[~valid] = -1.0
    n_all = len(gt) + np.finfo(float).eps  # MATLAB: len_all + eps, every frame of the sequence
    with np.errstate(invalid="ignore"):
        success = (overlap[None, :] > SUCCESS_THRESHOLDS[:, None]).sum(axis=1) / n_all
        precision = (err[None, :] <= PRECISION_THRESHOLDS[:, None]).sum(axis=1) / n_all
        norm_precision = (norm[None, :] <= NORM_THRESHOLDS[:, None]).sum(axis=1) / n_all
    return LaSOTCurves(success, precision, norm_precision)


def _toolkit_mean(curves: list[np.ndarray], size: int) -> np.ndarray:
    """``plot_draw_save.m``: the mean over the curves whose sum exceeds eps (NaN when none)."""
    kept = [c for c in curves if c.sum() > np.finfo(float).eps]
    return np.mean(kept, axis=0) if kept else np.full(size, np.nan)


def lasot_overall(per_sequence: list[LaSOTCurves]) -> LaSOTCurves:
    """The overall curves of a tracker: each plot's mean over the sequences with a non-zero curve."""
    return LaSOTCurves(
        _toolkit_mean([c.success for c in per_sequence], len(SUCCESS_THRESHOLDS)),
        _toolkit_mean([c.precision for c in per_sequence], len(PRECISION_THRESHOLDS)),
        _toolkit_mean([c.norm_precision for c in per_sequence], len(NORM_THRESHOLDS)),
        n_sequences=len(per_sequence),
    )
