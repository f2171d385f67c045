"""caf-plus parts on synthetic truth: the DSST scale filter, the colour model, the motion model,
the search window."""

import math

import cv2
import numpy as np
import pytest
import torch

from caftrack.classifiers.color_model import ColorModel, bin_indices
from caftrack.classifiers.scale_filter import ScaleFilter
from caftrack.classifiers.search_window import cut_patch, window_around
from caftrack.patches.warping import box_to_state, state_to_box, states_to_boxes
from caftrack.tracking.motion import bound_aspect, seed_states, target_size, transition_std, velocity


def _textured(scale: float, seed: int = 0):
    """A 48x36 textured target scaled by ``scale`` around (100, 80) on a flat background."""
    rng = np.random.default_rng(seed)
    tex = cv2.resize(rng.integers(0, 256, (9, 12, 3), dtype=np.uint8), (48, 36), interpolation=cv2.INTER_CUBIC)
    w, h = int(round(48 * scale)), int(round(36 * scale))
    t = cv2.resize(tex, (w, h), interpolation=cv2.INTER_LINEAR)
    img = np.full((160, 200, 3), 90, np.uint8)
    x0, y0 = int(round(100 - w / 2)), int(round(80 - h / 2))
    img[y0:y0 + h, x0:x0 + w] = t
    return img, (x0 + (w - 1) / 2, y0 + (h - 1) / 2)


@pytest.mark.parametrize("change", [1.0, 1.09, 1 / 1.09])
def test_scale_filter_finds_the_scale_change(change):
    img, c = _textured(1.0)
    sf = ScaleFilter((48, 36), num_scales=17, step=1.03)
    sf.learn(img, c, (48, 36))
    img2, c2 = _textured(change)
    est = sf.estimate(img2, c2, (48, 36))
    # within one step (1.03) of the true change
    assert abs(math.log(est) - math.log(change)) <= math.log(1.03) + 1e-9, (est, change)


def test_scale_factors_are_symmetric_powers_of_the_step():
    sf = ScaleFilter((40, 40), num_scales=5, step=1.02)
    assert sorted(sf.factors.tolist()) == pytest.approx([1.02 ** k for k in (-2, -1, 0, 1, 2)])
    assert sf.model[0] * sf.model[1] <= 512 + 16 * 4  # model area at most 512 px (rounded to cells)


def _red_on_blue():
    img = np.zeros((60, 80, 3), np.uint8)
    img[..., 0] = 200  # blue background (BGR)
    img[20:40, 30:50] = (0, 0, 220)  # red target 20x20 at x 30..49, y 20..39
    return img


def test_colour_model_probability_and_box_means_hand_computed():
    img = _red_on_blue()
    win = window_around((39.5, 29.5), (80, 60), (80, 60))  # identity: template = image
    cm = ColorModel(color=True, inner=0.0)
    cm.learn(img, win, (30, 20, 20, 20))
    p = cm.probability(img)
    assert p[30, 40] == pytest.approx(1.0) and p[5, 5] == pytest.approx(0.0)
    boxes = np.array([[30, 20, 20, 20], [0, 0, 20, 20], [20, 20, 20, 20]], float)
    # on target 1, on background 0, half over the target (x 20..39: 10 of 20 columns red) 0.5
    assert cm.read(p, win, boxes).tolist() == pytest.approx([1.0, 0.0, 0.5])


def test_colour_bins_and_blending():
    assert bin_indices(np.array([[[0, 0, 0], [255, 255, 255]]], np.uint8)).tolist() == [[0, 32 ** 3 - 1]]
    assert bin_indices(np.array([[[64, 1, 2]]], np.uint8), color=False).tolist() == [[8]]
    img = _red_on_blue()
    win = window_around((39.5, 29.5), (80, 60), (80, 60))
    cm = ColorModel(color=True, inner=0.0)
    cm.learn(img, win, (30, 20, 20, 20))
    fg0 = cm.fg.copy()
    other = img.copy()
    other[20:40, 30:50] = (0, 220, 0)  # the target turns green
    cm.learn(other, win, (30, 20, 20, 20), rate=0.04)
    green = bin_indices(np.array([[[0, 220, 0]]], np.uint8))[0, 0]
    red = bin_indices(np.array([[[0, 0, 220]]], np.uint8))[0, 0]
    assert cm.fg[red] == pytest.approx(0.96 * fg0[red]) and cm.fg[green] == pytest.approx(0.04)


def test_transition_std_is_relative_to_the_target():
    state = box_to_state((10, 20, 64, 16))  # sqrt(w h) = 32 px, scale 2, aspect 0.25
    assert target_size(state) == pytest.approx(32.0)
    std = transition_std(state, 0.1, 0.01, 0.02)
    assert std.tolist() == pytest.approx([3.2, 3.2, 0.02, 0.0, 0.005, 0.0])


def test_velocity_and_seeds():
    prev = box_to_state((10, 20, 32, 32))
    cur = prev.clone()
    cur[:2] += torch.tensor([4.0, -2.0], dtype=torch.float64)
    assert velocity(prev, cur, 0.5).tolist() == [2.0, -1.0, 0, 0, 0, 0]
    g = torch.Generator().manual_seed(0)
    seeds = seed_states(prev, (100.0, 50.0), 4000, 0.05, 0.0, g)
    assert seeds[:, 0].mean().item() == pytest.approx(100.0, abs=0.1)
    assert seeds[:, 1].std().item() == pytest.approx(0.05 * 32, rel=0.05)
    assert (seeds[:, 2:] == prev[2:]).all()  # shape kept with scale_std = 0


def test_bound_aspect_clamps_to_the_first_frame():
    states = torch.tensor([[0, 0, 1, 0, a, 0] for a in (0.5, 1.0, 2.0)], dtype=torch.float64)
    bound_aspect(states, 1.0, 1.25)
    assert states[:, 4].tolist() == pytest.approx([0.8, 1.0, 1.25])


def test_states_to_boxes_matches_state_to_box():
    states = torch.stack([box_to_state(b) for b in [(1, 2, 30, 20), (50.5, 7.25, 12, 40)]])
    assert np.allclose(states_to_boxes(states).numpy(), [list(state_to_box(s)) for s in states])


def test_search_window_maps_and_cuts_consistently():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (120, 160), dtype=np.uint8)
    # 64x48 image pixels (columns 48..111, rows 36..83) at half resolution
    win = window_around((79.5, 59.5), (64, 48), (32, 24))
    pts = np.array([[79.5, 59.5], [48.0, 36.0]])
    uv = win.to_template(pts)
    assert np.allclose(uv, [[15.5, 11.5], [-0.25, -0.25]])
    assert np.allclose(win.to_image(uv), pts)
    cut = win.cut(img)
    # template pixel (0, 0) sits at image (48.5, 36.5) and averages the 2x2 pixels around it
    assert abs(float(cut[0, 0]) - img[36:38, 48:50].mean()) <= 0.5
    assert abs(float(cut[5, 7]) - img[46:48, 62:64].mean()) <= 0.5
    outside = cut_patch(img, (-100.0, -100.0), (10, 10), (10, 10))
    assert (outside == img[0, 0]).all()  # the border repeats outside the frame
