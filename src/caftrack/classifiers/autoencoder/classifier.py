"""A CAF classifier: a trained encoder (1024-500-100) plus one sigmoid output unit (paper III.B).

Its output for a patch is the confidence that the patch is the target. It is fine-tuned on the
first frame's positives and negatives and again online when the fused confidence falls below
tau (III.C), by full-batch gradient descent on the DeepLearnToolbox squared-error loss that DLT
uses, ``0.5 * sum((y_hat - y)^2) / m``, with an L2 penalty on the weights.
"""

from __future__ import annotations

import copy
import math

import torch
from torch import nn

from .network import DeepAutoEncoder
from .sgd import weight_decay_sgd


class Classifier(nn.Module):
    def __init__(self, autoencoder: DeepAutoEncoder, generator: torch.Generator | None = None):
        super().__init__()
        self.encoder = copy.deepcopy(autoencoder.encoder)
        last = self.encoder[-2]
        assert isinstance(last, nn.Linear)
        width = last.out_features
        self.head = nn.Linear(width, 1)
        r = 4.0 * math.sqrt(6.0 / (width + 1))  # DeepLearnToolbox sigmoid initialisation
        with torch.no_grad():
            self.head.weight.copy_((torch.rand(self.head.weight.shape, generator=generator) * 2 - 1) * r)
            self.head.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, 1024)`` features -> ``(N,)`` confidences in (0, 1)."""
        return torch.sigmoid(self.head(self.encoder(x))).squeeze(-1)

    def confidence(self, x: torch.Tensor, precision: str = "float32") -> torch.Tensor:
        """Confidences without autograd; ``precision="bfloat16"`` runs the matrix products in
        bfloat16 (``torch.autocast``; AMX / AVX-512-BF16 on recent x86 CPUs) and returns float32."""
        with torch.inference_mode():
            if precision == "bfloat16":
                with torch.autocast("cpu", dtype=torch.bfloat16):
                    return self.forward(x).float()
            return self.forward(x)

    def fine_tune(self, x: torch.Tensor, y: torch.Tensor, iterations: int, learning_rate: float,
                  weight_decay: float, balanced: bool = True) -> float:
        """Full-batch gradient descent for ``iterations`` steps; returns the final loss.

        ``balanced`` (gap, docs/deviations.md): each class gets half of the loss, so that 10
        positives are not outvoted by 100 negatives (otherwise the target's confidence stays far
        below tau = 0.8 and the classifiers are fine-tuned on every frame).
        """
        opt = weight_decay_sgd(self.named_parameters(), learning_rate, weight_decay)
        y = y.to(x.dtype)
        if balanced:
            n_pos = float(y.sum())
            n_neg = float(len(y)) - n_pos
            w = torch.where(y > 0.5, len(y) / (2 * max(n_pos, 1.0)), len(y) / (2 * max(n_neg, 1.0)))
        else:
            w = torch.ones_like(y)
        loss = torch.zeros(())
        with torch.enable_grad():
            for _ in range(iterations):
                opt.zero_grad(set_to_none=True)
                loss = 0.5 * (w * (self.forward(x) - y).pow(2)).sum() / x.shape[0]
                loss.backward()
                opt.step()
        return float(loss.detach())
