"""The one model-update rule of caf-plus's window classifiers: a running average.

The correlation filter (MOSSE / DSST), the scale filter (DSST) and the colour histograms
(Staple) all learn ``model <- (1 - rate) model + rate new`` each frame; the first frame
(``rate`` 1, or no model yet) sets the model.
"""

from __future__ import annotations

import numpy as np


def blend(old: np.ndarray | None, new: np.ndarray, rate: float) -> np.ndarray:
    """``new`` when there is no ``old`` model or ``rate >= 1``, else ``(1 - rate) old + rate new``."""
    if old is None or rate >= 1.0:
        return new
    return (1 - rate) * old + rate * new
