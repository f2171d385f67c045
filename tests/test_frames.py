"""caftrack.io.frames: image folders, OTB folders, videos, and their failure modes."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.foundation.errors import AnnotationError, FrameError
from caftrack.io.frames import ImageFolderSource, VideoSource, open_source, read_ground_truth, read_image

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


def test_bundled_clip_is_complete_and_small():
    imgs = sorted((CLIP / "img").glob("*.jpg"))
    assert [p.name for p in imgs[:2]] == ["0001.jpg", "0002.jpg"] and len(imgs) == 100
    assert imgs[-1].name == "0100.jpg"
    assert (CLIP / "PROVENANCE.md").read_text().count("CarDark") >= 1
    total = sum(p.stat().st_size for p in CLIP.rglob("*") if p.is_file())
    assert total < 3 * 1024 * 1024
    assert len([ln for ln in (CLIP / "groundtruth_rect.txt").read_text().splitlines() if ln.strip()]) == 100


def test_otb_folder_gives_zero_based_init_box_and_colour_frames():
    src = open_source(CLIP)
    assert isinstance(src, ImageFolderSource)
    assert len(src) == 100 and src.name == "CarDark-100" and src.fps == 30.0
    # groundtruth_rect.txt line 1 is "73,126,29,23" (1-based)
    assert src.init_box == (72.0, 125.0, 29.0, 23.0)
    assert src.ground_truth.shape == (100, 4)
    np.testing.assert_allclose(src.ground_truth[-1], [102, 124, 30, 24])  # "103,125,30,24"
    frame = next(iter(src))
    assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3)


def test_read_image_bgr_and_missing_and_garbage(tmp_path):
    img = np.zeros((8, 10, 3), np.uint8)
    img[..., 2] = 255  # red in BGR
    cv2.imwrite(str(tmp_path / "a.png"), img)
    back = read_image(tmp_path / "a.png")
    assert back.shape == (8, 10, 3) and back[0, 0].tolist() == [0, 0, 255]
    with pytest.raises(FrameError, match="nope.png"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "bad.jpg").write_bytes(b"not an image at all" * 20)
    with pytest.raises(FrameError, match="bad.jpg.*cannot be decoded"):
        read_image(tmp_path / "bad.jpg")


def test_plain_folder_natural_sort_and_extensions(tmp_path):
    for i, name in enumerate(["f10.png", "f2.PNG", "f1.bmp", "notes.txt"]):
        if name.endswith(".txt"):
            (tmp_path / name).write_text("x")
            continue
        cv2.imwrite(str(tmp_path / name), np.full((6, 7), i * 40, np.uint8))
    src = open_source(tmp_path)
    assert [f.name for f in src.files] == ["f1.bmp", "f2.PNG", "f10.png"]
    assert src.init_box is None and src.ground_truth is None
    vals = [int(f[0, 0]) for f in src]
    assert vals == [80, 40, 0]


def test_missing_and_empty_sources(tmp_path):
    with pytest.raises(FrameError, match="does not exist"):
        open_source(tmp_path / "missing")
    with pytest.raises(FrameError, match="no .jpg"):
        open_source(tmp_path)
    (tmp_path / "img").mkdir()
    with pytest.raises(FrameError, match="img"):
        open_source(tmp_path)


def _copy_frames(tmp_path: Path, n: int) -> Path:
    seq = tmp_path / "seq"
    (seq / "img").mkdir(parents=True)
    for i in range(1, n + 1):
        shutil.copy(CLIP / "img" / f"{i:04d}.jpg", seq / "img" / f"{i:04d}.jpg")
    lines = (CLIP / "groundtruth_rect.txt").read_text().splitlines()[:n]
    (seq / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
    return seq


def test_corrupt_frame_in_middle_names_index_and_file(tmp_path):
    seq = _copy_frames(tmp_path, 4)
    (seq / "img" / "0003.jpg").write_bytes(b"\x00garbage" * 100)
    it = iter(open_source(seq))
    assert next(it).shape == (240, 320, 3)
    next(it)
    with pytest.raises(FrameError) as ei:
        next(it)
    msg = str(ei.value)
    assert "frame 3" in msg and "index 2" in msg and "0003.jpg" in msg and "\n" not in msg


def test_size_change_names_frame_and_both_sizes(tmp_path):
    seq = _copy_frames(tmp_path, 3)
    cv2.imwrite(str(seq / "img" / "0002.jpg"), np.zeros((100, 50), np.uint8))
    with pytest.raises(FrameError) as ei:
        list(open_source(seq))
    msg = str(ei.value)
    assert "frame 2" in msg and "50x100" in msg and "320x240" in msg


@pytest.mark.parametrize("delim", [",", "\t", " "])
def test_ground_truth_delimiters(tmp_path, delim):
    p = tmp_path / "groundtruth_rect.txt"
    p.write_text(delim.join(["10", "20", "30", "40"]) + "\r\n" + delim.join(["11", "21", "31", "41"]) + "\r\n")
    gt = read_ground_truth(p)
    np.testing.assert_allclose(gt, [[9, 19, 30, 40], [10, 20, 31, 41]])


def test_ground_truth_malformed_line_names_file_and_line(tmp_path):
    seq = _copy_frames(tmp_path, 2)
    (seq / "groundtruth_rect.txt").write_text("70,51,107,87\n70,51,oops,87\n")
    with pytest.raises(AnnotationError) as ei:
        open_source(seq)
    assert "groundtruth_rect.txt" in str(ei.value) and "line 2" in str(ei.value)


def test_jogging_style_numbered_ground_truth(tmp_path):
    seq = _copy_frames(tmp_path, 2)
    (seq / "groundtruth_rect.txt").unlink()
    (seq / "groundtruth_rect.2.txt").write_text("5,5,10,10\n")
    (seq / "groundtruth_rect.1.txt").write_text("1,2,3,4\n")
    assert open_source(seq).init_box == (0.0, 1.0, 3.0, 4.0)


def test_video_source_roundtrip_and_unopenable(tmp_path):
    path = tmp_path / "clip.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 12.0, (40, 30))
    assert vw.isOpened()
    for i in range(5):
        vw.write(np.full((30, 40, 3), i * 50, np.uint8))
    vw.release()
    src = open_source(path)
    assert isinstance(src, VideoSource)
    assert src.fps == pytest.approx(12.0) and src.name == "clip" and len(src) == 5
    frames = list(src)
    assert len(frames) == 5 and frames[0].shape == (30, 40, 3)
    assert abs(int(frames[4].mean()) - 200) < 10
    bad = tmp_path / "fake.mp4"
    bad.write_text("this is not a video")
    with pytest.raises(FrameError, match="fake.mp4"):
        open_source(bad)


# --- OTB targets: the benchmark's frame range, so that the first frame and init_box agree -----

_OTB_JPG = cv2.imencode(".jpg", np.full((6, 8, 3), 100, np.uint8))[1].tobytes()


def _otb_folder(root: Path, name: str, first: int, last: int, gt: dict[str, list[str]]) -> Path:
    """``root/name/img/<first>.jpg .. <last>.jpg`` plus the given ground-truth files."""
    (root / name / "img").mkdir(parents=True)
    for i in range(first, last + 1):
        (root / name / "img" / f"{i:04d}.jpg").write_bytes(_OTB_JPG)
    for fname, rows in gt.items():
        (root / name / fname).write_text("\n".join(rows) + "\n")
    return root / name


def _gt_rows(n: int, start: int = 1) -> list[str]:
    """line k (1-based) = ``k,k+100,20,30``."""
    return [f"{k},{k + 100},20,30" for k in range(start, start + n)]


def test_david_folder_starts_at_image_300_with_gt_line_1(tmp_path):
    # David: images 0001-0770, its 471 ground-truth lines cover images 300-770
    d = _otb_folder(tmp_path, "David", 1, 770, {"groundtruth_rect.txt": _gt_rows(471)})
    src = open_source(d)
    assert src.name == "David" and len(src) == 471
    assert src.files[0].name == "0300.jpg" and src.files[-1].name == "0770.jpg"
    assert src.init_box == (0.0, 100.0, 20.0, 30.0)  # line 1 "1,101,20,30", 0-based
    assert src.ground_truth.shape == (471, 4)


def test_tiger1_folder_starts_at_image_6_with_gt_line_6(tmp_path):
    d = _otb_folder(tmp_path, "Tiger1", 1, 354, {"groundtruth_rect.txt": _gt_rows(354)})
    src = open_source(d)
    assert len(src) == 349 and src.files[0].name == "0006.jpg"
    assert src.init_box == (5.0, 105.0, 20.0, 30.0)  # line 6 "6,106,20,30" (toolkit initOmit)
    assert src.ground_truth.shape == (349, 4)


def test_jogging_folder_is_jogging_1(tmp_path):
    d = _otb_folder(tmp_path, "Jogging", 1, 307, {
        "groundtruth_rect.1.txt": _gt_rows(307),
        "groundtruth_rect.2.txt": _gt_rows(307, start=50),
    })
    src = open_source(d)
    assert len(src) == 307 and src.files[0].name == "0001.jpg"
    assert src.init_box == (0.0, 100.0, 20.0, 30.0)


def test_otb_target_whose_images_do_not_fit_its_range_raises(tmp_path):
    from caftrack.foundation.errors import DatasetError

    d = _otb_folder(tmp_path, "David", 1, 400, {"groundtruth_rect.txt": _gt_rows(471)})
    with pytest.raises(DatasetError, match="David"):
        open_source(d)


def test_other_folder_keeps_all_images_and_gt_line_1(tmp_path):
    d = _otb_folder(tmp_path, "MyClip", 3, 7, {"groundtruth_rect.txt": _gt_rows(5)})
    src = open_source(d)
    assert [f.name for f in src.files] == [f"{i:04d}.jpg" for i in range(3, 8)]
    assert src.init_box == (0.0, 100.0, 20.0, 30.0)
