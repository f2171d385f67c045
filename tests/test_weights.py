"""safetensors weights: round trip, validation errors, and the shipped weights' quality."""

from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from caftrack.classifiers.autoencoder.network import DeepAutoEncoder
from caftrack.classifiers.autoencoder.weights import (
    load_autoencoders,
    save_autoencoders,
    shipped_model_card,
    shipped_weights_path,
)
from caftrack.foundation.errors import WeightsError
from caftrack.training.train import channel_features

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"


def _pair(seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"gray": DeepAutoEncoder(generator=g), "gradient": DeepAutoEncoder(generator=g)}


def test_round_trip(tmp_path):
    models = _pair()
    path = save_autoencoders(tmp_path / "w.safetensors", models)
    loaded = load_autoencoders(path)
    for ch in ("gray", "gradient"):
        for k, v in models[ch].state_dict().items():
            assert torch.equal(v, loaded[ch].state_dict()[k])


def test_not_safetensors(tmp_path):
    bad = tmp_path / "w.safetensors"
    bad.write_bytes(b"\x80\x04 this is a pickle, not safetensors")
    with pytest.raises(WeightsError, match="not a valid safetensors"):
        load_autoencoders(bad)


def test_missing_file(tmp_path):
    with pytest.raises(WeightsError, match="does not exist"):
        load_autoencoders(tmp_path / "nope.safetensors")


def test_wrong_shape(tmp_path):
    tensors = {f"{ch}.{k}": v for ch, m in _pair().items() for k, v in m.state_dict().items()}
    tensors["gradient.encoder.0.weight"] = torch.zeros(500, 1000)
    path = tmp_path / "w.safetensors"
    save_file(tensors, str(path))
    with pytest.raises(WeightsError, match=r"gradient.encoder.0.weight.*\(500, 1000\).*\(500, 1024\)"):
        load_autoencoders(path)


def test_missing_tensor(tmp_path):
    tensors = {f"gray.{k}": v for k, v in _pair()["gray"].state_dict().items()}
    path = tmp_path / "w.safetensors"
    save_file(tensors, str(path))
    with pytest.raises(WeightsError, match="has no gradient network .it holds: gray."):
        load_autoencoders(path)
    assert set(load_autoencoders(path, ("gray",))) == {"gray"}  # gray-only weights serve the gray classifier
    del tensors["gray.encoder.2.bias"]
    save_file(tensors, str(path))
    with pytest.raises(WeightsError, match="no tensor 'gray.encoder.2.bias'"):
        load_autoencoders(path, ("gray",))


def test_message_is_one_line(tmp_path):
    bad = tmp_path / "w.safetensors"
    bad.write_text("garbage")
    with pytest.raises(WeightsError) as exc:
        load_autoencoders(bad)
    assert "\n" not in str(exc.value)


def test_shipped_weights_reconstruct_held_out_images_better_than_mean_image():
    """CIFAR-10 test images (never trained on): the DAEs beat the best constant 'reconstruction'."""
    models = load_autoencoders()  # the shipped file
    images = np.load(FIXTURE)
    for ch in ("gray", "gradient"):
        x = channel_features(images, ch)
        with torch.no_grad():
            mse = float((models[ch](x) - x).pow(2).mean())
        mean_mse = float((x - x.mean(0, keepdim=True)).pow(2).mean())  # mean of the test set itself
        assert mse < 0.6 * mean_mse, (ch, mse, mean_mse)


def test_shipped_model_card_describes_the_weights():
    card = shipped_model_card()
    assert card["weights_file"] == shipped_weights_path().name
    assert card["layers"] == [1024, 500, 100, 500, 1024]
    assert card["data"]["prefix"] == "train/"
    assert card["data"]["views"] == 300_000
    hp = card["hyperparameters"]
    assert (hp["epochs"], hp["batch_size"], hp["learning_rate"], hp["weight_penalty"]) == (20, 100, 1.0, 1e-4)
    for ch in ("gray", "gradient"):
        assert len(card["loss_curve"][ch]["stage1"]) == 20
        assert card["reconstruction"][ch]["holdout_mse"] < card["reconstruction"][ch]["mean_image_mse"]


def test_a_file_cast_to_integers_is_refused(tmp_path):
    """Issue 29 case 29: every tensor cast to int32 (all zeros) kept its shapes and was accepted."""
    tensors = {f"{ch}.{k}": v.to(torch.int32) for ch, m in _pair().items() for k, v in m.state_dict().items()}
    path = tmp_path / "w.safetensors"
    save_file(tensors, str(path))
    with pytest.raises(WeightsError, match=r"gray.encoder.0.weight' is int32, not floating point"):
        load_autoencoders(path)
    half = {k: v.to(torch.float32).to(torch.float16) for k, v in tensors.items()}
    save_file(half, str(path))
    load_autoencoders(path)  # a float16 file (what `caftrack train --dtype float16` writes) is fine
