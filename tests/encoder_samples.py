"""Fine-tuning inputs for the encoder-classifier tests: CIFAR-10 test patches (the bundled fixture,
gray 32 x 32) as features, labelled positives first, and the shipped gray encoder with a seeded
sigmoid unit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from caftrack.classifiers.autoencoder.classifier import EncoderClassifier
from caftrack.classifiers.autoencoder.weights import load_autoencoders

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"


def patches(start: int, count: int) -> torch.Tensor:
    """``count`` fixture patches from ``start`` as ``(count, 1024)`` float32 features in [0, 1]."""
    return torch.from_numpy(np.load(FIXTURE)[start:start + count].reshape(count, -1).astype(np.float32) / 255.0)


def samples(n_pos: int, n_neg: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The first ``n_pos + n_neg`` patches and their labels (1 for the first ``n_pos``)."""
    return patches(0, n_pos + n_neg), torch.cat([torch.ones(n_pos), torch.zeros(n_neg)])


def gray_network() -> EncoderClassifier:
    """The shipped gray encoder + a sigmoid unit drawn with seed 0."""
    return EncoderClassifier(load_autoencoders(None)["gray"], generator=torch.Generator().manual_seed(0))
