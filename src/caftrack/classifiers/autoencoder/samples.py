"""Training samples for the classifiers (paper III.B first frame, III.C online update).

The paper fixes the counts (10 positives, 100 negatives, IV.A) but not how the samples are
drawn; we follow DLT's code, which CAF builds on (docs/deviations.md):

* first-frame positives: the target patch and its 8 neighbours shifted by one pixel
  (DLT ``samplePos_DLT``), plus the target once more = 10 patches;
* online positives: the first frame's target patch plus the most recent tracked patches
  (DLT keeps the last ``maxbasis = 10``); caf-plus also keeps all first-frame positives;
* negatives: the target shifted by ``N(0, (size / spread)^2)`` in x and y, redrawn while the
  shift is within ``min_shift`` of the box size in both directions (DLT ``sampleNeg``).
"""

from __future__ import annotations

from collections import deque

import torch


def class_weights(labels: torch.Tensor, balanced: bool = True) -> torch.Tensor:
    """Each sample's weight in the fine-tuning's loss (gap, docs/deviations.md): with ``balanced``
    each class gets half of the loss, so that 10 positives are not outvoted by 100 negatives; else 1 each."""
    if not balanced:
        return torch.ones_like(labels)
    n_pos = float(labels.sum())
    n_neg = float(len(labels)) - n_pos
    return torch.where(labels > 0.5, len(labels) / (2 * max(n_pos, 1.0)), len(labels) / (2 * max(n_neg, 1.0)))


def first_frame_positive_states(state: torch.Tensor, count: int = 10) -> torch.Tensor:
    """The target state, its 3x3 one-pixel shifts, then the target repeated up to ``count`` rows."""
    rows = []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            s = state.clone()
            s[0] += dx
            s[1] += dy
            rows.append(s)
    while len(rows) < count:
        rows.append(state.clone())
    return torch.stack(rows[:count])


def negative_states(state: torch.Tensor, count: int, generator: torch.Generator, spread: float = 8.0,
                    min_shift: float = 0.25, scale_std: float = 0.0, patch: int = 32) -> torch.Tensor:
    """``count`` states shifted away from ``state`` (vectorised rejection sampling, DLT sampleNeg).

    ``scale_std > 0`` also multiplies each negative's scale by ``exp(N(0, scale_std^2))``.
    """
    w = float(state[2]) * patch
    h = w * float(state[4])
    size = torch.tensor([w, h], dtype=torch.float64)
    out = torch.empty((0, 2), dtype=torch.float64)
    while out.shape[0] < count:
        shifts = torch.randn((4 * count, 2), generator=generator, dtype=torch.float64) * size / spread
        keep = (shifts.abs() >= min_shift * size).any(dim=1)
        out = torch.cat([out, shifts[keep]])
    states = state.to(torch.float64).reshape(1, 6).repeat(count, 1)
    states[:, :2] += out[:count]
    if scale_std > 0:
        states[:, 2] *= torch.exp(torch.randn(count, generator=generator, dtype=torch.float64) * scale_std)
    return states


class SamplePool:
    """Positive patches for online fine-tuning: the first target patch + the last ``capacity - 1`` tracked ones."""

    def __init__(self, first_patch: torch.Tensor, capacity: int = 10, long_term: torch.Tensor | None = None):
        self.first = first_patch
        self.recent: deque[torch.Tensor] = deque(maxlen=max(capacity - 1, 0))
        #: caf-plus: the first frame's positives, kept for the whole run (long-term memory)
        self.long_term = long_term

    def add(self, patch: torch.Tensor) -> None:
        self.recent.append(patch)

    def positives(self) -> torch.Tensor:
        recent = torch.stack([self.first, *self.recent])
        return recent if self.long_term is None else torch.cat([self.long_term, recent])
