"""caf-plus's motion model: where the particles go (docs/caf-plus.md, lever "motion").

The paper's transition is a fixed zero-mean Gaussian random walk over the six affine
parameters (III.C), which a target moving more than a few pixels per frame, or a large target,
outruns. caf-plus keeps the Gaussian but

* scales its translation std with the target's size ``sqrt(w h)`` and its scale / aspect std
  with the current scale / aspect (:func:`transition_std`);
* adds a constant-velocity drift (:func:`velocity`);
* draws part of the particles around the correlation filter's peak, which is searched over a
  window much larger than the random walk reaches (:func:`seed_states`);
* keeps the aspect within a bound of the first frame's (:func:`bound_aspect`).
"""

from __future__ import annotations

import math

import torch

from .warping import ASPECT, SCALE


def target_size(state: torch.Tensor, patch: int = 32) -> float:
    """``sqrt(w h)`` of a state ``(cx, cy, scale, rot, aspect, skew)`` in pixels."""
    w = float(state[SCALE]) * patch
    return math.sqrt(w * w * float(state[ASPECT]))


def transition_std(state: torch.Tensor, translation: float, scale: float, aspect: float,
                   patch: int = 32) -> torch.Tensor:
    """Per-parameter std: ``translation x sqrt(w h)`` px for x and y, ``scale x s`` and
    ``aspect x a`` for scale and aspect, 0 for rotation and skew."""
    size = target_size(state, patch)
    return torch.tensor([translation * size, translation * size, scale * float(state[SCALE]), 0.0,
                         aspect * float(state[ASPECT]), 0.0], dtype=torch.float64)


def velocity(previous: torch.Tensor, current: torch.Tensor, factor: float) -> torch.Tensor:
    """Drift for the next frame: ``factor`` x the centre's last displacement (6 values)."""
    drift = torch.zeros(6, dtype=torch.float64)
    drift[:2] = factor * (current[:2] - previous[:2])
    return drift


def seed_states(state: torch.Tensor, center: tuple[float, float], count: int, std: float, scale_std: float,
                generator: torch.Generator, patch: int = 32) -> torch.Tensor:
    """``count`` states around ``center`` (translation std ``std x sqrt(w h)``), with ``state``'s
    shape and the scale multiplied by ``1 + N(0, scale_std^2)``."""
    size = target_size(state, patch)
    out = state.to(torch.float64).reshape(1, 6).repeat(count, 1)
    noise = torch.randn((count, 3), generator=generator, dtype=torch.float64)
    out[:, 0] = float(center[0]) + noise[:, 0] * std * size
    out[:, 1] = float(center[1]) + noise[:, 1] * std * size
    out[:, SCALE] = out[:, SCALE] * (1 + scale_std * noise[:, 2])
    return out


def bound_aspect(states: torch.Tensor, aspect0: float, bound: float) -> None:
    """Clamp the aspect column in place to ``[aspect0 / bound, aspect0 * bound]`` (``bound`` >= 1)."""
    states[:, ASPECT].clamp_(min=aspect0 / bound, max=aspect0 * bound)
