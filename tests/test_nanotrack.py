"""caftrack's NanoTrack (caftrack.networks.nanotrack, caftrack.baselines.nanotrack) against
OpenCV's ``cv2.TrackerNano`` (the ``opencv-nano`` baseline), on synthetic truth, and its files.

Tolerances. With ``runtime="cv2"`` both run the same networks on the same engine, so the only
difference left is float32 rounding in the post-processing (OpenCV's ``MatExpr`` scales in
double, numpy in float32): scores agree to about 1e-7, and the integer boxes are asserted
**equal** on every frame checked (a different best cell or a coordinate rounding to another
integer would be a reproduction error, not noise). onnxruntime's network outputs differ from
cv2.dnn's by ~3e-5, which moves the float state by ~1e-4 px: asserted within 0.05 px of the cv2.dnn
replica's state, and its integer boxes within 1 px of OpenCV's, on the first 30 frames.
"""

from __future__ import annotations

import hashlib
import shutil
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.baselines.nanotrack import NanoTrackReplica
from caftrack.baselines.opencv import OpenCVTracker
from caftrack.bench.datasets import load_otb_sequence
from caftrack.foundation.errors import BoxError, ConfigError, WeightsError
from caftrack.io.frames import open_source
from caftrack.networks.nanotrack import (
    MODEL_FILES,
    NanoTrackNet,
    NanoTrackParams,
    bilinear,
    crop_square,
    nanotrack_model_paths,
    shipped_models_dir,
)

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
N_FRAMES = 30


def first_frames(source, n: int = N_FRAMES) -> list[np.ndarray]:
    out = []
    for f in source:
        out.append(f)
        if len(out) == n:
            break
    return out


@pytest.fixture(scope="module")
def net_cv2() -> NanoTrackNet:
    return NanoTrackNet(runtime="cv2")


@pytest.fixture(scope="module")
def clip():
    src = open_source(CLIP)
    return first_frames(src), tuple(float(v) for v in src.init_box)


def run_both(frames, box, replica: NanoTrackReplica):
    """(opencv-nano results, replica results) on ``frames`` from ``box``."""
    cv = OpenCVTracker("nano")
    cv.init(frames[0], box)
    replica.init(frames[0], box)
    pairs = []
    for f in frames[1:]:
        pairs.append((cv.update(f), replica.update(f)))
    return pairs


def assert_same_as_opencv(pairs, where: str, min_frames: int = 20) -> None:
    assert len(pairs) >= min_frames
    for k, (a, b) in enumerate(pairs, start=2):
        assert a.box == b.box, f"{where} frame {k}: cv2.TrackerNano {a.box}, caftrack {b.box}"
        assert abs(a.confidence - b.confidence) < 1e-6, (where, k, a.confidence, b.confidence)
        # the reported box is int() of the float state (truncation towards zero)
        assert all(abs(s - r) < 1.0 for s, r in zip(b.info["state"], b.box)), (where, k)


# --- against cv2.TrackerNano on real frames -----------------------------------------------------

def test_replica_gives_opencvs_boxes_on_the_clip(clip, net_cv2):
    frames, box = clip
    pairs = run_both(frames, box, NanoTrackReplica(net=net_cv2))
    assert_same_as_opencv(pairs, "CarDark-100")
    # and it tracks: the boxes are not all one box
    assert len({b.box for _, b in pairs}) > 10


@pytest.mark.parametrize("name", ["Car4", "Deer", "Girl"])  # gray 360x240; colour 704x400; colour 128x96
def test_replica_gives_opencvs_boxes_on_otb(shared_dir, name, net_cv2):
    root = shared_dir / "data" / "otb" / "sequences"
    # Car4 read as stored (gray, caftrack track's reader), the others as the benchmark reads them
    seq = open_source(root / name) if name == "Car4" else load_otb_sequence(root, name)
    frames = first_frames(seq)
    if name == "Car4":
        assert frames[0].ndim == 2  # a gray sequence: both replicate it to three channels
    if name == "Girl":  # the search square (151 px) is larger than the 128x96 frame: padding
        w, h = seq.init_box[2:]
        assert int(np.sqrt((w + (w + h) / 2) * (h + (w + h) / 2)) * 255 / 127) > frames[0].shape[1]
    pairs = run_both(frames, tuple(float(v) for v in seq.init_box), NanoTrackReplica(net=net_cv2))
    assert_same_as_opencv(pairs, name)


@pytest.mark.parametrize("box", [(0.0, 0.0, 5.0, 5.0), (314.0, 236.0, 3.0, 2.0), (150.0, 100.0, 1.0, 1.0)],
                         ids=["corner-5x5", "far-corner-3x2", "1x1"])
def test_tiny_boxes_at_the_border_grow_to_ten_pixels_as_in_opencv(clip, net_cv2, box):
    frames, _ = clip
    pairs = run_both(frames[:12], box, NanoTrackReplica(net=net_cv2))
    assert_same_as_opencv(pairs, f"box {box}", min_frames=11)
    for _, b in pairs:
        assert b.box[2] >= 10 and b.box[3] >= 10
        x, y, w, h = b.info["state"]
        assert 0 <= x + w / 2 <= 320 and 0 <= y + h / 2 <= 240  # the centre is kept in the frame


def test_onnxruntime_search_agrees_with_cv2_dnn(clip, net_cv2):
    frames, box = clip
    ort = NanoTrackReplica()  # the default runtime
    assert ort.net.runtime == "onnxruntime"
    ref = NanoTrackReplica(net=net_cv2)
    pairs = run_both(frames, box, ort)
    ref.init(frames[0], box)
    for k, (f, (a, b)) in enumerate(zip(frames[1:], pairs), start=2):
        r = ref.update(f)
        assert np.abs(np.subtract(b.info["state"], r.info["state"])).max() < 0.05, k
        assert np.abs(np.subtract(a.box, b.box)).max() <= 1.0, k


def test_author_settings_give_other_boxes(clip, net_cv2):
    """OpenCV's settings are not the author's v2 ones (0.49 / 0.15 / 0.385, BGR input): with
    those the replica leaves OpenCV's boxes within a few frames."""
    frames, box = clip
    author = NanoTrackReplica(NanoTrackParams.author_v2(), runtime="cv2")
    pairs = run_both(frames[:10], box, author)
    assert any(a.box != b.box for a, b in pairs)


# --- the crop --------------------------------------------------------------------------------

def reference_subwindow(img, center, n, out):
    """OpenCV's getSubwindow as written: pad the whole frame with its mean colour, then cut."""
    c = (n + 1) // 2
    x0, y0 = int(np.float32(center[0])) - c, int(np.float32(center[1])) - c
    x1, y1 = x0 + n - 1, y0 + n - 1
    H, W = img.shape[:2]
    lp, tp, rp, bp = max(0, -x0), max(0, -y0), max(0, x1 - W + 1), max(0, y1 - H + 1)
    if lp or tp or rp or bp:
        img = cv2.copyMakeBorder(img, tp, bp, lp, rp, cv2.BORDER_CONSTANT, value=cv2.mean(img))
    return cv2.resize(img[y0 + tp:y1 + tp + 1, x0 + lp:x1 + lp + 1], (out, out))


@pytest.mark.parametrize("center,n", [((160.5, 120.2), 103), ((3.7, 5.2), 104), ((318.0, 239.9), 151),
                                      ((-30.0, 20.0), 40), ((500.0, 400.0), 60), ((160.0, 120.0), 600)])
def test_crop_is_opencvs_subwindow(clip, center, n):
    frame = clip[0][0]
    got = crop_square(frame, center, n, 255)
    np.testing.assert_array_equal(got, reference_subwindow(frame, center, n, 255))


# --- synthetic truth: a template pasted at a known place --------------------------------------

def synthetic_search(clip, offset):
    """The clip's car (its first box, 29x23) pasted on a smooth noise background at ``offset``
    from the search centre (160, 120); returns (image, true centre)."""
    frame = clip[0][0]
    x, y, w, h = (int(v) for v in clip[1])
    car = frame[y:y + h, x:x + w]
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 256, (31, 41, 3), dtype=np.uint8)
    bg = (cv2.resize(noise, (320, 240), interpolation=cv2.INTER_CUBIC).astype(np.float32) * 0.3 + 40).astype(np.uint8)
    x0, y0 = 160 + offset[0] - w // 2, 120 + offset[1] - h // 2
    bg[y0:y0 + h, x0:x0 + w] = car
    return bg, (x0 + w / 2, y0 + h / 2)


@pytest.mark.parametrize("offset", [(0, 0), (20, -12), (-25, 18), (-12, 22)])
def test_probability_peaks_where_the_template_was_pasted(clip, net_cv2, offset):
    frames, box = clip
    feats = net_cv2.template(frames[0], box)
    img, true = synthetic_search(clip, offset)
    out = net_cv2.search(img, (160.0, 120.0), box[2:], feats)
    assert out.prob.shape == (16, 16) and 0.0 <= out.prob.min() and out.prob.max() <= 1.0
    i, j = np.unravel_index(np.argmax(out.prob), out.prob.shape)
    col, row = out.image_to_map([true])[0]
    assert abs(j - col) <= 1.0 and abs(i - row) <= 1.0, ((i, j), (row, col))  # within one stride
    assert out.prob_at([true])[0] > 0.9
    # three cells away, on background, the probability is low
    cell = out.geometry.cell_pixels
    away = [(true[0] + 3 * cell, true[1]), (true[0] - 3 * cell, true[1]), (true[0], true[1] + 3 * cell)]
    assert out.prob_at(away).max() < 0.5
    # the box decoded at the peak is the pasted one (29x23) within 20%, centred within 3 px
    bx, by, bw, bh = out.boxes[i, j]
    assert abs(bw - 29) < 0.2 * 29 and abs(bh - 23) < 0.2 * 23, (bw, bh)
    assert np.hypot(bx + bw / 2 - true[0], by + bh / 2 - true[1]) < 3.0
    # NanoTrack's own choice lands there too
    best = out.best()
    assert np.hypot(best.center[0] - true[0], best.center[1] - true[1]) < 3.0


# --- the read-out at points ------------------------------------------------------------------

@pytest.fixture(scope="module")
def search_output(clip, net_cv2):
    frames, box = clip
    out = net_cv2.search(frames[1], (box[0] + box[2] / 2, box[1] + box[3] / 2), box[2:],
                         net_cv2.template(frames[0], box))
    rng = np.random.default_rng(3)
    return replace(out, prob=rng.random((16, 16)).astype(np.float32))  # a map with no symmetry


def test_readout_is_the_map_at_grid_points(search_output):
    out = search_output
    rows, cols = np.mgrid[0:16, 0:16]
    grid = np.stack([cols.ravel(), rows.ravel()], axis=1).astype(float)
    pts = out.map_to_image(grid)
    np.testing.assert_allclose(out.image_to_map(pts), grid, atol=1e-9)
    np.testing.assert_allclose(out.prob_at(pts), out.prob.ravel(), atol=1e-6)
    # the centre cell (8, 8) is the search centre; neighbouring cells are 16 / scale_z apart
    np.testing.assert_allclose(out.map_to_image([[8, 8]])[0], out.geometry.center)
    np.testing.assert_allclose(pts[1] - pts[0], [16 / out.geometry.scale_z, 0.0])


def test_readout_is_bilinear_between_grid_points(search_output):
    out = search_output
    p = out.prob.astype(float)
    q = np.array([[3.25, 7.5], [0.5, 0.0], [14.9, 14.1], [15.0, 15.0]])
    want = []
    for c, r in q:
        c0, r0 = min(int(c), 14), min(int(r), 14)
        fc, fr = c - c0, r - r0
        want.append((p[r0, c0] * (1 - fc) + p[r0, c0 + 1] * fc) * (1 - fr)
                    + (p[r0 + 1, c0] * (1 - fc) + p[r0 + 1, c0 + 1] * fc) * fr)
    np.testing.assert_allclose(out.prob_at(out.map_to_image(q)), want, atol=1e-6)


def test_several_maps_read_at_once_are_each_read_alone():
    """``bilinear`` on a (16, 16, 4) stack gives, map by map, the very numbers of four single reads,
    inside, on the border, outside and at non-finite points (``boxes_at`` reads its four at once)."""
    rng = np.random.default_rng(5)
    maps = rng.random((16, 16, 4)).astype(np.float32)
    q = np.array([[3.25, 7.5], [0.0, 0.0], [15.0, 15.0], [14.9, 0.1], [-0.5, 3.0], [np.nan, 2.0], [7.0, 16.5]])
    together = bilinear(maps, q, np.nan)
    alone = np.stack([bilinear(maps[..., k], q, np.nan) for k in range(4)], axis=1)
    assert together.shape == (7, 4)
    assert np.array_equal(together, alone, equal_nan=True)
    assert np.isnan(together[4:]).all() and np.isfinite(together[:4]).all()


def test_readout_outside_the_map_is_the_fill_value(search_output):
    out = search_output
    q = np.array([[-0.01, 5.0], [5.0, 15.01], [16.0, 16.0], [-3.0, -3.0]])
    pts = out.map_to_image(q)
    assert (out.prob_at(pts) == 0.0).all()
    assert (out.prob_at(pts, outside=-1.0) == -1.0).all()
    assert out.prob_at([[np.nan, 100.0]], outside=0.5)[0] == 0.5


def test_decoded_boxes_are_the_corners_in_image_pixels(search_output):
    out = search_output
    g = out.geometry
    x1, y1, x2, y2 = np.moveaxis(out.corners, -1, 0)
    np.testing.assert_allclose(out.boxes[..., 0], g.center[0] + (x1 - 127) / g.scale_z, atol=1e-3)
    np.testing.assert_allclose(out.boxes[..., 3], (y2 - y1) / g.scale_z, atol=1e-3)
    best = out.best()
    assert out.pscore[best.index] == out.pscore.max()
    assert best.rect == tuple(int(v) for v in best.box)


# --- the files -------------------------------------------------------------------------------

def test_shipped_files_are_the_verified_ones():
    paths = nanotrack_model_paths()
    for role, (name, digest) in MODEL_FILES.items():
        path = getattr(paths, role)
        assert path.parent == shipped_models_dir() and path.name == name
        assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
    notice = (shipped_models_dir() / "NOTICE.md").read_text()
    assert all(d in notice for _, d in MODEL_FILES.values()) and "Apache" in notice
    assert "Apache License" in (shipped_models_dir() / "LICENSE").read_text()


@pytest.fixture
def model_copy(tmp_path) -> Path:
    d = tmp_path / "models"
    d.mkdir()
    for name, _ in MODEL_FILES.values():
        shutil.copy(shipped_models_dir() / name, d / name)
    return d


def one_line(exc: pytest.ExceptionInfo) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and msg
    return msg


def test_missing_model_file(model_copy):
    (model_copy / MODEL_FILES["head"][0]).unlink()
    with pytest.raises(WeightsError) as exc:
        nanotrack_model_paths(model_copy)
    assert "head" in one_line(exc) and "not found" in one_line(exc)
    with pytest.raises(WeightsError):
        NanoTrackNet(models=model_copy, runtime="cv2")


def test_wrong_model_file_even_after_a_good_check(model_copy):
    nanotrack_model_paths(model_copy)  # verified once
    path = model_copy / MODEL_FILES["backbone"][0]
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one byte changed, same size: the new mtime makes it checked again
    path.write_bytes(bytes(data))
    with pytest.raises(WeightsError) as exc:
        nanotrack_model_paths(model_copy)
    assert "backbone" in one_line(exc) and "sha256" in one_line(exc) and str(path) in one_line(exc)
    # a file with the other file's bytes is refused too
    shutil.copy(model_copy / MODEL_FILES["head"][0], path)
    with pytest.raises(WeightsError):
        NanoTrackReplica(models=model_copy)


def test_unknown_runtime():
    with pytest.raises(ConfigError, match="valid: onnxruntime, cv2"):
        NanoTrackNet(runtime="tensorrt")


@pytest.mark.parametrize("center,size", [((10.0, 10.0), (0.0, 5.0)), ((np.nan, 3.0), (5.0, 5.0)),
                                         ((10.0, 10.0), (5.0, -1.0))])
def test_search_refuses_a_target_without_area(clip, net_cv2, center, size):
    frames, box = clip
    feats = net_cv2.template(frames[0], box)
    with pytest.raises(BoxError, match="not finite with w, h > 0"):
        net_cv2.search(frames[1], center, size, feats)
    with pytest.raises(BoxError):
        net_cv2.template(frames[0], (*center, *size))
