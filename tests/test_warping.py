"""Batched affine warping (IVT parameterisation) on synthetic images with known parameters."""

import math

import pytest
import torch

from caftrack.patches.warping import affine_matrices, box_to_state, state_to_box, warp_patches


def _linear_image(h=120, w=160):
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    return 2.0 * xs + 3.0 * ys + 5.0  # bilinear interpolation is exact on a linear image


def _expected(cx, cy, a, b, c, d):
    u = torch.arange(32, dtype=torch.float64) - 15.5
    v, u = torch.meshgrid(u, u, indexing="ij")
    x = cx + a * u + b * v
    y = cy + c * u + d * v
    return (2.0 * x + 3.0 * y + 5.0).float()


def test_identity_scale_translation():
    img = _linear_image()
    state = torch.tensor([[60.0, 50.0, 1.0, 0.0, 1.0, 0.0]])
    patch = warp_patches(img, state)[0]
    assert torch.allclose(patch, _expected(60, 50, 1, 0, 0, 1), atol=1e-3)


def test_scale_and_aspect():
    img = _linear_image()
    state = torch.tensor([[80.0, 60.0, 2.0, 0.0, 0.5, 0.0]])  # width 64 px, height 32 px
    patch = warp_patches(img, state)[0]
    assert torch.allclose(patch, _expected(80, 60, 2, 0, 0, 1), atol=1e-3)


def test_rotation_by_ninety_degrees():
    img = _linear_image()
    state = torch.tensor([[80.0, 60.0, 1.0, math.pi / 2, 1.0, 0.0]])
    m = affine_matrices(state.double())[0]
    assert torch.allclose(m, torch.tensor([[0.0, -1, 80], [1, 0, 60]], dtype=torch.float64), atol=1e-6)
    patch = warp_patches(img, state)[0]
    assert torch.allclose(patch, _expected(80, 60, 0, -1, 1, 0), atol=1e-3)


def test_all_particles_in_one_batch_match_one_by_one():
    g = torch.Generator().manual_seed(0)
    img = torch.rand((90, 120), generator=g) * 255
    states = torch.tensor([[60.0, 45.0, 1.0, 0.0, 1.0, 0.0]]).repeat(50, 1)
    states[:, :2] += torch.randn((50, 2), generator=g) * 5
    states[:, 2] += torch.rand(50, generator=g) * 0.5
    states[:, 3] += torch.randn(50, generator=g) * 0.1
    batch = warp_patches(img, states)
    single = torch.stack([warp_patches(img, s[None])[0] for s in states])
    assert batch.shape == (50, 32, 32)
    assert torch.allclose(batch, single, atol=1e-4)


def test_integer_grid_patch_equals_pixels():
    img = torch.rand((80, 100), generator=torch.Generator().manual_seed(3)) * 255
    state = box_to_state((10.0, 20.0, 32.0, 32.0))  # cx = 10 + 15.5: samples fall on pixel centres
    patch = warp_patches(img, state[None])[0]
    assert torch.allclose(patch, img[20:52, 10:42], atol=1e-3)


def test_box_state_round_trip():
    box = (12.5, 30.0, 64.0, 40.0)
    state = box_to_state(box)
    assert state.tolist() == pytest.approx([12.5 + 31.5, 30 + 19.5, 2.0, 0, 40 / 64, 0])
    assert state_to_box(state) == pytest.approx(box)


def test_sampling_grid_is_the_affine_map_of_every_patch_pixel():
    """The separable grid equals (u, v, 1) @ M^T pixel by pixel: by hand for one matrix, and
    against the matrix product for random ones."""
    from caftrack.patches.warping import _sampling_grid

    m = torch.tensor([[[2.0, 0.5, 10.0], [-1.0, 3.0, -4.0]]])
    grid = _sampling_grid(m, 4)  # coordinates -1.5, -0.5, 0.5, 1.5
    assert grid.shape == (1, 4, 4, 2)
    # row i = 0 (v = -1.5), column j = 3 (u = 1.5): x = 2*1.5 + 0.5*(-1.5) + 10, y = -1.5 - 4.5 - 4
    assert grid[0, 0, 3].tolist() == [12.25, -10.0]
    assert grid[0, 3, 0].tolist() == [2 * -1.5 + 0.5 * 1.5 + 10, 1.5 + 4.5 - 4]
    mats = torch.randn(50, 2, 3, generator=torch.Generator().manual_seed(0))
    c = torch.arange(32, dtype=torch.float32) - 15.5
    v, u = torch.meshgrid(c, c, indexing="ij")
    uv1 = torch.stack([u, v, torch.ones_like(u)], -1).reshape(-1, 3)
    want = torch.matmul(uv1, mats.transpose(1, 2)).reshape(50, 32, 32, 2)
    assert torch.allclose(_sampling_grid(mats, 32), want, atol=1e-5)


def test_axis_aligned_particles_take_the_general_grid_to_the_bit():
    """No rotation and no skew (every caf-plus particle, also -0.0): the shortcut grid is the
    general path's (affine_matrices + _sampling_grid) bit for bit, so are the patches; one rotated
    particle sends the whole batch down the general path."""
    from caftrack.patches.warping import _axis_aligned_grid, _sampling_grid

    g = torch.Generator().manual_seed(3)
    states = box_to_state((40.0, 30.0, 37.0, 23.0)).repeat(200, 1)
    states[:, :2] += torch.randn(200, 2, generator=g, dtype=torch.float64) * 5
    states[:, 2] *= 1 + 0.1 * torch.rand(200, generator=g, dtype=torch.float64)
    states[:, 4] *= 1 + 0.1 * torch.rand(200, generator=g, dtype=torch.float64)
    states[::7, 3] = -0.0
    h, w = 120, 160
    nx, ny = 2.0 / (w - 1), 2.0 / (h - 1)
    mats = affine_matrices(states) * torch.tensor([[nx], [ny]], dtype=torch.float64)
    mats[:, :, 2] -= 1.0
    general = _sampling_grid(mats.to(torch.float32), 32)
    assert torch.equal(_axis_aligned_grid(states, nx, ny, 32), general)
    img = torch.rand(h, w, generator=g) * 255
    want = torch.nn.functional.grid_sample(img.reshape(1, 1, h, w).expand(200, 1, h, w), general,
                                           mode="bilinear", padding_mode="border", align_corners=True)
    assert torch.equal(warp_patches(img, states), want.reshape(200, 32, 32))
    rotated = states.clone()
    rotated[5, 3] = 0.3  # the general path for all: the rotated patch is not an axis-aligned one
    patches = warp_patches(img, rotated)
    assert torch.equal(patches[:5], want.reshape(200, 32, 32)[:5])
    assert not torch.equal(patches[5], want.reshape(200, 32, 32)[5])
