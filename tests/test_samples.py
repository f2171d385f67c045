"""Positive and negative samples for the classifiers (DLT's rules, plus scale-jittered negatives)."""

import math

import pytest
import torch

from caftrack.classifiers.autoencoder.samples import SamplePool, first_frame_positive_states, negative_states


def test_first_frame_positives_are_the_target_and_its_one_pixel_shifts():
    state = torch.tensor([50.0, 40.0, 1.5, 0.0, 0.8, 0.0], dtype=torch.float64)
    pos = first_frame_positive_states(state, 10)
    assert pos.shape == (10, 6)
    shifts = {(round(float(p[0] - 50)), round(float(p[1] - 40))) for p in pos}
    assert shifts == {(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
    assert torch.equal(pos[-1], state) and torch.all(pos[:, 2:] == state[2:])


def test_negatives_lie_outside_a_quarter_of_the_box():
    state = torch.tensor([100.0, 80.0, 2.0, 0.0, 0.5, 0.0], dtype=torch.float64)  # 64 x 32 px
    neg = negative_states(state, 500, torch.Generator().manual_seed(0), spread=8.0, min_shift=0.25)
    dx = (neg[:, 0] - 100).abs()
    dy = (neg[:, 1] - 80).abs()
    assert neg.shape == (500, 6)
    assert bool(((dx >= 16) | (dy >= 8)).all())
    assert torch.all(neg[:, 2] == 2.0)  # no scale jitter by default (DLT)


def test_negative_scale_jitter_is_log_normal():
    state = torch.tensor([100.0, 80.0, 2.0, 0.0, 0.5, 0.0], dtype=torch.float64)
    neg = negative_states(state, 4000, torch.Generator().manual_seed(1), scale_std=0.3)
    logs = torch.log(neg[:, 2] / 2.0)
    assert float(logs.mean()) == pytest.approx(0.0, abs=0.02)
    assert float(logs.std()) == pytest.approx(0.3, rel=0.05)
    assert torch.all(neg[:, 4] == 0.5)


def test_negatives_are_deterministic_for_a_seed():
    state = torch.tensor([100.0, 80.0, 2.0, 0.0, 0.5, 0.0], dtype=torch.float64)
    a = negative_states(state, 50, torch.Generator().manual_seed(7), scale_std=0.3)
    b = negative_states(state, 50, torch.Generator().manual_seed(7), scale_std=0.3)
    assert torch.equal(a, b)


def test_pool_keeps_the_first_patch_and_the_most_recent_ones():
    pool = SamplePool(torch.full((32, 32), -1.0), capacity=10)
    for i in range(25):
        pool.add(torch.full((32, 32), float(i)))
    pos = pool.positives()
    assert pos.shape == (10, 32, 32)
    assert [float(p[0, 0]) for p in pos] == [-1.0] + [float(i) for i in range(16, 25)]
    assert math.isclose(float(pos[0].mean()), -1.0)
