"""Training (issue 8 cases 1, 5, 6, 7): input and hyper-parameters are validated with one-line
errors, a non-finite loss stops the run at once, and the weights file is the same byte for
byte for the same seed and input, whatever the process's thread count, --parallel or not,
interrupted or not. Fault fixtures (a bad-CRC zip member, an empty image, float and NaN
arrays) are made here."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import save

from caftrack.classifiers.autoencoder.weights import canonical_bytes
from caftrack.cli import main
from caftrack.foundation.errors import TrainingError
from caftrack.training.data import load_gray_images
from caftrack.training.train import TrainConfig, train_autoencoders

FIXTURE = Path(__file__).parent / "fixtures" / "cifar10-test-gray-500.npy"
TINY = dict(epochs=2, num_views=300, holdout=20, batch_size=50)


@pytest.fixture(scope="module")
def images():
    return np.load(FIXTURE)[:120]


def npy(tmp_path: Path, arr: np.ndarray, name: str = "imgs.npy") -> Path:
    p = tmp_path / name
    np.save(p, arr)
    return p


def one_line(capsys) -> str:
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("caftrack: error: ")
    return lines[0]


# --- input -----------------------------------------------------------------------------------

def test_float_arrays_in_0_1_are_scaled_not_cast(tmp_path, images):
    """Case 1: a float (N, 32, 32, 3) array in [0, 1] used to train on black images."""
    rgb = np.repeat(images[..., None], 3, axis=3)
    for arr in (rgb.astype(np.float32) / 255, images.astype(np.float64) / 255, rgb.astype(np.float32),
                images.astype(np.int16), images[..., None]):
        np.testing.assert_array_equal(load_gray_images(npy(tmp_path, arr)), images)


def test_cli_float_array_trains_on_the_images(tmp_path, images, capsys):
    src = npy(tmp_path, np.repeat(images[..., None], 3, axis=3).astype(np.float32) / 255)
    assert main(["train", "--images", str(src), "--out", str(tmp_path / "o"), "--epochs", "1", "--views", "200",
                 "--holdout", "10", "--channels", "gray"]) == 0
    card = json.loads((tmp_path / "o" / "caf-dae.json").read_text())
    assert card["reconstruction"]["gray"]["mean_image_mse"] > 0.01  # black images gave 0.0


@pytest.mark.parametrize("make, needle", [
    (lambda a: np.where(np.arange(a.size).reshape(a.shape) == 5000, np.nan, a / 255.0).astype(np.float32),
     r"1 NaN or infinite value\(s\) \(first in image 4\)"),
    (lambda a: a.astype(np.float32) - 10, r"values in \[-10, 245\]; expected \[0, 1\] or \[0, 255\]"),
    (lambda a: a.astype(np.float32) * 2, r"expected \[0, 1\] or \[0, 255\]"),
    (lambda a: a.astype(np.int16) * 2, r"int16 values in .*expected 0\.\.255"),
    (lambda a: a > 100, r"holds bool values"),
    (lambda a: a[:, :16], r"shape \(120, 16, 32\)"),
    (lambda a: np.zeros_like(a) + 7, r"all 120 images are one flat gray level \(7\)"),
])
def test_bad_arrays_are_refused(tmp_path, images, make, needle):
    with pytest.raises(TrainingError, match=needle):
        load_gray_images(npy(tmp_path, make(images)))


def test_bad_crc_zip_member_and_empty_image_are_one_line_errors(tmp_path, images, capsys):
    """Case 6: both used to end in a traceback."""
    pngs = [cv2.imencode(".png", img)[1].tobytes() for img in images[:12]]
    zpath = tmp_path / "bad-crc.zip"
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_STORED) as zf:
        for i, data in enumerate(pngs):
            zf.writestr(f"train/{i:04d}.png", data)
    raw = bytearray(zpath.read_bytes())
    at = raw.find(pngs[5])
    raw[at + len(pngs[5]) // 2] ^= 0xFF  # one flipped byte inside member 5: its CRC no longer matches
    zpath.write_bytes(bytes(raw))
    assert main(["train", "--images", str(zpath), "--out", str(tmp_path / "o"), "--holdout", "2"]) == 2
    line = one_line(capsys)
    assert "bad-crc.zip: member train/0005.png is damaged" in line and "CRC" in line

    folder = tmp_path / "folder"
    folder.mkdir()
    for i, data in enumerate(pngs):
        (folder / f"{i:04d}.png").write_bytes(data)
    (folder / "0007.png").write_bytes(b"")
    assert main(["train", "--images", str(folder), "--out", str(tmp_path / "o2"), "--holdout", "2"]) == 2
    assert "0007.png is empty (0 bytes)" in one_line(capsys)
    assert not (tmp_path / "o").exists() and not (tmp_path / "o2").exists()  # bad input: no folder left


@pytest.mark.parametrize("args, needle", [
    (["--lr", "nan"], "--lr must be a finite number in (0, inf), got nan"),
    (["--lr", "-1"], "--lr must be a finite number in (0, inf), got -1.0"),
    (["--lr", "inf"], "--lr must be a finite number in (0, inf), got inf"),
    (["--momentum", "1"], "--momentum must be a finite number in [0, 1)"),
    (["--weight-penalty", "nan"], "--weight-penalty must be a finite number in [0, inf), got nan"),
    (["--epochs", "0"], "--epochs must be a whole number >= 1"),
    (["--views", "0"], "--views must be a whole number >= 1, got 0"),
    (["--batch-size", "0"], "--batch-size must be a whole number >= 1, got 0"),
    (["--holdout", "-1"], "--holdout must be a whole number >= 0, got -1"),
    (["--threads", "0"], "--threads must be a whole number >= 1, got 0"),
    (["--seed", "99999999999999999999"], "--seed must be in 0..2147483647"),
    (["--channels", "gray,gray"], "--channels must name distinct channels"),
    (["--channels", "depth"], "unknown channel 'depth'"),
])
def test_bad_hyper_parameters_are_refused_before_training(tmp_path, images, capsys, args, needle):
    """Case 7: --lr nan used to train to the end and write all-NaN weights."""
    out = tmp_path / "o"
    assert main(["train", "--images", str(npy(tmp_path, images)), "--out", str(out), *args]) == 2
    assert needle in one_line(capsys)
    assert not out.exists()


def test_a_non_finite_loss_stops_the_run_at_once(tmp_path, images, capsys):
    out = tmp_path / "o"
    assert main(["train", "--images", str(npy(tmp_path, images)), "--out", str(out), "--epochs", "3",
                 "--views", "600", "--holdout", "10", "--batch-size", "20", "--lr", "1e6"]) == 2
    line = one_line(capsys)
    assert "gray network, stage 1, epoch 1, batch" in line and "the loss is nan" in line and "--lr 1e+06" in line
    assert not (out / "caf-dae.safetensors").exists()


# --- same seed, same bytes ---------------------------------------------------------------------

def test_safetensors_header_is_canonical():
    """Case 5, second half: safetensors orders metadata like a Rust hash map, differently each time."""
    tensors = {"b": torch.arange(6.0), "a": torch.ones(2, 3)}
    meta = {k: str(i) for i, k in enumerate(("format", "channels", "stage", "epoch", "losses", "digest"))}
    raw = {save(tensors, metadata=meta) for _ in range(8)}
    fixed = {canonical_bytes(r) for r in raw}
    assert len(raw) > 1 and len(fixed) == 1
    path = Path(__import__("tempfile").mkdtemp()) / "x.safetensors"
    path.write_bytes(fixed.pop())
    with safe_open(str(path), "pt") as f:
        assert f.metadata() == meta and torch.equal(f.get_tensor("a"), tensors["a"])


def test_weights_bytes_do_not_depend_on_the_process_thread_count(tmp_path, images):
    """Case 5: float sums depend on torch's thread count, which other code in the process (a
    CAFTracker with threads=1, a bench worker) or OMP_NUM_THREADS sets; training now sets its own."""
    src = npy(tmp_path, images)
    saved = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        a = train_autoencoders(src, tmp_path / "a", TrainConfig(**TINY), resume=False).read_bytes()
        assert torch.get_num_threads() == 2  # the caller's count is restored
        torch.set_num_threads(1)
        b = train_autoencoders(src, tmp_path / "b", TrainConfig(**TINY), resume=False).read_bytes()
    finally:
        torch.set_num_threads(saved)
    assert a == b
    card = json.loads((tmp_path / "a" / "caf-dae.json").read_text())
    assert card["environment"]["threads"] == 1 and card["hyperparameters"]["threads"] == 1


def test_parallel_and_sequential_give_the_same_bytes(tmp_path, images):
    src = npy(tmp_path, images)
    seq = train_autoencoders(src, tmp_path / "s", TrainConfig(**TINY), resume=False).read_bytes()
    par = train_autoencoders(src, tmp_path / "p", TrainConfig(**TINY), resume=False, parallel=True).read_bytes()
    assert seq == par


def test_killed_training_resumes_to_the_same_bytes(tmp_path, images):
    """Kill -9 after the first checkpoint; the resumed weights equal an uninterrupted run's."""
    src = npy(tmp_path, images)
    args = ["--images", str(src), "--epochs", "3", "--views", "1500", "--holdout", "20", "--batch-size", "50"]
    assert main(["train", *args, "--out", str(tmp_path / "whole"), "--no-resume"]) == 0
    whole = (tmp_path / "whole" / "caf-dae.safetensors").read_bytes()
    out = tmp_path / "killed"
    ckpt, final = out / "checkpoint-gray.safetensors", out / "caf-dae.safetensors"
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from caftrack.cli import main; sys.exit(main())",
                             "train", *args, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not ckpt.exists():
            time.sleep(0.005)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert ckpt.exists() and not final.exists()
    assert main(["train", *args, "--out", str(out)]) == 0
    assert final.read_bytes() == whole
    assert not list(out.glob(".*.tmp"))
