"""fHOG (Felzenszwalb et al. 2010, Sec. 6) against hand-computed values."""

import numpy as np
import pytest

from caftrack.networks.hog import NUM_CHANNELS, fhog, fhog_batch


def test_horizontal_ramp_hand_computed():
    # I(x, y) = 3 x: inside, the [-1, 0, 1] gradient is (6, 0): angle 0, magnitude 6, all in
    # signed bin 0 (and unsigned bin 0). An interior 4x4 cell holds h0 = 16 * 6 = 96; every cell
    # around it has the same energy E = h0^2, so each of its four blocks has norm
    # 1 / sqrt(4 E + 1e-4) ~ 1 / (2 h0): h / N = 0.5, truncated to 0.2.
    img = np.tile(np.arange(32, dtype=np.float32) * 3, (32, 1))
    f = fhog(img, 4)
    assert f.shape == (8, 8, NUM_CHANNELS)
    inner = f[2:-2, 2:-2]
    assert inner[..., 0] == pytest.approx(0.5 * 4 * 0.2, abs=1e-6)  # contrast-sensitive bin 0
    assert inner[..., 18] == pytest.approx(0.4, abs=1e-6)  # contrast-insensitive bin 0
    assert inner[..., 27:31] == pytest.approx(0.2357 * 0.2, abs=1e-6)  # texture: sum of truncated bins
    others = np.delete(inner, [0, 18, 27, 28, 29, 30], axis=-1)
    assert np.abs(others).max() == 0.0


def test_orientation_is_signed_and_soft_assigned():
    # gradient pointing left (angle pi) lands in signed bin 9, unsigned bin 0;
    # at 10 degrees it is split 1/2 : 1/2 between bins 0 and 1 (bin width 20 degrees)
    left = np.tile(np.arange(32, dtype=np.float32)[::-1] * 3, (32, 1))
    f = fhog(left, 4)[3, 3]
    assert f[9] > 0 and f[0] == 0 and f[18] > 0
    theta = np.deg2rad(10)
    yy, xx = np.mgrid[0:32, 0:32].astype(np.float32)
    tilted = (np.cos(theta) * xx + np.sin(theta) * yy) * 3
    g = fhog(tilted, 4)[3, 3]
    assert g[0] == pytest.approx(g[1], rel=1e-3) and g[0] > 0
    assert np.delete(g[:18], [0, 1]).max() == 0


def test_colour_uses_the_strongest_channel_and_batches_match():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (2, 16, 24, 3)).astype(np.float32)
    batch = fhog_batch(img, 4)
    assert batch.shape == (2, 4, 6, NUM_CHANNELS)
    for i in range(2):
        assert np.allclose(batch[i], fhog(img[i], 4))
    # each pixel takes the gradient of its strongest channel: a steep vertical ramp in red beats a
    # gentle horizontal one in blue, so the HOG is the red channel's alone (a channel mean or a
    # gray conversion would mix in the horizontal gradient)
    yy, xx = np.mgrid[0:16, 0:24].astype(np.float32)
    two = np.zeros((16, 24, 3), np.float32)
    two[..., 0] = 3 * xx
    two[..., 2] = 20 * yy
    assert np.allclose(fhog(two, 4), fhog(20 * yy, 4))
    assert not np.allclose(fhog(two.mean(axis=2), 4), fhog(20 * yy, 4))


def test_rejects_sizes_that_are_not_whole_cells():
    with pytest.raises(ValueError, match="multiples of the cell"):
        fhog(np.zeros((30, 32), np.float32), 4)
