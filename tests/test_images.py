"""The one image check behind every reader (caftrack.foundation.images): truncated JPEG / PNG / BMP and
empty files are refused with a FrameError naming the file, where OpenCV alone decodes a
truncated JPEG into a partly gray frame. Fixtures are made here from the bundled clip."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.bench.datasets import load_folder_sequence
from caftrack.foundation.errors import FrameError, TrainingError
from caftrack.foundation.images import check_image_bytes, decode_image
from caftrack.io.frames import read_image
from caftrack.training.data import load_gray_images

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
FRAME = CLIP / "img" / "0010.jpg"


def truncated_jpeg(tmp_path: Path, size: int = 2000) -> Path:
    p = tmp_path / "0010.jpg"
    p.write_bytes(FRAME.read_bytes()[:size])
    return p


def test_opencv_alone_decodes_a_truncated_jpeg_into_a_gray_frame(tmp_path):
    """Why the check exists: cv2.imread returns a full-size image for the cut file, mostly the
    gray fill of the missing rows (the issue measured 93 % on the clip)."""
    p = truncated_jpeg(tmp_path)
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    assert img is not None and img.shape == (240, 320)
    assert (img == 128).mean() > 0.8
    with pytest.raises(FrameError, match=r"0010\.jpg is a truncated JPEG"):
        read_image(p)


@pytest.mark.parametrize("cut", [10, 2000, -1])
def test_truncated_jpeg_is_refused_wherever_it_is_cut(tmp_path, cut):
    data = FRAME.read_bytes()
    with pytest.raises(FrameError, match="truncated JPEG"):
        check_image_bytes(data[:cut], "x.jpg")
    check_image_bytes(data + b"\x00\x00", "padded.jpg")  # zero padding after the marker is fine


def test_empty_file_is_refused(tmp_path):
    p = tmp_path / "0001.png"
    p.write_bytes(b"")
    with pytest.raises(FrameError, match=r"0001\.png is empty \(0 bytes\)"):
        read_image(p)


def test_truncated_png_and_bmp_are_refused(tmp_path):
    img = cv2.imread(str(FRAME))
    for ext, needle in ((".png", "truncated PNG"), (".bmp", "truncated BMP")):
        ok, buf = cv2.imencode(ext, img)
        data = buf.tobytes()
        np.testing.assert_array_equal(decode_image(data, "whole" + ext, cv2.IMREAD_UNCHANGED), img)
        with pytest.raises(FrameError, match=needle):
            decode_image(data[: len(data) // 2], "half" + ext)


def test_garbage_is_refused_and_good_frames_read_as_opencv_reads_them():
    with pytest.raises(FrameError, match="cannot be decoded"):
        decode_image(b"\xff\xd8 not really a jpeg \xff\xd9", "fake.jpg")
    for f in sorted((CLIP / "img").glob("*.jpg")):
        np.testing.assert_array_equal(read_image(f), cv2.imread(str(f), cv2.IMREAD_UNCHANGED))


def test_benchmark_and_training_readers_use_the_same_check(tmp_path):
    img = tmp_path / "img"
    shutil.copytree(CLIP / "img", img)
    (img / "0010.jpg").write_bytes(FRAME.read_bytes()[:2000])
    seq = load_folder_sequence(img, CLIP / "groundtruth_rect.txt")
    seq.read_frame(8)
    with pytest.raises(FrameError, match=r"0010\.jpg is a truncated JPEG"):
        seq.read_frame(9)
    train = tmp_path / "train"
    train.mkdir()
    for i in range(3):
        shutil.copy(CLIP / "img" / f"{i + 1:04d}.jpg", train / f"{i}.jpg")
    assert load_gray_images(train).shape == (3, 32, 32)
    (train / "1.jpg").write_bytes(FRAME.read_bytes()[:2000])
    with pytest.raises(TrainingError, match=r"training image .*1\.jpg is a truncated JPEG"):
        load_gray_images(train)


def test_a_jpeg_cut_in_the_middle_with_an_end_marker_after_the_cut_is_refused(tmp_path):
    """Issue 29 case 21: the end-of-image check passed and libjpeg filled the missing rows."""
    from caftrack.foundation.images import decode_image, read_image_file

    whole = (CLIP / "img" / "0001.jpg").read_bytes()
    cut = whole[: len(whole) // 2] + b"\xff\xd9"
    with pytest.raises(FrameError, match="cut.jpg is a corrupt JPEG"):
        decode_image(cut, "cut.jpg")
    assert decode_image(whole, "whole.jpg").shape[:2] == (240, 320)  # the intact file decodes
    path = tmp_path / "cut.jpg"
    path.write_bytes(cut)
    with pytest.raises(FrameError, match="corrupt JPEG"):
        read_image_file(path)


def test_a_huge_file_named_jpg_is_refused_before_it_is_read(tmp_path, monkeypatch):
    """Issue 29 case 23: a 6 GB file named .jpg was read whole before the magic-byte check."""
    from caftrack.foundation import images

    big = tmp_path / "big.jpg"
    with open(big, "wb") as fh:  # a sparse file: its size without its bytes
        fh.truncate(images.MAX_IMAGE_BYTES + 1)
    read = []
    monkeypatch.setattr(type(big), "read_bytes", lambda self: read.append(self) or b"")
    with pytest.raises(FrameError, match="big.jpg is 512 MiB: larger than any frame"):
        images.read_image_file(big)
    assert not read
