"""CSR-DCF, the correlation filter with channel and spatial reliability (``dcf.solver = "csr"``):
the ADMM solution against its closed form and its constraint, the reliability maps and weights
against hand-computed values, and the solver inside caf-plus on the bundled clip."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.bench.datasets import load_folder_sequence
from caftrack.classifiers.correlation_filter import CorrelationFilter, ReliableCorrelationFilter, gaussian_label
from caftrack.classifiers.reliable_filter import (
    SpatialReliability,
    box_mask,
    channel_reliability,
    csr_filter,
    reliability_mask,
)
from caftrack.classifiers.search_window import SearchWindow
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import ConfigError
from caftrack.registry import make_tracker

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
SHAPE = (12, 16)


def _sample(seed: int = 0, channels: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=SHAPE + (channels,))
    xf = np.fft.rfft2(x, axes=(0, 1))
    yf = np.fft.rfft2(gaussian_label(SHAPE, 1.0))
    return xf, yf


def _objective(xf: np.ndarray, yf: np.ndarray, hf: np.ndarray, lam: float) -> float:
    """Each channel's ||X conj(H) - G||^2 + lam ||H||^2 (Fourier domain), summed."""
    fit = np.abs(xf * np.conj(hf) - yf[..., None]) ** 2
    return float(fit.sum() + lam * (np.abs(hf) ** 2).sum())


def test_without_a_constraint_and_iterations_the_filter_is_the_closed_form():
    """All cells reliable, 0 iterations: H = X conj(G) / (X conj(X) + lambda), lambda = mu / 100."""
    xf, yf = _sample()
    hf = csr_filter(xf, yf, np.ones(SHAPE), iterations=0)
    closed = xf * np.conj(yf)[..., None] / ((xf * np.conj(xf)).real + 5.0 / 100)
    np.testing.assert_allclose(hf, closed, rtol=1e-9, atol=1e-12)


def _masked_least_squares(xf: np.ndarray, yf: np.ndarray, mask: np.ndarray, lam: float) -> np.ndarray:
    """The minimiser of :func:`_objective` over filters zero outside ``mask``, channel by channel: a
    real least-squares problem in the mask's cell values (each cell's unit impulse one column)."""
    cells = np.argwhere(mask > 0)
    out = np.zeros_like(xf)
    for c in range(xf.shape[-1]):
        fit, reg = [], []
        for i, j in cells:
            e = np.zeros(mask.shape)
            e[i, j] = 1.0
            spectrum = np.fft.rfft2(e)
            fit.append((xf[..., c] * np.conj(spectrum)).ravel())
            reg.append(np.sqrt(lam) * spectrum.ravel())
        a = np.vstack([np.array(fit).T, np.array(reg).T])
        b = np.concatenate([yf.ravel(), np.zeros(yf.size)])
        values = np.linalg.lstsq(np.vstack([a.real, a.imag]), np.concatenate([b.real, b.imag]), rcond=None)[0]
        h = np.zeros(mask.shape)
        h[mask > 0] = values
        out[..., c] = np.fft.rfft2(h)
    return out


def test_the_filter_is_zero_outside_its_mask_and_admm_reaches_the_constrained_optimum():
    """The constrained problem solved directly (least squares over the mask's cells) against ADMM:
    every iterate is zero outside the mask; the fit improves with each iteration count and ends
    within 2% of the optimum (the ADMM weighs the full spectrum, the direct solve the half one
    rfft keeps), the default 4 iterations within 15%."""
    xf, yf = _sample(1)
    mask = box_mask(SHAPE, 4, (31.5, 23.5), (24.0, 16.0))
    assert 0 < mask.sum() < mask.size
    best = _objective(xf, yf, _masked_least_squares(xf, yf, mask, 0.05), 0.05)
    ratios = []
    for k in (0, 1, 2, 4, 8, 100):
        hf = csr_filter(xf, yf, mask, iterations=k)
        h = np.fft.irfft2(hf, s=SHAPE, axes=(0, 1))
        assert np.abs(h[mask == 0]).max() < 1e-12 and np.abs(h[mask == 1]).max() > 1e-3
        ratios.append(_objective(xf, yf, hf, 0.05) / best)
    assert all(a > b for a, b in zip(ratios, ratios[1:])), ratios
    assert ratios[0] > 1.3 and ratios[3] < 1.15 and ratios[-1] < 1.02, ratios


def test_box_mask_takes_the_cells_whose_centres_are_in_the_box():
    """Cells of 4 px: centres at 1.5, 5.5, 9.5, ...; a 10 x 6 box about (9.5, 5.5) holds the centres
    x in [4.5, 14.5] (5.5, 9.5, 13.5) and y in [2.5, 8.5] (5.5)."""
    mask = box_mask((4, 5), 4, (9.5, 5.5), (10.0, 6.0))
    want = np.zeros((4, 5))
    want[1, 1:4] = 1
    np.testing.assert_array_equal(mask, want)


def test_reliability_mask_keeps_the_box_cells_of_target_colour_and_falls_back_to_the_box():
    box = box_mask((6, 6), 2, (5.5, 5.5), (8.0, 8.0))  # cells 1..4 each way: 16 cells
    assert box.sum() == 16
    prob = np.zeros((12, 12))
    prob[:, :6] = 0.9  # the left half of the window looks like the target
    prob[:, 6:] = 0.2
    mask = reliability_mask(box, prob, 2)
    want = box.copy()
    want[:, 3:] = 0  # cells 1-2 of each row stay (0.9 >= 0.45), cells 3-4 go (0.2 < 0.45)
    np.testing.assert_array_equal(mask, want)
    np.testing.assert_array_equal(reliability_mask(box, prob, 2, min_share=0.6), box)  # 8 of 16 < 60%
    np.testing.assert_array_equal(reliability_mask(box, None, 2), box)
    np.testing.assert_array_equal(reliability_mask(box, np.zeros((12, 12)), 2), box)


def test_channel_reliability_weighs_each_channel_by_its_own_response_peak():
    xf, yf = _sample(2)
    xf[..., 2] = 0  # a channel with nothing in it
    hf = csr_filter(xf, yf, np.ones(SHAPE), iterations=0)
    w = channel_reliability(xf, hf, SHAPE)
    peaks = [np.fft.irfft2(xf[..., c] * np.conj(hf[..., c]), s=SHAPE).max() for c in range(3)]
    np.testing.assert_allclose(w, np.array(peaks) / sum(peaks), rtol=1e-12)
    assert w[2] == 0 and w.sum() == pytest.approx(1.0)
    np.testing.assert_array_equal(channel_reliability(xf * 0, hf, SHAPE), np.full(3, 1 / 3))


def _clip_window(shift=(0.0, 0.0)):
    img = cv2.imread(str(CLIP / "img" / "0001.jpg"))
    return cv2.getRectSubPix(img, (96, 96), (86.0 + shift[0], 136.0 + shift[1]))


@pytest.mark.parametrize("masked", [False, True])
def test_the_reliable_filter_finds_the_car_where_it_moved(masked):
    """Learned on a window about the clip's car, both filters put the response's peak of the same
    window at zero displacement and of a window moved by (8, 4) px at (-2, -1) cells."""
    f = ReliableCorrelationFilter((96, 96), (29 / 4, 23 / 4), 4, 1 / 16, 1e-3)
    if masked:
        f.mask = box_mask(f.shape, 4, (47.5, 47.5), (29.0, 23.0))
    f.learn(_clip_window())
    centre = (f.shape[0] // 2, f.shape[1] // 2)
    assert np.unravel_index(np.argmax(f.response(_clip_window())), f.shape) == centre
    moved = np.unravel_index(np.argmax(f.response(_clip_window((-8.0, -4.0)))), f.shape)
    assert moved == (centre[0] + 1, centre[1] + 2)  # the car 8 px right, 4 px down in the window
    dsst = CorrelationFilter((96, 96), (29 / 4, 23 / 4), 4, 1 / 16, 1e-3)
    dsst.learn(_clip_window())
    assert np.unravel_index(np.argmax(dsst.response(_clip_window((-8.0, -4.0)))), f.shape) == moved
    assert f.w is not None and f.w.sum() == pytest.approx(1.0) and (f.w >= 0).all()


def test_the_segmentation_map_is_centred_on_the_target_whatever_its_shift():
    """SpatialReliability("segment"): a red car-sized block on gray; the map of a window whose block
    sits (8, 4) px right and down of its centre, given that shift, is the map of the centred window:
    the block's cells inside the box, centred; "box" gives the box, "all" no map."""
    def window(dx=0, dy=0):
        img = np.full((64, 64, 3), 120, np.uint8)
        img[24 + dy:40 + dy, 20 + dx:44 + dx] = (0, 0, 230)  # 24 x 16 px, centred at (31.5, 31.5) + shift
        return img

    win = SearchWindow((31.5, 31.5), (64.0, 64.0), (64, 64))
    box = (16.0, 22.0, 32.0, 20.0)  # the target's box: the block and a margin of gray around it
    rel = SpatialReliability("segment", True, 0.04)
    rel.start(window(), win, box)
    centred = rel.mask(window(), win, box, (0.0, 0.0), (16, 16), 4)
    moved = rel.mask(window(8, 4), win, box, (8.0, 4.0), (16, 16), 4)
    boxed = box_mask((16, 16), 4, (31.5, 31.5), (32.0, 20.0))
    np.testing.assert_array_equal(moved, centred)
    assert 0 < centred.sum() < boxed.sum() and (centred <= boxed).all()
    rows, cols = np.nonzero(centred)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (6, 9, 5, 10)  # the block's cells
    np.testing.assert_array_equal(SpatialReliability("box", True, 0.04).mask(window(), win, box, (0, 0), (16, 16), 4),
                                  boxed)
    assert SpatialReliability("all", True, 0.04).mask(window(), win, box, (0, 0), (16, 16), 4) is None


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return [seq.read_frame(i) for i in range(30)], np.asarray(seq.ground_truth[:30])


def _boxes(name, frames, box):
    return np.array([r.box for r, _ in make_tracker(name, seed=0, threads=1).track(frames, box)])


def test_caf_plus_with_the_reliable_filter_tracks_the_clip_and_is_deterministic(clip):
    frames, gt = clip
    name = "caf-plus[dcf.solver=csr]"
    a, b = _boxes(name, frames, gt[0]), _boxes(name, frames, gt[0])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _boxes("caf-plus", frames, gt[0]))  # the setting reaches the filter
    assert not np.array_equal(a, _boxes("caf-plus[dcf.csr_mask=box,dcf.solver=csr]", frames, gt[0]))
    assert iou_many(a, gt).mean() > 0.6
    with pytest.raises(ConfigError, match="dcf.csr_mask must be one of"):
        make_tracker("caf-plus[dcf.solver=csr,dcf.csr_mask=ellipse]")
    with pytest.raises(ConfigError, match="dcf.lam is the DSST solver's"):
        make_tracker("caf-plus[dcf.solver=csr,dcf.lam=0.01]")
