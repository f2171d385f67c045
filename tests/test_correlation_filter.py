"""The correlation filter (MOSSE / DSST ridge regression on fHOG + intensity) on synthetic truth."""

import cv2
import numpy as np
import pytest

from caftrack.classifiers.correlation_filter import CorrelationFilter, gaussian_label, window_features
from caftrack.classifiers.search_window import window_around


def _scene(shift=(0, 0), seed=0):
    """A textured 40x30 target on a smooth background, moved by ``shift`` pixels."""
    rng = np.random.default_rng(seed)
    bg = cv2.resize(rng.integers(0, 256, (20, 25, 3), dtype=np.uint8), (200, 160), interpolation=cv2.INTER_CUBIC)
    bg = (bg * 0.2 + 90).astype(np.uint8)
    tex = cv2.resize(rng.integers(0, 256, (10, 14, 3), dtype=np.uint8), (40, 30), interpolation=cv2.INTER_NEAREST)
    img = bg.copy()
    x, y = 80 + shift[0], 65 + shift[1]
    img[y:y + 30, x:x + 40] = tex
    return img, (x + 19.5, y + 14.5)


def _filter():
    img, center = _scene()
    win = window_around(center, (100, 90), (100, 88))  # about 1 template pixel per image pixel
    f = CorrelationFilter(win.template, (40 / 4, 30 / 4), cell=4)
    f.learn(win.cut(img))
    return f, win


def test_gaussian_label_peaks_at_zero_displacement_and_wraps():
    y = gaussian_label((8, 10), 1.0)
    assert y[0, 0] == 1.0
    assert y[0, 1] == pytest.approx(np.exp(-0.5)) and y[0, -1] == pytest.approx(np.exp(-0.5))
    assert y[1, 1] == pytest.approx(np.exp(-1.0))


@pytest.mark.parametrize("shift", [(0, 0), (8, -4), (-12, 8), (5, 3)])
def test_response_on_a_shifted_pattern_peaks_at_the_shift(shift):
    f, win = _filter()
    img, true_center = _scene(shift)
    resp = f.response(win.cut(img))  # window still at the old centre
    peak, value = f.peak(resp, win)
    assert np.abs(peak - np.array(true_center)).max() <= 1.5, (peak, true_center)
    # one clear peak: its peak-to-sidelobe ratio (MOSSE's detection test; > 7 = tracked) over
    # the cells more than 2 away
    i, j = np.unravel_index(int(np.argmax(resp)), resp.shape)
    yy, xx = np.mgrid[0:resp.shape[0], 0:resp.shape[1]]
    far = resp[(np.abs(yy - i) > 2) | (np.abs(xx - j) > 2)]
    assert value == resp.max() and (value - far.mean()) / far.std() > 10


def test_read_gives_most_confidence_at_the_target():
    f, win = _filter()
    img, true_center = _scene((8, -4))
    resp = f.response(win.cut(img))
    f.peak_reference.value = float(resp.max())
    pts = np.array([true_center, (true_center[0] + 20, true_center[1]), (true_center[0], true_center[1] - 15),
                    (1000.0, 1000.0)])
    c = f.read(resp, win, pts)
    assert c[0] == pytest.approx(1.0, abs=0.1)
    assert c[1] < 0.5 * c[0] and c[2] < 0.5 * c[0]
    assert c[3] == 0.0  # outside the window
    assert ((c >= 0) & (c <= 1)).all()


def test_learning_rate_blends_the_model():
    f, win = _filter()
    a0 = f.a.copy()
    img, _ = _scene((0, 0), seed=5)
    f.learn(win.cut(img), rate=0.25)
    other = CorrelationFilter(win.template, (10, 7.5), cell=4)
    other.learn(win.cut(img))
    assert np.allclose(f.a, 0.75 * a0 + 0.25 * other.a)


def test_features_have_32_channels_per_cell():
    img, _ = _scene()
    feats = window_features(img[:64, :96], 4)
    assert feats.shape == (16, 24, 32)
    gray = cv2.cvtColor(img[:4, :4], cv2.COLOR_BGR2GRAY)
    assert feats[0, 0, 31] == pytest.approx(gray.mean() / 255 - 0.5, abs=1e-5)
