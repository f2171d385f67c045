"""``autoencoder.tune_solver = "gram"``: the fine-tuning's first trained layer steps through the
samples' Gram matrix (:mod:`caftrack.classifiers.autoencoder.gram_descent`). In exact arithmetic it
is the same gradient descent as autograd's loop; these tests hold it to that in float64 (to 1e-10)
and float32, with and without the first layer frozen, and check the identity it rests on by hand."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from caftrack import CAFConfig
from caftrack.classifiers.autoencoder.gram_descent import gram_descent
from caftrack.foundation.errors import ConfigError
from encoder_samples import gray_network as _network
from encoder_samples import patches, samples


def _data(n_pos: int = 12, n_neg: int = 60) -> tuple[torch.Tensor, torch.Tensor]:
    return samples(n_pos, n_neg)


def _max_difference(a: nn.Module, b: nn.Module) -> float:
    return max(float((p - q).abs().max()) for p, q in zip(a.state_dict().values(), b.state_dict().values()))


@pytest.mark.parametrize("frozen", [0, 1])
def test_the_gram_solver_is_autograds_descent_in_float64(frozen):
    """Ten iterations at the online rate and penalty (lr 1, weight decay 2e-3), float64 weights
    and samples: every weight and bias of the two solvers agree to 1e-10, and so does the loss."""
    x, y = _data()
    net = _network().double()
    gram = copy.deepcopy(net)
    loss_a = net.fine_tune(x.double(), y.double(), 10, 1.0, 2e-3, frozen=frozen, solver="autograd")
    loss_g = gram.fine_tune(x.double(), y.double(), 10, 1.0, 2e-3, frozen=frozen, solver="gram")
    start = _network().double()
    assert _max_difference(net, start) > 1e-3  # the descent moved the weights
    assert _max_difference(net, gram) < 1e-10
    assert abs(loss_a - loss_g) < 1e-12


def test_in_float32_the_two_solvers_differ_by_rounding_only():
    """float32, the online fine-tuning's five iterations on 72 CIFAR patches: the weights agree to
    1e-5, the confidences on 200 other patches to 1e-5 (the networks' outputs are in (0, 1))."""
    x, y = _data()
    probe = patches(300, 200)
    net = _network()
    gram = copy.deepcopy(net)
    net.fine_tune(x, y, 5, 1.0, 2e-3, solver="autograd")
    gram.fine_tune(x, y, 5, 1.0, 2e-3, solver="gram")
    assert _max_difference(net, gram) < 1e-5
    assert float((net.confidence(probe) - gram.confidence(probe)).abs().max()) < 1e-5
    assert float((net.confidence(probe) - _network().confidence(probe)).abs().max()) > 1e-2  # it learned


def test_in_bfloat16_the_gram_solver_rounds_its_two_large_products_only():
    """``precision="bfloat16"``: the first output and the last update are bfloat16 products, so the
    weights leave float32's by more than float32's rounding (1e-5) and less than 0.01 (the weights are
    of order 0.1; bfloat16 keeps 8 bits); the loss agrees with float32's to 0.5%."""
    x, y = _data()
    net = _network()
    low = copy.deepcopy(net)
    loss = net.fine_tune(x, y, 5, 1.0, 2e-3, solver="gram")
    loss_low = low.fine_tune(x, y, 5, 1.0, 2e-3, precision="bfloat16", solver="gram")
    gap = _max_difference(net, low)
    assert 1e-5 < gap < 0.01, gap
    assert abs(loss_low - loss) < 0.005 * loss


def test_one_gram_step_by_hand():
    """A 3-input layer and one sigmoid output, two samples, one step at lr 0.5, penalty 0.1: the
    layer's new weights are (1 - lr c) W - lr D^T X with D = dLoss/dZ written out, its bias
    b - lr sum(D), and X W^T after the step is (1 - lr c) X W^T - lr (X X^T) D (the recursion)."""
    torch.manual_seed(0)
    first = nn.Linear(3, 1).double()
    with torch.no_grad():
        first.weight.copy_(torch.tensor([[0.2, -0.1, 0.4]], dtype=torch.float64))
        first.bias.fill_(0.05)
    x = torch.tensor([[1.0, 2.0, 0.5], [0.0, -1.0, 3.0]], dtype=torch.float64)
    y = torch.tensor([1.0, 0.0], dtype=torch.float64)
    lr, c = 0.5, 0.1
    w0, b0 = first.weight.detach().clone(), float(first.bias.detach())

    # loss = 0.5 * sum((sigmoid(z) - y)^2) / 2; dLoss/dz = (s - y) s (1 - s) / 2
    z = x @ w0[0] + b0
    s = 1.0 / (1.0 + np.exp(-z.numpy()))
    d = (s - y.numpy()) * s * (1 - s) / 2
    w_hand = (1 - lr * c) * w0.numpy()[0] - lr * d @ x.numpy()
    b_hand = b0 - lr * d.sum()

    def loss_of(h):
        return 0.5 * (h.squeeze(-1) - y).pow(2).sum() / 2

    gram_descent(first, nn.Sigmoid(), [], x, loss_of, 1, lr, c)
    np.testing.assert_allclose(first.weight.detach().numpy()[0], w_hand, rtol=0, atol=1e-14)
    assert abs(float(first.bias.detach()) - b_hand) < 1e-14
    recursion = (1 - lr * c) * (x.numpy() @ w0.numpy()[0]) - lr * (x.numpy() @ x.numpy().T) @ d
    np.testing.assert_allclose(x.numpy() @ w_hand, recursion, rtol=0, atol=1e-13)


def test_no_iterations_leave_the_network_as_it_was():
    x, y = _data()
    net = _network()
    before = copy.deepcopy(net.state_dict())
    net.fine_tune(x, y, 0, 1.0, 2e-3, solver="gram")
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())


def test_a_wrong_solver_is_refused():
    x, y = _data()
    with pytest.raises(ValueError, match="solver"):
        _network().fine_tune(x, y, 1, 1.0, 2e-3, solver="newton")
    with pytest.raises(ConfigError, match="tune_solver"):
        CAFConfig().replace(**{"autoencoder.tune_solver": "newton"})
    assert CAFConfig().autoencoder.tune_solver == "autograd"  # the paper's loop: caf's boxes keep their bits
