"""The particle filter over six affine parameters (paper III.C, Eq. 6, 9-11; Algorithm 1).

* Transition ``p(s_t | s_{t-1})``: zero-mean Gaussian with per-parameter standard deviations
  (``CAFConfig.transition_std``), added to resampled particles as in IVT/DLT's condensation.
* Observation, Eq. (9): ``p(y | s_i) = exp((c_i - min c) / sigma) / sum_k exp((c_k - min c) / sigma)``
  with sigma = 0.001. Computed in the log domain (a log-softmax of ``c / sigma``), because
  ``exp((c - min c) / 0.001)`` overflows any float once confidences differ by more than ~0.7.
* Weights, Eq. (11): ``w_i = w_{t-1,i} p(y | s_i)``, normalised, kept as log-weights.
* Estimate: the particle with the maximum weight (Algorithm 1).
* Resampling (gap, docs/deviations.md): multinomial on the weights before each propagation,
  as IVT/DLT do; after it the weights are uniform, so Eq. (11) then equals Eq. (9).
"""

from __future__ import annotations

import math

import torch


def log_likelihood(confidence: torch.Tensor, sigma: float) -> torch.Tensor:
    """log of Eq. (9), normalised over particles; finite for any finite confidences."""
    c = confidence.to(torch.float64)
    z = (c - c.min()) / sigma
    return z - torch.logsumexp(z, 0)


def likelihood(confidence: torch.Tensor, sigma: float) -> torch.Tensor:
    """Eq. (9) as probabilities (sum to 1)."""
    return torch.exp(log_likelihood(confidence, sigma))


class ParticleFilter:
    """N particles over ``(cx, cy, scale, rotation, aspect, skew)`` with log-weights."""

    def __init__(self, state: torch.Tensor, num_particles: int, transition_std, generator: torch.Generator,
                 resample: bool = True):
        self.n = int(num_particles)
        self.std = torch.as_tensor(transition_std, dtype=torch.float64)
        self.gen = generator
        self.resample_every_frame = resample
        self.states = state.to(torch.float64).reshape(1, 6).repeat(self.n, 1)
        self.log_w = self._uniform_log_weights()

    def _uniform_log_weights(self) -> torch.Tensor:
        return torch.full((self.n,), -math.log(self.n), dtype=torch.float64)

    @property
    def weights(self) -> torch.Tensor:
        return torch.exp(self.log_w)

    def resample(self) -> None:
        """Multinomial resampling on the current weights; weights become uniform."""
        idx = torch.multinomial(self.weights, self.n, replacement=True, generator=self.gen)
        self.states = self.states[idx]
        self.log_w = self._uniform_log_weights()

    def propagate(self, std: torch.Tensor | None = None, drift: torch.Tensor | None = None) -> torch.Tensor:
        """Importance sampling step: (resample, then) add the Gaussian transition noise; returns the states.

        ``std`` replaces the filter's transition std for this frame (caf-plus: relative to the
        target's size) and ``drift`` is added to every particle (caf-plus: velocity); the
        paper's filter passes neither.
        """
        if self.resample_every_frame:
            self.resample()
        scale = self.std if std is None else torch.as_tensor(std, dtype=torch.float64)
        noise = torch.randn(self.states.shape, generator=self.gen, dtype=torch.float64) * scale
        self.states = self.states + noise
        if drift is not None:
            self.states = self.states + torch.as_tensor(drift, dtype=torch.float64)
        # keep scale and aspect positive so every particle is a proper box
        self.states[:, 2].clamp_(min=1e-3)
        self.states[:, 4].clamp_(min=1e-3)
        return self.states

    def observe(self, confidence: torch.Tensor, sigma: float) -> int:
        """Eq. (9) then Eq. (11); returns the index of the maximum-weight particle."""
        self.log_w = self.log_w + log_likelihood(confidence, sigma)
        self.log_w = self.log_w - torch.logsumexp(self.log_w, 0)
        return int(torch.argmax(self.log_w))
