"""Offline training: inputs, determinism, resume, model card, CLI (tiny settings)."""

import json
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from caftrack.cli import main
from caftrack.foundation.errors import CaftrackError
from caftrack.training.data import load_gray_images, sample_views
from caftrack.training.train import TrainConfig, train_autoencoders

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"
TINY = dict(epochs=2, num_views=300, holdout=20, batch_size=50)


@pytest.fixture(scope="module")
def images():
    return np.load(FIXTURE)[:120]


def _npy(tmp_path, images):
    p = tmp_path / "imgs.npy"
    np.save(p, images)
    return p


def test_zip_folder_and_npy_give_the_same_images(tmp_path, images):
    folder = tmp_path / "folder" / "train"
    folder.mkdir(parents=True)
    zpath = tmp_path / "imgs.zip"
    with zipfile.ZipFile(zpath, "w") as zf:
        for i, img in enumerate(images[:10]):
            ok, buf = cv2.imencode(".png", img)
            (folder / f"{i:04d}.png").write_bytes(buf.tobytes())
            zf.writestr(f"train/{i:04d}.png", buf.tobytes())
            zf.writestr(f"test/{i:04d}.png", buf.tobytes())
    a = load_gray_images(zpath, prefix="train/")
    b = load_gray_images(tmp_path / "folder")
    c = load_gray_images(_npy(tmp_path, images[:10]))
    assert a.shape == (10, 32, 32)
    assert np.array_equal(a, images[:10]) and np.array_equal(b, a) and np.array_equal(c, a)


def test_corrupt_image_in_zip_is_named(tmp_path):
    zpath = tmp_path / "bad.zip"
    with zipfile.ZipFile(zpath, "w") as zf:
        zf.writestr("train/0001.jpg", b"not a jpeg")
    with pytest.raises(CaftrackError, match="0001.jpg cannot be decoded"):
        load_gray_images(zpath)


def test_views_start_with_every_image_then_augment(images):
    views = sample_views(images, 400, np.random.default_rng(0))
    assert views.shape == (400, 32, 32)
    originals = {img.tobytes() for img in images}
    assert {v.tobytes() for v in views[:120]} == originals  # first pass: every image once, unchanged
    assert sum(v.tobytes() not in originals for v in views[120:]) > 200  # then mostly augmented views


def test_same_seed_same_weights_and_card(tmp_path, images):
    src = _npy(tmp_path, images)
    p1 = train_autoencoders(src, tmp_path / "a", TrainConfig(**TINY), resume=False)
    p2 = train_autoencoders(src, tmp_path / "b", TrainConfig(**TINY), resume=False)
    p3 = train_autoencoders(src, tmp_path / "c", TrainConfig(**TINY, seed=1), resume=False)
    t1, t2, t3 = load_file(str(p1)), load_file(str(p2)), load_file(str(p3))
    assert all((t1[k] == t2[k]).all() for k in t1)
    assert not all((t1[k] == t3[k]).all() for k in t1)
    card = json.loads((tmp_path / "a" / "caf-dae.json").read_text())
    assert card["data"]["images"] == 120 and card["data"]["holdout_images"] == 20
    assert len(card["data"]["sha256"]) == 64
    assert set(card["loss_curve"]) == {"gray", "gradient"}
    assert len(card["loss_curve"]["gray"]["stage1"]) == 2
    assert card["hyperparameters"]["learning_rate"] == 1.0


class _Interrupt(Exception):
    pass


def _interrupt_after(n):
    calls = {"n": 0}

    def factory(channel, cfg, n_rows, position=0):
        def progress(ch, stage, epoch, loss):
            calls["n"] += 1
            if calls["n"] > n:
                raise _Interrupt

        return progress

    return factory


def test_interrupted_run_resumes_to_the_same_weights(tmp_path, images):
    src = _npy(tmp_path, images)
    cfg = TrainConfig(**TINY)
    full = load_file(str(train_autoencoders(src, tmp_path / "full", cfg, resume=False)))
    # 300 views / batch 50 = 6 batches an epoch: stop in the middle of stage 1's second epoch
    with pytest.raises(_Interrupt):
        train_autoencoders(src, tmp_path / "resumed", cfg, progress_factory=_interrupt_after(9))
    assert (tmp_path / "resumed" / "checkpoint-gray.safetensors").is_file()
    assert not (tmp_path / "resumed" / "caf-dae.safetensors").exists()
    resumed = load_file(str(train_autoencoders(src, tmp_path / "resumed", cfg, resume=True)))
    assert all(torch.equal(full[k], resumed[k]) for k in full)


def test_checkpoint_from_other_settings_is_refused(tmp_path, images):
    src = _npy(tmp_path, images)
    train_autoencoders(src, tmp_path / "o", TrainConfig(**TINY), resume=False)
    with pytest.raises(CaftrackError, match="other training data or settings"):
        train_autoencoders(src, tmp_path / "o", TrainConfig(**(TINY | {"learning_rate": 0.5})))


def test_loss_decreases(tmp_path, images):
    src = _npy(tmp_path, images)
    train_autoencoders(src, tmp_path / "o", TrainConfig(epochs=4, num_views=1200, holdout=20, batch_size=20,
                                                        channels=("gray",)), resume=False)
    curve = json.loads((tmp_path / "o" / "caf-dae.json").read_text())["loss_curve"]["gray"]["stage1"]
    assert curve[-1] < curve[0]


def test_cli_train_and_errors(tmp_path, images, capsys):
    src = _npy(tmp_path, images)
    rc = main(["train", "--images", str(src), "--out", str(tmp_path / "cli"), "--epochs", "1", "--views", "200",
               "--holdout", "10", "--channels", "gray"])
    assert rc == 0
    assert (tmp_path / "cli" / "caf-dae.safetensors").is_file()
    capsys.readouterr()
    rc = main(["train", "--images", str(tmp_path / "missing.zip"), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "missing.zip" in err[0]
