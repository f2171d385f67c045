"""The one model-update rule of caf-plus's classifiers: a running average.

The correlation filter (MOSSE / DSST), the scale filter (DSST) and the colour histograms
(Staple) all learn ``model <- (1 - rate) model + rate new`` each frame; the first frame
(``rate`` 1, or no model yet) sets the model. :class:`ReferencePeak` is the same rule for the
peak a classifier divides its raw scores by to give confidences in [0, 1] (the correlation
filter's response, the Siamese network's logit margin).
"""

from __future__ import annotations

import numpy as np


def blend(old: np.ndarray | None, new: np.ndarray, rate: float) -> np.ndarray:
    """``new`` when there is no ``old`` model or ``rate >= 1``, else ``(1 - rate) old + rate new``."""
    if old is None or rate >= 1.0:
        return new
    return (1 - rate) * old + rate * new


#: rate of a running reference peak, and its floor
REFERENCE_RATE = 0.05
REFERENCE_FLOOR = 1e-3


class ReferencePeak:
    """The value a classifier's raw score is divided by: the first detection's peak, then blended
    with each learned frame's peak at rate :data:`REFERENCE_RATE`, never below :data:`REFERENCE_FLOOR`."""

    def __init__(self) -> None:
        self.value = 1.0  # replaced by the first detection's peak (first)
        self._set = False

    def first(self, peak: float) -> None:
        """The first detection's peak becomes the reference (later calls: no-op)."""
        if not self._set:
            self.value = max(peak, REFERENCE_FLOOR)
            self._set = True

    def follow(self, peak: float) -> None:
        """Blend a learned frame's peak into the reference."""
        self.value += REFERENCE_RATE * (peak - self.value)
        self.value = max(self.value, REFERENCE_FLOOR)
