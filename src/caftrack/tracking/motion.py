"""The motion model: where the particles go each frame (III.C; caf-plus: docs/caf-plus.md, lever 2).

:class:`MotionModel` predicts the target's state for the classifiers' :meth:`look`, then draws
the particles: resampling and the Gaussian transition of the particle filter, with caf-plus's
changes below, and seeds around the classifiers' proposals. With ``MotionConfig()`` (all 0) and
no proposals it is exactly the paper's random walk.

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
from typing import Sequence

import torch

from ..classifiers.base import Proposal
from ..patches.warping import ASPECT, SCALE
from .config import MotionConfig
from .particle_filter import ParticleFilter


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
                generator: torch.Generator, patch: int = 32, scale: float | None = None) -> torch.Tensor:
    """``count`` states around ``center`` (translation std ``std x sqrt(w h)``), with ``state``'s
    shape (or its shape at ``scale``) and the scale multiplied by ``1 + N(0, scale_std^2)``."""
    out = state.to(torch.float64).reshape(1, 6).repeat(count, 1)
    if scale is not None:
        out[:, SCALE] = float(scale)
    size = target_size(out[0], patch)
    noise = torch.randn((count, 3), generator=generator, dtype=torch.float64)
    out[:, 0] = float(center[0]) + noise[:, 0] * std * size
    out[:, 1] = float(center[1]) + noise[:, 1] * std * size
    out[:, SCALE] = out[:, SCALE] * (1 + scale_std * noise[:, 2])
    return out


def bound_aspect(states: torch.Tensor, aspect0: float, bound: float) -> None:
    """Clamp the aspect column in place to ``[aspect0 / bound, aspect0 * bound]`` (``bound`` >= 1)."""
    states[:, ASPECT].clamp_(min=aspect0 / bound, max=aspect0 * bound)


class MotionModel:
    """Prediction and particle drawing for one target (module docstring)."""

    def __init__(self, settings: MotionConfig, state0: torch.Tensor, generator: torch.Generator):
        self.settings = settings
        self.aspect0 = float(state0[ASPECT])
        self.generator = generator
        self.drift = torch.zeros(6, dtype=torch.float64)

    def predict(self, previous: torch.Tensor) -> torch.Tensor:
        """The predicted state: the last estimate moved by the velocity drift (0 without velocity)."""
        return previous + self.drift

    def propagate(self, pf: ParticleFilter, previous: torch.Tensor, proposals: Sequence[Proposal]) -> torch.Tensor:
        """Importance sampling (III.C): resample and transition (size-relative noise and velocity
        when set), then seed each proposal's share of the particles, then bound the aspect."""
        s = self.settings
        std = drift = None
        if s.relative_translation_std or s.relative_scale_std or s.relative_aspect_std:
            std = transition_std(previous, s.relative_translation_std, s.relative_scale_std, s.relative_aspect_std)
            std = std + pf.std  # the configured absolute part (zeros in caf-plus)
        if s.velocity:
            drift = self.drift
        states = pf.propagate(std, drift)
        start = 0
        for p in proposals:
            k = min(int(round(p.fraction * pf.n)), pf.n - start)
            states[start:start + k] = seed_states(previous, p.center, k, p.std, s.relative_scale_std,
                                                  self.generator, scale=p.scale)
            start += k
        if s.aspect_bound:
            bound_aspect(states, self.aspect0, s.aspect_bound)
        return states

    def relocate(self, prediction: torch.Tensor, find: Proposal) -> torch.Tensor:
        """The prediction moved to a recovery find (:mod:`caftrack.tracking.recovery`): its centre
        (and scale, if it has one); the velocity starts again from 0."""
        moved = prediction.clone()
        moved[0], moved[1] = float(find.center[0]), float(find.center[1])
        if find.scale is not None:
            moved[SCALE] = float(find.scale)
        self.drift = torch.zeros(6, dtype=torch.float64)
        return moved

    def observe(self, previous: torch.Tensor, estimate: torch.Tensor) -> None:
        """The frame's estimate: the velocity for the next prediction."""
        if self.settings.velocity:
            self.drift = velocity(previous, estimate, self.settings.velocity)
