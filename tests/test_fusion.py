"""Eq. (1)-(5) and (8) against hand-computed values (paper III.B)."""


import pytest
import torch

from caftrack.presets import settings as preset_settings
from caftrack.tracking.config import CAFConfig
from caftrack.tracking.fusion import adaptive_weights, fuse, fusion_weights, gated, state_mean_variance, top_count


def _states(xs):
    s = torch.zeros((len(xs), 6), dtype=torch.float64)
    s[:, 0] = torch.tensor(xs, dtype=torch.float64)
    return s


def test_top_count_is_ten_percent_and_at_least_two():
    assert top_count(1000, 0.1) == 100
    assert top_count(20, 0.1) == 2
    assert top_count(5, 0.1) == 2


def test_eq1_eq2_mean_and_variance_of_top_particles():
    # 20 particles, top 10% = 2: the particles at x = 0 and x = 2 have the highest confidence.
    xs = [0.0, 2.0] + [100.0] * 18
    conf = torch.tensor([0.9, 0.8] + [0.1] * 18)
    mean, var = state_mean_variance(_states(xs), conf, 0.1)
    assert mean.tolist() == [1.0, 0, 0, 0, 0, 0]
    # Eq. (2): ((0-1)^2 + (2-1)^2) / (n - 1) = 2 / 1
    assert float(var) == pytest.approx(2.0)


def test_eq4_eq5_weights_hand_computed():
    # classifier 1 picks x = 0, 2 (u1 = 1, var 2); classifier 2 picks x = 10, 14 (u2 = 12, var 8).
    xs = [0.0, 2.0, 10.0, 14.0] + [50.0] * 16
    c1 = torch.tensor([0.9, 0.9, 0.1, 0.1] + [0.0] * 16)
    c2 = torch.tensor([0.1, 0.1, 0.9, 0.9] + [0.0] * 16)
    a = adaptive_weights(_states(xs), torch.stack([c1, c2]), 0.1)
    # u = 6.5, |u1 - u| = |u2 - u| = 5.5; a_hat = 1/(5.5*2), 1/(5.5*8) -> a = 0.8, 0.2
    assert a.tolist() == pytest.approx([0.8, 0.2])
    assert float(a.sum()) == pytest.approx(1.0)


def test_distance_factor_cancels_for_two_classifiers():
    # Trap 1: with M = 2 the weights depend only on the variances, whatever the distance.
    base = [0.0, 2.0, 10.0, 14.0] + [50.0] * 16
    far = [0.0, 2.0, 1000.0, 1004.0] + [5000.0] * 16
    c1 = torch.tensor([0.9, 0.9, 0.1, 0.1] + [0.0] * 16)
    c2 = torch.tensor([0.1, 0.1, 0.9, 0.9] + [0.0] * 16)
    conf = torch.stack([c1, c2])
    a_near = adaptive_weights(_states(base), conf, 0.1)
    a_far = adaptive_weights(_states(far), conf, 0.1)
    assert a_near.tolist() == pytest.approx(a_far.tolist())


def test_identical_means_and_particles_give_finite_equal_weights():
    # Trap 2: both factors of Eq. (4) are 0 -> floored at eps, equal weights, no NaN/inf.
    states = _states([5.0] * 20)
    conf = torch.rand((2, 20), generator=torch.Generator().manual_seed(0))
    a = adaptive_weights(states, conf, 0.1)
    assert torch.isfinite(a).all()
    assert a.tolist() == pytest.approx([0.5, 0.5])


def test_one_degenerate_classifier_gets_nearly_all_weight():
    # classifier 1's top particles coincide (variance 0), classifier 2's are spread out.
    xs = [3.0, 3.0, 10.0, 14.0] + [50.0] * 16
    c1 = torch.tensor([0.9, 0.9, 0.1, 0.1] + [0.0] * 16)
    c2 = torch.tensor([0.1, 0.1, 0.9, 0.9] + [0.0] * 16)
    a = adaptive_weights(_states(xs), torch.stack([c1, c2]), 0.1, eps=1e-6)
    assert torch.isfinite(a).all() and (a >= 0).all()
    assert float(a.sum()) == pytest.approx(1.0)
    assert float(a[0]) > 0.999


def test_eq8_fused_confidence():
    conf = torch.tensor([[0.2, 0.9], [0.6, 0.1]])
    fused = fuse(conf, torch.tensor([0.8, 0.2], dtype=torch.float64))
    assert fused.tolist() == pytest.approx([0.8 * 0.2 + 0.2 * 0.6, 0.8 * 0.9 + 0.2 * 0.1])


def test_fixed_rules():
    states, conf = _states([0.0, 1.0, 2.0]), torch.rand((2, 3))
    def rule(mode, m=2):
        settings = {} if mode == "adaptive" else preset_settings(f"caf-{mode}")
        return fusion_weights(CAFConfig().replace(**settings).fusion, states, conf[:m]).tolist()
    assert rule("average") == [0.5, 0.5]
    assert rule("gray") == [1.0, 0.0]
    assert rule("gradient") == [0.0, 1.0]
    three = fusion_weights(CAFConfig().fusion.replace(rule="average"), states, torch.rand((3, 3)))
    assert three.tolist() == pytest.approx([1 / 3] * 3)
    # fixed weights are normalised to sum 1
    fixed = CAFConfig().fusion.replace(rule="fixed", weights=(2.0, 6.0))
    assert fusion_weights(fixed, states, conf).tolist() == [0.25, 0.75]


def test_eq4_distance_factor_with_three_classifiers():
    # M = 3 (Eq. 3 generalised to the mean of M means): the distance factor no longer cancels.
    # top-2 particles: c1 -> x = 0, 2 (u1 = 1, var 2); c2 -> x = 4, 6 (u2 = 5, var 2);
    # c3 -> x = 20, 22 (u3 = 21, var 2).  u = 9; |u_j - u| = 8, 4, 12.
    xs = [0.0, 2.0, 4.0, 6.0, 20.0, 22.0] + [50.0] * 14
    def conf(i, j):
        c = torch.zeros(20)
        c[i] = c[j] = 0.9
        return c
    a = adaptive_weights(_states(xs), torch.stack([conf(0, 1), conf(2, 3), conf(4, 5)]), 0.1)
    a_hat = torch.tensor([1 / (8 * 2), 1 / (4 * 2), 1 / (12 * 2)], dtype=torch.float64)
    assert a.tolist() == pytest.approx((a_hat / a_hat.sum()).tolist())
    assert a.tolist() == pytest.approx([3 / 11, 6 / 11, 2 / 11])


def test_eq8_with_a_gate_multiplies_by_that_classifiers_confidence():
    conf = torch.tensor([[0.2, 0.9, 0.5], [0.6, 0.1, 0.5], [1.0, 0.0, 0.5]])
    w = torch.tensor([0.5, 0.25, 0.25], dtype=torch.float64)
    plain = [0.5 * 0.2 + 0.25 * 0.6 + 0.25 * 1.0, 0.5 * 0.9 + 0.25 * 0.1, 0.5]
    assert fuse(conf, w).tolist() == pytest.approx(plain)
    # gate = classifier 2: a particle it rejects (c = 0) cannot win, whatever the others say
    assert gated(fuse(conf, w), conf, 2).tolist() == pytest.approx([plain[0] * 1.0, 0.0, plain[2] * 0.5])
    assert gated(fuse(conf, w), conf, None).tolist() == pytest.approx(plain)


def test_gate_and_signal_must_be_one_of_the_classifiers():
    from caftrack.foundation.errors import ConfigError

    with pytest.raises(ConfigError, match="fusion.gate 'siamese' is not one of the classifiers"):
        CAFConfig().replace(**{"fusion.gate": "siamese"})
    assert CAFConfig().replace(classifiers=("gray", "siamese"), fusion__gate="siamese").fusion.gate == "siamese"
    with pytest.raises(ConfigError, match="fusion.signal 'dcf' is not one of the classifiers"):
        CAFConfig().replace(**{"fusion.signal": "dcf"})
