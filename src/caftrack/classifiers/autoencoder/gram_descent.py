"""The fine-tuning's gradient descent with the first trained layer solved through the samples' Gram matrix.

The classifiers' fine-tuning (paper III.B, III.C) is full-batch gradient descent on a fixed set of
samples ``X`` (``N x d``: 10-21 positives and 100 negatives, 1024 inputs). The first layer that
learns, ``Z = X W^T + b`` (``W``: ``k x d``, 500 x 1024), sees the same ``X`` on every iteration, so
its step needs neither ``W`` nor a product with ``X``. With ``D_t = dLoss/dZ_t`` (``N x k``) and the
DeepLearnToolbox L2 penalty ``c`` on the weights (none on the bias), one step at rate ``r`` is

    W_{t+1} = (1 - r c) W_t - r D_t^T X,        b_{t+1} = b_t - r sum_n D_t[n]

so the layer's output on the samples moves by products of ``N x N`` and ``N x k`` matrices only:

    X W_{t+1}^T = (1 - r c) X W_t^T - r (X X^T) D_t

and after ``T`` steps ``W_T = (1 - r c)^T W_0 - r A^T X`` with ``A = sum_t (1 - r c)^(T-1-t) D_t``.
Two ``N x d x k`` products in all (the first output and the last update) instead of two per
iteration, and one write of ``W`` instead of one per iteration: the same descent in exact
arithmetic (the kernel form of a linear layer's gradient step), a different rounding. The layers
above (the code layer and the sigmoid unit) are stepped by autograd and ``torch.optim.SGD`` as
before. Used with ``autoencoder.tune_solver = "gram"`` (caf-plus since 0.7); ``"autograd"`` (every
layer through autograd) stays the default, so ``caf``'s boxes keep their last bits.
"""

from __future__ import annotations

from typing import Callable

import torch
from torch import nn

from .sgd import weight_decay_sgd


def _product(a: torch.Tensor, b: torch.Tensor, low: bool) -> torch.Tensor:
    """``a @ b`` in float32, or with the operands rounded to bfloat16 (``torch.autocast``'s matmul)."""
    if low:
        return (a.to(torch.bfloat16) @ b.to(torch.bfloat16)).float()
    return a @ b


def gram_descent(first: nn.Linear, rest: nn.Module, head_params: list[tuple[str, nn.Parameter]],
                 x: torch.Tensor, loss_of: Callable[[torch.Tensor], torch.Tensor], iterations: int,
                 learning_rate: float, weight_decay: float, low: bool = False) -> torch.Tensor:
    """``iterations`` steps of full-batch gradient descent on ``loss_of(rest(first(x)))``, with
    ``first`` stepped through the Gram matrix of ``x`` (module docstring) and ``rest``'s and
    ``head_params``' parameters by ``torch.optim.SGD`` (the penalty on ``*weight`` only, as
    :func:`~caftrack.classifiers.autoencoder.sgd.weight_decay_sgd`). ``loss_of`` maps ``rest``'s
    output to the scalar loss. ``low``: the two large products (and ``rest``'s, under
    ``torch.autocast``) in bfloat16; the Gram matrix, the recursion and the weights stay float32.
    Returns the last iteration's loss (before its step), as the autograd loop does.
    """
    x = x.to(first.weight.dtype)  # the network's float type (float32; float64 in tests)
    keep = 1.0 - learning_rate * weight_decay
    with torch.no_grad():
        w0 = first.weight.detach()
        bias = first.bias.detach().clone()
        out = _product(x, w0.t(), low)  # X W_0^T, N x k
        gram = x @ x.t()  # N x N in the network's type, never bfloat16: the recursion's only product with X
        accumulated = torch.zeros_like(out)  # A of the module docstring
    opt = weight_decay_sgd([*rest.named_parameters(), *head_params], learning_rate, weight_decay, fused=True)
    loss = torch.zeros(())
    for _ in range(iterations):
        opt.zero_grad(set_to_none=True)
        z = (out + bias).requires_grad_(True)
        with torch.enable_grad():
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=low):
                h = rest(z)
            loss = loss_of(h)
            loss.backward()
        opt.step()
        with torch.no_grad():
            delta = z.grad
            assert delta is not None
            out = keep * out - learning_rate * (gram @ delta)
            bias = bias - learning_rate * delta.sum(0)
            accumulated = keep * accumulated + delta
    if iterations:
        with torch.no_grad():
            step = _product(accumulated.t(), x, low)  # A^T X, k x d
            first.weight.mul_(keep ** iterations).add_(step, alpha=-learning_rate)  # w0 is its storage
            first.bias.copy_(bias)
    return loss.detach()
