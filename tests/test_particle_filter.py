"""Eq. (9) and (11) of paper III.C, resampling and transition."""

import math

import pytest
import torch

from caftrack.tracking.particle_filter import ParticleFilter, likelihood, log_likelihood


def test_eq9_hand_computed():
    c = torch.tensor([0.5, 0.501, 0.4], dtype=torch.float64)
    p = likelihood(c, 0.001)
    # z = (c - min c)/sigma = [100, 101, 0]
    denom = math.exp(100) + math.exp(101) + 1.0
    assert p.tolist() == pytest.approx([math.exp(100) / denom, math.exp(101) / denom, 1.0 / denom], rel=1e-9)
    assert float(p.sum()) == pytest.approx(1.0)


def test_eq9_does_not_overflow():
    # exp((1 - 0) / 0.001) = exp(1000) overflows float64; the log-domain form does not.
    c = torch.tensor([0.0, 1.0, 0.999], dtype=torch.float64)
    logp = log_likelihood(c, 0.001)
    assert torch.isfinite(logp).all()
    p = torch.exp(logp)
    assert float(p[1]) == pytest.approx(1.0 / (1.0 + math.exp(-1.0)), rel=1e-6)
    assert float(p[0]) == 0.0


def test_eq11_weights_multiply_previous_weights():
    pf = ParticleFilter(torch.zeros(6), 3, [0] * 6, torch.Generator().manual_seed(0), resample=False)
    pf.log_w = torch.log(torch.tensor([0.5, 0.25, 0.25], dtype=torch.float64))
    # choose confidences whose Eq. (9) likelihood is [0.2, 0.4, 0.4]
    sigma = 1.0
    c = torch.log(torch.tensor([0.2, 0.4, 0.4], dtype=torch.float64)) * sigma
    pf.observe(c, sigma)
    # w ~ [0.1, 0.1, 0.1] -> uniform
    assert pf.weights.tolist() == pytest.approx([1 / 3, 1 / 3, 1 / 3])
    # Eq. (11) is not Eq. (9) alone: with these previous weights the likelihood's favourite loses
    pf.log_w = torch.log(torch.tensor([0.9, 0.05, 0.05], dtype=torch.float64))
    assert pf.observe(c, sigma) == 0


def test_estimate_is_max_weight_particle():
    pf = ParticleFilter(torch.zeros(6), 4, [0] * 6, torch.Generator().manual_seed(0), resample=False)
    assert pf.observe(torch.tensor([0.1, 0.7, 0.3, 0.69]), 0.001) == 1


def test_transition_noise_has_configured_std_and_zero_mean():
    std = [4.0, 2.0, 0.01, 0.0, 0.005, 0.0]
    pf = ParticleFilter(torch.tensor([50.0, 60.0, 1.0, 0.0, 1.0, 0.0]), 20000, std,
                        torch.Generator().manual_seed(1))
    s = pf.propagate()
    assert s[:, 0].mean().item() == pytest.approx(50.0, abs=0.1)
    assert s[:, 0].std().item() == pytest.approx(4.0, rel=0.03)
    assert s[:, 1].std().item() == pytest.approx(2.0, rel=0.03)
    assert s[:, 2].std().item() == pytest.approx(0.01, rel=0.03)
    assert torch.all(s[:, 3] == 0) and torch.all(s[:, 5] == 0)


def test_resampling_follows_weights_and_resets_them():
    pf = ParticleFilter(torch.zeros(6), 1000, [0] * 6, torch.Generator().manual_seed(2))
    pf.states[:, 0] = torch.arange(1000, dtype=torch.float64)
    w = torch.zeros(1000, dtype=torch.float64)
    w[7] = 0.75
    w[9] = 0.25
    pf.log_w = torch.log(w)
    pf.resample()
    xs = pf.states[:, 0]
    assert set(xs.tolist()) <= {7.0, 9.0}
    assert (xs == 7).float().mean().item() == pytest.approx(0.75, abs=0.05)
    assert pf.weights.tolist() == pytest.approx([1e-3] * 1000)


def test_same_seed_same_particles():
    a = ParticleFilter(torch.zeros(6), 100, [4, 4, .01, 0, .005, 0], torch.Generator().manual_seed(5)).propagate()
    b = ParticleFilter(torch.zeros(6), 100, [4, 4, .01, 0, .005, 0], torch.Generator().manual_seed(5)).propagate()
    c = ParticleFilter(torch.zeros(6), 100, [4, 4, .01, 0, .005, 0], torch.Generator().manual_seed(6)).propagate()
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
