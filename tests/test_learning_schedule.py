"""Two speed options of the update step: ``autoencoder.tune_interval`` (at most one online
fine-tuning per k frames) and ``window.learn_from_look`` (the correlation filter and the colour
model learn from the window they looked in: ECO's shifted sample, no second window)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from caftrack import CAFConfig, CAFTracker
from caftrack.bench.datasets import load_folder_sequence
from caftrack.classifiers import search_window
from caftrack.classifiers.correlation_filter import CorrelationFilter
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import ConfigError

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return [seq.read_frame(i) for i in range(8)], np.asarray(seq.ground_truth[:8])


@pytest.mark.parametrize("interval, expected", [(1, [True] * 7), (3, [False, False, True, False, False, True, False])])
def test_fine_tunings_are_spaced_by_the_interval(clip, interval, expected):
    """With tau = 1 every frame is below tau; interval k lets a fine-tuning through only k frames
    after the last one (the first frame's counts: frames 4 and 7 for k = 3)."""
    frames, gt = clip
    cfg = CAFConfig(threads=1, seed=0).replace(particles__num_particles=100, update__threshold=1.0,
                                               autoencoder__tune_interval=interval)
    tracker = CAFTracker(cfg)
    tracker.init(frames[0], gt[0])
    assert [tracker.update(f).info["updated"] for f in frames[1:]] == expected


def test_tune_interval_is_checked():
    with pytest.raises(ConfigError, match="tune_interval"):
        CAFConfig().replace(autoencoder__tune_interval=0)


@pytest.mark.parametrize("shift", [(0, 0), (2, -3), (-5, 1)])
def test_the_shifted_look_is_the_sample_centred_on_the_target(shift):
    """Features whose content sits ``shift`` cells (dy, dx) from the centre (circularly), moved back
    by the phase ramp, train the same filter as the centred features, to rounding."""
    rng = np.random.default_rng(1)
    x = rng.random((12, 16, 32))
    dy, dx = shift
    looked = CorrelationFilter((64, 48), (4.0, 3.0), 4)
    looked._last_zf = np.fft.rfft2(np.roll(x, (dy, dx), axis=(0, 1)), axes=(0, 1))
    looked.learn_last_look((dx * 4.0, dy * 4.0), 1.0)  # template pixels: 4 per cell
    centred = CorrelationFilter((64, 48), (4.0, 3.0), 4)
    centred.learn_spectrum(np.fft.rfft2(x, axes=(0, 1)), 1.0)
    scale = np.abs(centred.a).max()
    assert np.abs(looked.a - centred.a).max() < 1e-12 * scale
    assert np.abs(looked.b - centred.b).max() < 1e-12 * np.abs(centred.b).max()
    if shift != (0, 0):  # without the ramp the sample is another one
        plain = CorrelationFilter((64, 48), (4.0, 3.0), 4)
        plain.learn_spectrum(looked._last_zf, 1.0)
        assert np.abs(plain.a - centred.a).max() > 1e-3 * scale


def test_learning_from_the_look_cuts_one_window_a_frame(clip, monkeypatch):
    """caf-plus's filter and colour model cut two windows a frame (the look's around the
    prediction, the estimate's to learn); with ``window.learn_from_look`` only the look's, and
    the track stays on the car."""
    frames, gt = clip
    cuts = []
    real = search_window.cut_patch
    monkeypatch.setattr(search_window, "cut_patch", lambda *a, **k: cuts.append(a[1]) or real(*a, **k))
    counts = {}
    for reuse in (False, True):
        tracker = CAFTracker(CAFConfig.plus().replace(threads=1, seed=0, window__learn_from_look=reuse))
        tracker.init(frames[0], gt[0])
        cuts.clear()
        boxes = np.array([tracker.update(f).box for f in frames[1:]])
        counts[reuse] = len(cuts) / (len(frames) - 1)
        assert iou_many(boxes, gt[1:]).min() > 0.5
    assert counts == {False: 2.0, True: 1.0}
