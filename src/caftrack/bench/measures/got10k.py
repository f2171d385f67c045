"""GOT-10k's measures: average overlap (AO) and success rates SR@0.5 and SR@0.75, as the got10k
toolkit 0.1.3 computes them for a local split (``ExperimentGOT10k.report``, ``subset='val'``):

1. per sequence, the frames after the first (``boxes[1:]``, ``anno[1:]``);
2. IoU on continuous coordinates (right = ``x + w``), both boxes first clipped to the image
   (``rect_iou(..., bound=resolution)``: ``x`` to ``[0, W]``, ``w`` to ``[0, W - x]``, the same on y),
   ``inter / (union + eps)`` clipped to ``[0, 1]`` (``got10k.utils.metrics.rect_iou``);
3. only frames where the target is visible: ``cover.label > 0`` (cover 0 = fully occluded or absent;
   without a ``cover.label``, the frames not flagged in ``absence.label``);
4. overall: the IoUs of **all** sequences' kept frames concatenated (a frame-weighted mean, not a
   mean of sequence means): AO = their mean, SR@t = the fraction ``> t`` (``_evaluate``: ``sr =
   np.mean(ious > 0.5)``; SR@0.75 is the success curve's value at 0.75). Repetitions (seeds) are
   concatenated the same way.

Result rows are not repaired (the toolkit reads the boxes as they are); a NaN row has IoU NaN,
which fails every threshold and makes AO NaN, as in the toolkit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...foundation.errors import AnnotationError


def bounded_iou(a: np.ndarray, b: np.ndarray, bound: tuple[float, float]) -> np.ndarray:
    """Row-wise IoU of ``(n, 4)`` boxes clipped to the image ``bound = (W, H)`` (module docstring, step 2)."""
    def clip(r: np.ndarray) -> np.ndarray:
        r = np.array(r, dtype=float).reshape(-1, 4)
        r[:, 0] = np.clip(r[:, 0], 0, bound[0])
        r[:, 1] = np.clip(r[:, 1], 0, bound[1])
        r[:, 2] = np.clip(r[:, 2], 0, bound[0] - r[:, 0])
        r[:, 3] = np.clip(r[:, 3], 0, bound[1] - r[:, 1])
        return r

    a, b = clip(a), clip(b)
    iw = np.maximum(np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0)
    ih = np.maximum(np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0)
    inter = iw * ih
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    return np.clip(inter / (union + np.finfo(float).eps), 0.0, 1.0)


def got10k_sequence_ious(name: str, results, ground_truth, visible, bound: tuple[float, float]) -> np.ndarray:
    """The IoUs of one sequence's scored frames: frames 2.. where ``visible`` (steps 1-3)."""
    res = np.array(results, dtype=float).reshape(-1, 4)
    gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
    visible = np.asarray(visible, dtype=bool).reshape(-1)
    if len(res) != len(gt) or len(visible) != len(gt):
        raise AnnotationError(f"sequence {name}: {len(res)} result boxes and {len(visible)} visibility flags "
                              f"for {len(gt)} ground-truth boxes")
    return bounded_iou(res[1:], gt[1:], bound)[visible[1:]]


@dataclass(frozen=True, eq=False)
class GOT10kScore:
    """AO, SR@0.5 and SR@0.75 of a set of IoUs (one sequence's, or all sequences' concatenated)."""

    ious: np.ndarray

    @property
    def ao(self) -> float:
        return float(np.mean(self.ious)) if len(self.ious) else float("nan")

    def sr(self, threshold: float) -> float:
        return float(np.mean(self.ious > threshold)) if len(self.ious) else float("nan")

    @property
    def sr50(self) -> float:
        return self.sr(0.5)

    @property
    def sr75(self) -> float:
        return self.sr(0.75)


def got10k_overall(per_sequence: list[np.ndarray]) -> GOT10kScore:
    """Step 4: the scores of all sequences' IoUs concatenated."""
    return GOT10kScore(np.concatenate(per_sequence) if per_sequence else np.zeros(0))


def visible_frames(cover: np.ndarray | None, absent: np.ndarray) -> np.ndarray:
    """Step 3's flags: ``cover > 0`` where there is a ``cover.label``, else not ``absent``."""
    return np.asarray(cover) > 0 if cover is not None else ~np.asarray(absent, dtype=bool)
