"""Paper III.A pre-processing: gray, gradient magnitude, normalisation; identical in training and tracking."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from caftrack.classifiers.autoencoder.features import gradient_magnitude, normalize, patch_features, to_gray
from caftrack.patches.warping import box_to_state, warp_patches
from caftrack.training.train import channel_features

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"


def test_gradient_of_linear_image_is_constant():
    ys, xs = torch.meshgrid(torch.arange(32.0), torch.arange(32.0), indexing="ij")
    mag = gradient_magnitude((2 * xs + 3 * ys)[None])
    assert torch.allclose(mag, torch.full_like(mag, math.sqrt(13.0)))


def test_gradient_matches_matlab_gradient_by_hand():
    img = torch.tensor([[0.0, 1.0, 4.0], [0.0, 1.0, 4.0], [0.0, 1.0, 4.0]])
    # MATLAB gradient along x: [1-0, (4-0)/2, 4-1] = [1, 2, 3]; along y: 0
    assert gradient_magnitude(img).tolist() == [[1.0, 2.0, 3.0]] * 3


def test_normalize_min_max_and_constant_rows():
    out = normalize(torch.tensor([[1.0, 2.0, 3.0], [5.0, 5.0, 5.0]]))
    assert out.tolist() == [[0.0, 0.5, 1.0], [0.0, 0.0, 0.0]]


def test_to_gray_uses_bt601_weights_on_bgr():
    frame = np.zeros((2, 2, 3), np.uint8)
    frame[..., 2] = 255  # pure red in BGR order
    assert to_gray(frame)[0, 0] == pytest.approx(0.299 * 255, abs=1)
    assert to_gray(frame[..., 0]).dtype == np.float32


def test_training_and_tracking_features_are_identical():
    images = np.load(FIXTURE)[:8]
    # tracking: paste each image into a frame and warp its patch back on the pixel grid
    tracked_gray, tracked_grad = [], []
    for img in images:
        frame = np.full((100, 120), 17, np.uint8)
        frame[30:62, 40:72] = img
        patch = warp_patches(torch.from_numpy(to_gray(frame)), box_to_state((40.0, 30.0, 32.0, 32.0))[None])
        g, d = patch_features(patch)
        tracked_gray.append(g[0])
        tracked_grad.append(d[0])
    assert torch.allclose(torch.stack(tracked_gray), channel_features(images, "gray"), atol=1e-5)
    assert torch.allclose(torch.stack(tracked_grad), channel_features(images, "gradient"), atol=1e-5)
