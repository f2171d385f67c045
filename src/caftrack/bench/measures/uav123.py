"""UAV123's measure: OTB's one-pass success and precision plots (AUC, precision at 20 px), with the
frames whose annotation is ``NaN`` (target fully occluded or out of view) left out of both the
count and the denominator.

The rule is got10k 0.1.3's ``ExperimentUAV123._calc_metrics`` (``valid = ~np.any(np.isnan(anno),
axis=1)``; IoU and centre error on ``boxes[valid]`` only), on OTB's curves (21 overlap thresholds,
51 pixel thresholds, mean of the per-sequence curves). Everything else is the OTB toolkit's
(:mod:`caftrack.bench.scoring`): bad result rows take the previous box, frame 1 is the ground
truth, inclusive-pixel IoU, MATLAB's ``0:0.05:1`` thresholds, rows with a value <= 0 scored -1.
(pysot-toolkit's ``OPEBenchmark`` differs: it keeps the ``NaN`` frames in the denominator.)
"""

from __future__ import annotations

import numpy as np

from ...foundation.errors import AnnotationError
from ..scoring import SequenceScore, repair_results, score_sequence


def score_uav123_sequence(name: str, results, ground_truth) -> SequenceScore:
    """OTB scores of one sequence over its frames with a non-``NaN`` annotation (module docstring).
    ``results`` and ``ground_truth`` are ``(n, 4)`` 0-based boxes of the same frames."""
    res = np.array(results, dtype=float).reshape(-1, 4)
    gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
    if len(res) != len(gt):
        raise AnnotationError(f"sequence {name}: results have {len(res)} boxes, ground truth has {len(gt)}")
    keep = ~np.isnan(gt).any(axis=1)
    if not keep.any():
        raise AnnotationError(f"sequence {name}: every ground-truth row is NaN")
    if not keep[0]:
        raise AnnotationError(f"sequence {name}: the first ground-truth row is NaN (no initial box)")
    res = repair_results(res, gt)
    return score_sequence(name, res[keep], gt[keep])
