"""Both auto-encoder classifiers' fine-tunings of a frame in one batched pass (``autoencoder.tune_solver = "joint"``).

The gray and the gradient classifier (paper III.B, III.C) fine-tune on the same frames, on the
features of the same patches (the same number of samples), with the same iterations, rate and
penalty. Each network's descent here is the Gram solver's
(:mod:`~caftrack.classifiers.autoencoder.gram_descent`: the first trained layer steps through the
samples' Gram matrix), with two differences that change no step in exact arithmetic:

* the layers above the first trained one (the code layer and the sigmoid unit) are backpropagated by
  hand, ``dLoss/dz = g``, ``dW = g^T a``, ``dLoss/da = g W``, ``g' = dLoss/da * a (1 - a)`` for each
  sigmoid layer ``sigmoid(a W^T + b)``, and stepped as ``W <- (1 - r c) W - r dW``, ``b <- b - r db``
  (the DeepLearnToolbox penalty ``c`` on the weights only, as ``torch.optim.SGD`` with weight decay),
  instead of autograd and an optimizer object;
* the networks are stacked along a batch dimension, so that every product is one ``torch.bmm`` for
  all of them: half the kernel calls (the same arithmetic) when both classifiers fine-tune.

The rounding differs from ``"gram"``'s: with ``precision = "bfloat16"`` every matrix product of the
encoder's layers takes bfloat16 operands and gives float32 (``torch.autocast`` also keeps the
activations in bfloat16); the elementwise steps, the sigmoid unit, the Gram matrix and the recursion
are float32. Tests hold it to autograd's descent to 1e-10 in float64.

:class:`JointTuning` is the queue that lets the classifiers, which learn one after another, have their
fine-tunings run together: each submits its own, and when every running auto-encoder classifier of
the tracker has submitted, they run as one batch (leftovers run before a network is next used;
a tracker's new target clears what an interrupted frame left).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import torch
from torch import nn

from .samples import class_weights


class Network(Protocol):
    """What the descent needs of an :class:`~caftrack.classifiers.autoencoder.classifier.EncoderClassifier`."""

    encoder: nn.Sequential
    head: nn.Linear

    def linears(self) -> list[nn.Linear]: ...

    def bfloat16_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]: ...

    def weights_changed(self) -> None: ...


def _bmm(a: torch.Tensor, b: torch.Tensor, low: bool) -> torch.Tensor:
    """Batched ``a @ b``, with bfloat16 operands and a float32 result when ``low``."""
    if low:
        return torch.bmm(a.to(torch.bfloat16), b.to(torch.bfloat16)).to(a.dtype)
    return torch.bmm(a, b)


def joint_descent(nets: list[Network], xs: list[torch.Tensor], ys: list[torch.Tensor], iterations: int,
                  learning_rate: float, weight_decay: float, low: bool = False, frozen: int = 0,
                  balanced: bool = True) -> list[float]:
    """``iterations`` steps of full-batch gradient descent of every network ``nets[i]`` (an
    :class:`~caftrack.classifiers.autoencoder.classifier.EncoderClassifier`) on its samples
    ``xs[i]`` (``N x 1024``, the same ``N`` for all) and labels ``ys[i]``, with the encoder's first
    ``frozen`` layers kept (module docstring). The weights are written in place (and each network's
    rounded copies forgotten); returns each network's last loss (before its step), as the other
    solvers do."""
    if not nets:
        return []
    if len({tuple(x.shape) for x in xs}) != 1 or len(xs) != len(nets) or len(ys) != len(nets):
        raise ValueError("joint_descent needs one (N, d) sample matrix of one shape and one label vector per network")
    dtype = nets[0].head.weight.dtype
    layers = [net.linears() for net in nets]  # the encoder's linear layers, then the sigmoid unit
    keep = 1.0 - learning_rate * weight_decay
    with torch.no_grad():
        inputs = []
        for net, x in zip(nets, xs):
            if frozen:
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=low):
                    x = net.encoder[:2 * frozen](x)
            inputs.append(x.to(dtype))
        x = torch.stack(inputs)  # k x N x d
        n = x.shape[1]
        y = torch.stack([v.to(dtype) for v in ys])[:, :, None]  # k x N x 1
        w = torch.stack([class_weights(v.to(dtype), balanced) for v in ys])[:, :, None]

        def stacked(i: int, name: str) -> torch.Tensor:
            return torch.stack([getattr(ls[i], name).detach() for ls in layers]).clone()

        depth = len(layers[0])
        weights = [stacked(i, "weight") for i in range(frozen + 1, depth)]  # the layers above, k x out x in
        biases = [stacked(i, "bias")[:, None] for i in range(frozen + 1, depth)]  # k x 1 x out
        bias = stacked(frozen, "bias")[:, None]
        if low:  # the first trained layer's weights as the last forward pass rounded them (the same bits)
            x_low = x.to(torch.bfloat16)
            w0 = torch.stack([net.bfloat16_layers()[frozen][0] for net in nets])
            out = torch.bmm(x_low, w0.transpose(1, 2)).to(dtype)  # X W_0^T, k x N x 500
        else:
            out = torch.bmm(x, stacked(frozen, "weight").transpose(1, 2))
        gram = torch.bmm(x, x.transpose(1, 2))  # k x N x N, never bfloat16
        accumulated = torch.zeros_like(out)
        loss = torch.zeros(len(nets), dtype=dtype)
        for _ in range(iterations):
            acts = [torch.sigmoid(out + bias)]
            for j, (wj, bj) in enumerate(zip(weights, biases)):
                head = j == len(weights) - 1  # the sigmoid unit runs in the network's type
                acts.append(torch.sigmoid(_bmm(acts[-1], wj.transpose(1, 2), low and not head) + bj))
            p = acts.pop()
            r = p - y
            loss = 0.5 * (w * r * r).sum((1, 2)) / n
            g = (w * r / n) * p * (1 - p)  # dLoss / d(the sigmoid unit's input)
            for j in reversed(range(len(weights))):
                head = j == len(weights) - 1
                a = acts[j]
                step_w = _bmm(g.transpose(1, 2), a, low and not head)
                step_b = g.sum(1, keepdim=True)
                g = _bmm(g, weights[j], low and not head) * a * (1 - a)  # with the weights before the step
                weights[j].mul_(keep).sub_(step_w, alpha=learning_rate)
                biases[j].sub_(step_b, alpha=learning_rate)
            # g is dLoss/dZ of the first trained layer: the Gram solver's recursion
            out = keep * out - learning_rate * torch.bmm(gram, g)
            bias = bias - learning_rate * g.sum(1, keepdim=True)
            accumulated = keep * accumulated + g
        if iterations:
            at = accumulated.transpose(1, 2)
            change = torch.bmm(at.to(torch.bfloat16), x_low).to(dtype) if low else torch.bmm(at, x)  # A^T X
            for i, ls in enumerate(layers):
                ls[frozen].weight.mul_(keep ** iterations).add_(change[i], alpha=-learning_rate)
                ls[frozen].bias.copy_(bias[i, 0])
                for j, layer in enumerate(ls[frozen + 1:]):
                    layer.weight.copy_(weights[j][i])
                    layer.bias.copy_(biases[j][i, 0])
    for net in nets:
        net.weights_changed()  # its bfloat16 copies are of the old weights
    return [float(v) for v in loss]


@dataclass
class _Request:
    net: Network
    x: torch.Tensor
    y: torch.Tensor
    iterations: int
    learning_rate: float
    weight_decay: float
    low: bool


class JointTuning:
    """One tracker's pending fine-tunings (module docstring): ``channels`` are its running
    auto-encoder classifiers; :meth:`submit` runs the batch once all of them have submitted."""

    def __init__(self, channels: tuple[str, ...]):
        self.channels = frozenset(channels)
        self._pending: dict[str, _Request] = {}

    def submit(self, channel: str, net: Network, x: torch.Tensor, y: torch.Tensor, iterations: int,
               learning_rate: float, weight_decay: float, low: bool) -> None:
        """Queue ``channel``'s fine-tuning of ``net`` (arguments as :func:`joint_descent`'s, every
        layer learning: the tracker freezes none); a second request of the same channel first runs
        the queue."""
        if channel in self._pending:
            self.flush()
        self._pending[channel] = _Request(net, x, y, iterations, learning_rate, weight_decay, low)
        if self.channels <= set(self._pending):
            self.flush()

    def clear(self) -> None:
        """Drop every pending request (a new target: requests left by an interrupted frame are of old networks)."""
        self._pending = {}

    def flush(self) -> None:
        """Run every pending fine-tuning: those with the same sample shape and settings in one batch,
        each group leaving the queue as it runs (if one raises, the others stay queued)."""
        groups: dict[tuple, list[str]] = {}
        for channel, r in self._pending.items():
            key = (tuple(r.x.shape), r.iterations, r.learning_rate, r.weight_decay, r.low)
            groups.setdefault(key, []).append(channel)
        for channels in groups.values():
            g = [self._pending.pop(c) for c in channels]
            r = g[0]
            joint_descent([q.net for q in g], [q.x for q in g], [q.y for q in g], r.iterations, r.learning_rate,
                          r.weight_decay, r.low)


__all__ = ["JointTuning", "joint_descent"]
