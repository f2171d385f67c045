"""Classifier adaptive fusion: Eq. (1)-(5) and the fused confidence of Eq. (8) (paper III.B).

For each classifier j the top ``n = 10% x N`` particles by its confidence give a state mean
``u_j`` (Eq. 1) and a state variance ``sigma_j^2 = sum_i (s_i - u_j)^T (s_i - u_j) / (n - 1)``
(Eq. 2, a scalar: the trace of the sample covariance). ``u`` is the mean of the ``u_j`` (Eq. 3),
``a_hat_j = 1 / (|u_j - u| * sigma_j^2)`` (Eq. 4) and ``a_j = a_hat_j / sum a_hat`` (Eq. 5).

Two traps, handled explicitly (docs/deviations.md):

1. With M = 2 and u = (u1 + u2)/2, ``|u1 - u| = |u2 - u| = |u1 - u2| / 2``: the distance factor
   of Eq. (4) is the same for both classifiers and cancels in Eq. (5). The weights therefore
   depend only on the spreads, ``a_j = (1/sigma_j^2) / sum_k (1/sigma_k^2)``, whenever the
   distance is non-zero. We keep Eq. (4) literally (it matters for M > 2).
2. Either factor can be 0 (identical means; identical top particles, e.g. after resampling
   with the peaky sigma = 0.001 likelihood). Each factor is floored at ``eps`` before
   dividing, so the weights are always finite, non-negative and sum to 1; when both
   classifiers are degenerate in the same way they get equal weight.

``|.|`` is the Euclidean norm over the six state parameters, in their own units (pixels for
translation dominate, as in the paper's state space).
"""

from __future__ import annotations

import torch

from .config import FusionConfig


def top_count(num_particles: int, fraction: float) -> int:
    """n = fraction x N, at least 2 so that Eq. (2)'s n - 1 is positive."""
    return max(2, min(num_particles, int(round(fraction * num_particles))))


def state_mean_variance(states: torch.Tensor, confidence: torch.Tensor,
                        fraction: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. (1) and (2) for one classifier: mean ``(6,)`` and scalar variance of its top particles."""
    n = top_count(states.shape[0], fraction)
    idx = torch.topk(confidence, n, sorted=False).indices
    top = states[idx].to(torch.float64)
    mean = top.mean(0)
    var = ((top - mean) ** 2).sum() / (n - 1)
    return mean, var


def adaptive_weights(states: torch.Tensor, confidences: torch.Tensor, fraction: float = 0.1,
                     eps: float = 1e-6) -> torch.Tensor:
    """Fusion weights ``a_j`` of Eq. (1)-(5) for ``confidences`` of shape ``(M, N)``; returns ``(M,)`` float64."""
    means, variances = zip(*(state_mean_variance(states, c, fraction) for c in confidences))
    means_t = torch.stack(means)  # (M, 6)
    var_t = torch.stack(variances)  # (M,)
    u = means_t.mean(0)  # Eq. (3)
    dist = torch.linalg.vector_norm(means_t - u, dim=1)
    a_hat = 1.0 / (dist.clamp_min(eps) * var_t.clamp_min(eps))  # Eq. (4), factors floored at eps
    return a_hat / a_hat.sum()  # Eq. (5)


def fusion_weights(settings: FusionConfig, states: torch.Tensor, confidences: torch.Tensor) -> torch.Tensor:
    """The ``(M,)`` float64 weights of ``settings.rule``: Eq. (1)-(5) (``adaptive``), 1/M each
    (``average``), or ``settings.weights`` normalised to sum 1 (``fixed``)."""
    if settings.rule == "adaptive":
        return adaptive_weights(states, confidences, settings.top_fraction, settings.eps)
    m = confidences.shape[0]
    if settings.rule == "average":
        return torch.full((m,), 1.0 / m, dtype=torch.float64)
    w = torch.tensor(settings.weights, dtype=torch.float64)
    return w / w.sum()


def fuse(confidences: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Eq. (8): ``c_i = sum_j a_j c_i^j`` for ``(M, N)`` confidences and ``(M,)`` weights."""
    return (weights.to(confidences.dtype)[:, None] * confidences).sum(0)


def gated(fused: torch.Tensor, confidences: torch.Tensor, gate: int | None) -> torch.Tensor:
    """caf-plus's ``fusion.gate``: the fused confidence of Eq. (8) times classifier ``gate``'s own
    (a particle it rejects cannot win); ``fused`` itself when ``gate`` is None (the paper)."""
    if gate is None:
        return fused
    return fused * confidences[gate]
