"""The reduced-precision option (``precision="bfloat16"``) for the classifiers' forward passes and
for training: it really computes in bfloat16, stays close to float32, is deterministic for a seed,
and leaves float32 (the default) untouched."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from caftrack import CAFConfig, CAFTracker
from caftrack.bench.datasets import load_folder_sequence
from caftrack.classifiers.autoencoder.classifier import EncoderClassifier
from caftrack.classifiers.autoencoder.weights import load_autoencoders
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import ConfigError, TrainingError
from caftrack.training.train import TrainConfig, train_autoencoders

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"
CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
SMALL = dict(epochs=3, num_views=3000, holdout=20, batch_size=50)


def test_bfloat16_confidences_are_close_to_float32_but_not_equal():
    """Shipped gray encoder on 200 CIFAR test images: bfloat16 keeps ~3 significant digits, so
    the confidences move by a few thousandths; float32 is the exact path."""
    clf = EncoderClassifier(load_autoencoders(None)["gray"], generator=torch.Generator().manual_seed(0))
    x = torch.from_numpy(np.load(FIXTURE)[:200].reshape(200, -1).astype(np.float32) / 255.0)
    full = clf.confidence(x)
    half = clf.confidence(x, "bfloat16")
    with torch.no_grad():
        ref = copy.deepcopy(clf).double()(x.double())  # the same network in float64
    assert half.dtype == torch.float32 and half.shape == full.shape == (200,)
    assert torch.allclose(full.double(), ref, atol=1e-5)  # float32 = the float64 computation
    err = (half.double() - ref).abs()
    assert 0 < err.max() < 0.02 and not torch.equal(half, full)


def test_bfloat16_confidences_are_autocasts_and_follow_the_fine_tuning():
    """The bfloat16 path keeps the rounded weights between calls: its numbers are
    torch.autocast's to the last bit, before and after a fine-tuning changes the weights (a stale
    copy would give the old network's confidences)."""
    clf = EncoderClassifier(load_autoencoders(None)["gray"], generator=torch.Generator().manual_seed(0))
    x = torch.from_numpy(np.load(FIXTURE)[:120].reshape(120, -1).astype(np.float32) / 255.0)

    def autocast():
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16):
            return clf(x).float()

    before = clf.confidence(x, "bfloat16")
    assert torch.equal(before, autocast())
    clf.fine_tune(x[:100], (torch.arange(100) < 20).float(), 3, 1.0, 2e-3)
    after = clf.confidence(x, "bfloat16")
    assert torch.equal(after, autocast()) and not torch.equal(after, before)


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return [seq.read_frame(i) for i in range(30)], np.asarray(seq.ground_truth[:30])


def test_bfloat16_tracking_is_deterministic_and_follows_the_target(clip):
    frames, gt = clip
    cfg = CAFConfig(threads=1, seed=3).replace(autoencoder__precision="bfloat16", particles__num_particles=300)
    a, b = (np.array([r.box for r, _ in CAFTracker(cfg).track(frames, gt[0])]) for _ in range(2))
    f = np.array([r.box for r, _ in CAFTracker(cfg.replace(autoencoder__precision="float32")).track(frames, gt[0])])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, f)  # the option reaches the classifiers
    assert iou_many(a, gt).mean() > 0.6


def test_precision_is_validated():
    with pytest.raises(ConfigError):
        CAFConfig().replace(autoencoder__precision="float16")
    with pytest.raises(TrainingError):
        TrainConfig(precision="int8")


def test_bfloat16_training_is_deterministic_and_learns_like_float32(tmp_path):
    src = tmp_path / "imgs.npy"
    np.save(src, np.load(FIXTURE)[:120])
    a = train_autoencoders(src, tmp_path / "a", TrainConfig(**SMALL, precision="bfloat16"), resume=False)
    b = train_autoencoders(src, tmp_path / "b", TrainConfig(**SMALL, precision="bfloat16"), resume=False)
    f = train_autoencoders(src, tmp_path / "f", TrainConfig(**SMALL), resume=False)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != f.read_bytes()
    err = {k: json.loads((tmp_path / k / "caf-dae.json").read_text())["reconstruction"] for k in "af"}
    for ch in ("gray", "gradient"):
        lo, hi = err["a"][ch]["holdout_mse"], err["f"][ch]["holdout_mse"]
        assert abs(lo - hi) < 0.1 * hi  # same recipe, same data: within 10% of float32's error
        assert lo < err["a"][ch]["mean_image_mse"]


def test_bfloat16_fine_tuning_learns_like_float32_and_keeps_float32_weights():
    """``autoencoder.tune_precision="bfloat16"``: the fine-tuning's products run under autocast, the
    weights stay float32, the loss falls about as far as in float32, and float32 is untouched."""
    x = torch.from_numpy(np.load(FIXTURE)[:110].reshape(110, -1).astype(np.float32) / 255.0)
    y = torch.cat([torch.ones(10), torch.zeros(100)])
    base = EncoderClassifier(load_autoencoders(None)["gray"], generator=torch.Generator().manual_seed(0))
    start = copy.deepcopy(base).fine_tune(x, y, 1, 1.0, 2e-3)  # the loss before the first step
    nets = {p: copy.deepcopy(base) for p in ("float32", "bfloat16", "again")}
    loss = {p: n.fine_tune(x, y, 10, 1.0, 2e-3, precision="float32" if p == "float32" else "bfloat16")
            for p, n in nets.items()}
    assert all(t.dtype == torch.float32 for t in nets["bfloat16"].state_dict().values())
    assert loss["bfloat16"] == loss["again"]  # deterministic
    w = {p: n.encoder[0].weight for p, n in nets.items()}
    assert not torch.equal(w["bfloat16"], w["float32"])  # the option reaches the products
    fall = start - loss["float32"]
    assert loss["float32"] < 0.9 * start and abs(loss["bfloat16"] - loss["float32"]) < 0.2 * fall, loss
    reference = copy.deepcopy(base)
    assert reference.fine_tune(x, y, 10, 1.0, 2e-3) == loss["float32"]  # the default is float32


def test_tune_precision_is_validated_and_reaches_the_tracker(clip):
    with pytest.raises(ConfigError):
        CAFConfig().replace(autoencoder__tune_precision="float16")
    frames, gt = clip
    cfg = CAFConfig(threads=1, seed=3).replace(particles__num_particles=300)
    f = [r for r, _ in CAFTracker(cfg).track(frames[:8], gt[0])]
    b = [r for r, _ in CAFTracker(cfg.replace(autoencoder__tune_precision="bfloat16")).track(frames[:8], gt[0])]
    assert [r.confidence for r in b[1:]] != [r.confidence for r in f[1:]]  # the first frame's tuning differs
    assert iou_many(np.array([r.box for r in b]), gt[:8]).mean() > 0.6
