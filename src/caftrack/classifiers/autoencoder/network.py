"""The deep auto-encoder 1024-500-100-500-1024 (paper Section III.A, Fig. 2).

Sigmoid units throughout, as in the DeepLearnToolbox that DLT and CAF build on; the encoder
(1024-500-100) becomes the body of a classifier (:mod:`caftrack.classifiers.autoencoder.classifier`).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .channels import CHANNELS  # noqa: F401 - the two networks of III.A, re-exported

LAYERS: tuple[int, ...] = (1024, 500, 100, 500, 1024)  # Fig. 2


def _sigmoid_mlp(sizes: tuple[int, ...]) -> nn.Sequential:
    mods: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        mods += [nn.Linear(a, b), nn.Sigmoid()]
    return nn.Sequential(*mods)


class DeepAutoEncoder(nn.Module):
    """1024-500-100-500-1024 sigmoid auto-encoder; ``encoder`` and ``decoder`` halves."""

    def __init__(self, layers: tuple[int, ...] = LAYERS, generator: torch.Generator | None = None):
        super().__init__()
        if len(layers) % 2 == 0 or tuple(layers) != tuple(reversed(layers)):
            raise ValueError(f"an auto-encoder needs symmetric odd-length layers, got {layers}")
        mid = len(layers) // 2
        self.layers = tuple(layers)
        self.encoder = _sigmoid_mlp(tuple(layers[: mid + 1]))
        self.decoder = _sigmoid_mlp(tuple(layers[mid:]))
        self.reset_parameters(generator)

    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """DeepLearnToolbox's initialisation for sigmoid nets: U(-r, r), r = 4 sqrt(6/(fan_in+fan_out)); biases 0."""
        for m in self.modules():
            if isinstance(m, nn.Linear):
                r = 4.0 * math.sqrt(6.0 / (m.in_features + m.out_features))
                with torch.no_grad():
                    m.weight.copy_((torch.rand(m.weight.shape, generator=generator) * 2 - 1) * r)
                    m.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(x))
