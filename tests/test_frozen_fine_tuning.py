"""The encoder classifier's fine-tuning with its first layer fixed (``fine_tune(frozen=1)``: MDNet's
online rule), computed once instead of per iteration. The tracker's switch for it
(``autoencoder.online_frozen_layers``) was tried and removed; the network keeps the ability."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch

from caftrack import CAFConfig
from caftrack.bench.datasets import load_folder_sequence
from caftrack.foundation.errors import ConfigError
from encoder_samples import gray_network as _network
from encoder_samples import samples

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return [seq.read_frame(i) for i in range(5)], np.asarray(seq.ground_truth[:5])


def _data(n_pos: int = 10, n_neg: int = 50) -> tuple[torch.Tensor, torch.Tensor]:
    return samples(n_pos, n_neg)


def test_the_first_layer_keeps_its_weights_and_the_rest_learns():
    x, y = _data()
    net = _network()
    before = copy.deepcopy(net.state_dict())
    loss_start = copy.deepcopy(net).fine_tune(x, y, 1, 1.0, 2e-3, frozen=1)
    loss = net.fine_tune(x, y, 10, 1.0, 2e-3, frozen=1)
    after = net.state_dict()
    assert torch.equal(after["encoder.0.weight"], before["encoder.0.weight"])  # no step, no weight decay
    assert torch.equal(after["encoder.0.bias"], before["encoder.0.bias"])
    for name in ("encoder.2.weight", "encoder.2.bias", "head.weight", "head.bias"):
        assert not torch.equal(after[name], before[name]), name
    assert loss < 0.9 * loss_start


@pytest.mark.parametrize("frozen", [0, 1])
def test_one_step_is_plain_sgd_on_the_layers_that_learn_by_hand(frozen):
    """One iteration at lr 0.5, weight decay 0.01 against the update written out: for every
    weight W that learns W - lr (dL/dW + wd W), for every bias b - lr dL/db, with the gradient of
    the class-balanced loss 0.5 sum(w (y_hat - y)^2) / m taken by autograd on a float64 copy; with
    ``frozen = 1`` the first layer's output is a constant and its weights do not move."""
    x, y = _data(6, 24)
    net = _network()
    ref = copy.deepcopy(net).double()
    net.fine_tune(x, y, 1, 0.5, 0.01, frozen=frozen)
    h = x.double()
    with torch.set_grad_enabled(not frozen):
        h = torch.sigmoid(ref.encoder[0](h))
    w = torch.where(y > 0.5, 30 / (2 * 6), 30 / (2 * 24)).double()
    out = torch.sigmoid(ref.head(torch.sigmoid(ref.encoder[2](h)))).squeeze(-1)
    loss = 0.5 * (w * (out - y.double()) ** 2).sum() / 30
    learning = ["encoder.2.weight", "encoder.2.bias", "head.weight", "head.bias"]
    if not frozen:
        learning = ["encoder.0.weight", "encoder.0.bias", *learning]
    params = dict(ref.named_parameters())
    grads = dict(zip(learning, torch.autograd.grad(loss, [params[n] for n in learning])))
    got = net.state_dict()
    for name in learning:
        p = params[name].detach()
        decay = 0.01 if name.endswith("weight") else 0.0
        expected = p - 0.5 * (grads[name] + decay * p)
        assert torch.allclose(got[name].double(), expected, atol=1e-6, rtol=1e-5), name
        assert not torch.allclose(got[name].double(), p, atol=1e-7), name  # it moved
    if frozen:
        assert torch.equal(got["encoder.0.weight"], _network().encoder[0].weight)


def test_bounds_are_checked():
    x, y = _data()
    with pytest.raises(ValueError, match="frozen"):
        _network().fine_tune(x, y, 1, 1.0, 2e-3, frozen=2)  # the code layer always learns
    # the tracker's switch is gone (tried, off: docs/caf-plus.md "What did not work")
    with pytest.raises(ConfigError, match="unknown parameter autoencoder.online_frozen_layers"):
        CAFConfig().replace(autoencoder__online_frozen_layers=1)
