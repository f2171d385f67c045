"""SGD with the DeepLearnToolbox's L2 penalty: on the weights only, never on the biases.

Used by offline training (paper IV.A, weight penalty 1e-4) and by the classifiers' online
fine-tuning (DLT's online penalty).
"""

from __future__ import annotations

from typing import Iterable

import torch


def weight_decay_sgd(named_parameters: Iterable[tuple[str, torch.nn.Parameter]], learning_rate: float,
                     weight_decay: float, momentum: float = 0.0, fused: bool = False) -> torch.optim.SGD:
    """``torch.optim.SGD`` with ``weight_decay`` on parameters named ``*weight`` and 0 on ``*bias``.

    ``fused`` uses torch's fused CPU kernel (one call per step instead of several per
    parameter; the same update, possibly not the same last bits).
    """
    named = list(named_parameters)
    weights = [p for n, p in named if n.endswith("weight")]
    biases = [p for n, p in named if n.endswith("bias")]
    return torch.optim.SGD([{"params": weights, "weight_decay": weight_decay},
                            {"params": biases, "weight_decay": 0.0}], lr=learning_rate, momentum=momentum,
                           fused=True if fused else None)
