"""NanoTrack v2 run by caftrack: its two networks with ``cv2.TrackerNano``'s pre- and post-processing.

NanoTrack (Honglin Chu; a SiamBAN/LightTrack-style Siamese tracker) has two ONNX networks, shipped in
``caftrack/data/models/nanotrack-v2`` (Apache-2.0, ``NOTICE.md`` there): a backbone that maps a
127x127 template crop to a 1x48x8x8 feature map and a 255x255 search crop to 1x48x16x16, and a head
that correlates the two into a 16x16 classification map (2 logits) and a 16x16 box map (distances
to the 4 sides, stride 16). This module runs them and reproduces what OpenCV 5.1's
``cv2.TrackerNano`` does around them, checked frame by frame against it
(``tests/test_nanotrack.py``: the same integer boxes on every frame checked, scores within 1e-6).

**What OpenCV 5.1 does.** Its source, ``modules/video/src/tracking/tracker_nano.cpp``, as read at
several commits of OpenCV's repository, differs in three places (marked "the source" below) from
what the installed 5.1 does; this is what 5.1 does, found by running it against candidate rules
(its boxes and ``getTrackingScore`` are matched exactly by these, by none of the other variants tried):

* state: target centre ``pos = (x + w/2, y + h/2)`` and size ``(w, h)``, float32 throughout;
* crop (``getSubwindow``): a square of ``n`` image pixels whose first pixel is
  ``int(pos) - (n + 1) // 2`` (truncation, integer division), cut from the frame padded with the
  frame's mean colour (``cv2.mean``, ``copyMakeBorder``), resized with ``cv2.resize`` (bilinear) to
  127 or 255; the network gets it as float 0-255 **RGB** (``blobFromImage(swapRB=true)``);
* template: ``n = int(sqrt((w + c(w+h)) (h + c(w+h))))``, context ``c = 0.5``;
* search: ``s = sqrt((w + c(w+h)) (h + c(w+h)))`` (float; the source truncates ``w + h`` to int),
  ``scale_z = 127 / s``, ``n = int(s * 255 / 127)`` in float32 (the source: ``s * (255 / 127)`` with
  integer division, i.e. ``2 s``);
* post-processing: softmax of the 2 logits (foreground = channel 1); grid point of cell (row i,
  col j) at ``(16 (j - 8) + 127, 16 (i - 8) + 127)`` in search-crop pixels; box corners
  ``grid -/+ distances``; scale change penalty ``max(r, 1/r)`` of ``size(box) / size(target * scale_z)``
  with ``size(w, h) = sqrt((w + p)(h + p)), p = (w + h)/2`` (the source divides by ``size(pos)``) and
  ratio change ``max(r, 1/r)`` of ``(w/h)_target / (w/h)_box``; ``penalty = exp(-(rc sc - 1) k)``;
  ``pscore = penalty * prob * (1 - wi) + hanning * wi`` (``cv2.createHanningWindow``); the best cell is
  the first maximum in row-major order; ``lr = penalty * prob * 0.37``; new centre
  ``pos + (box centre - 127) / scale_z``, new size ``lr * box size / scale_z + (1 - lr) * size``;
  centre clipped to ``[0, W] x [0, H]``, size to ``[10, W] x [10, H]``; the reported ``cv::Rect`` is
  ``int()`` of ``(x - w/2, y - h/2, w, h)``; ``getTrackingScore`` is ``pscore`` at the best cell.

The settings OpenCV uses are its own (:class:`NanoTrackParams` defaults: window influence 0.455,
penalty k 0.055, size learning rate 0.37, RGB input), not the v2 values of the author's configuration
(0.49, 0.15, 0.385, BGR input as its PySOT code reads images); :meth:`NanoTrackParams.author_v2` gives
those, for experiments. The box decoding uses OpenCV's mapping between the search crop and the
image (``pos + (u - 127) / scale_z``), while the crop's centre pixel, ``first + (n - 1) / 2``, lies
0 to 1.5 image pixels (0.75 on average) up and left of the target's, ``pos - 0.5`` in pixel-centre
terms: OpenCV's boxes sit that much down and right of the target (``int()`` of the reported rect
takes back about half a pixel). :class:`SearchOutput` keeps OpenCV's mapping for boxes, map
coordinates and read-outs alike, so that they agree with each other and with ``cv2.TrackerNano``.

**Runtime: onnxruntime for the per-frame search, cv2.dnn for the template.** Measured by
``benchmarks/nanotrack_runtime.py`` on this project's 2-core VM (OpenCV 5.1.0, onnxruntime 1.31.1;
medians of 200 runs in ms, the range over three runs while other processes loaded the machine to a
load average of 2.2 to 4.9)::

    threads  stage            cv2.dnn      onnxruntime
    1        backbone 255     2.79-2.99    1.36-1.49
    1        backbone 127     0.80-0.84    n/a (the graph's input is fixed at 255x255)
    1        head             1.02-1.09    0.64-0.71
    1        backbone + head  3.81-4.08    1.99-2.20
    2        backbone + head  4.07-13.6    2.19-7.04  (a second thread gains nothing on this box)

In the replica's tracking step (Car4, 658 frames, one thread, load 2.2): the whole step takes
2.68 ms on onnxruntime (backbone + head 2.30, crop 0.21, decoding 0.11) against 4.43 ms on
``cv2.dnn`` (4.06) and 4.21 ms for ``cv2.TrackerNano`` itself.

onnxruntime runs a search in about half the time of ``cv2.dnn``, so it is the default
(``NanoTrackNet(runtime="onnxruntime", threads=1)``; one thread was the faster here, and a
benchmark worker runs one thread anyway). Its outputs differ from ``cv2.dnn``'s by up to 3e-5, which
moves a box by ~1e-4 px. Over 12 full OTB sequences (5,915 frames; ``benchmarks/nanotrack_vs_opencv.py``) its boxes were
OpenCV's on 8 sequences throughout; on MotorRolling and Suv two frames each came out 1 px off (a
coordinate rounding to the other integer), and on Dog1 (from frame 978) and Woman (from frame 317)
the tracks parted (352 and 243 frames differ, by up to 16 and 13 px; Dog1 AUC .7953 against .7945).
``runtime="cv2"`` runs the search on ``cv2.dnn``, the engine ``cv2.TrackerNano`` itself runs: the
same numbers, hence OpenCV's boxes on all 5,915 frames. The template (once per target) always runs on
``cv2.dnn``: the backbone graph's input is fixed at 1x3x255x255, which ``cv2.dnn`` reshapes for the
127x127 crop and onnxruntime refuses (running it would need an edited copy of the graph).

Frames are ``uint8`` gray ``(H, W)`` / ``(H, W, 1)`` or BGR ``(H, W, 3)``; gray is replicated to three
channels (``cv2.TrackerNano`` fed a 1-channel frame does not refuse it and gives other boxes;
caftrack's ``opencv-nano`` replicates too). Boxes are 0-based ``(x, y, w, h)``.
This module imports nothing of caftrack's but :mod:`caftrack.foundation.errors`.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import cv2
import numpy as np

from ..foundation.errors import BoxError, ConfigError, FrameError, WeightsError

EXEMPLAR_SIZE = 127  #: template crop side (network input)
INSTANCE_SIZE = 255  #: search crop side (network input)
STRIDE = 16  #: search-crop pixels between two cells of the maps
SCORE_SIZE = 16  #: side of the classification and box maps
FEATURE_SHAPE = (1, 48, 8, 8)  #: template features (backbone on a 127x127 crop)
SEARCH_FEATURE_SHAPE = (1, 48, 16, 16)  #: search features (backbone on a 255x255 crop)
#: grid point of column j (row i) in search-crop pixels: 16 (j - 8) + 127, as OpenCV's generateGrids
GRID_OFFSET = INSTANCE_SIZE // 2
GRID_CENTER = SCORE_SIZE // 2

#: the shipped files: role -> (file name, sha256)
MODEL_FILES: dict[str, tuple[str, str]] = {
    "backbone": ("nanotrack_backbone_sim.onnx", "530bdd0cd00f19afab79a863e71ba71e3312395a5dc9151af675082bdaaa2fc4"),
    "head": ("nanotrack_head_sim.onnx", "0d8c0637be849f092cc7236cae02e55c8b9455ebe37ba50601d6115db4247cd9"),
}

_F32 = np.float32
#: a number as the crops take it: a Python float or one of numpy's (float32 keeps cv2's arithmetic)
Real = float | np.floating


class NanoTrackModels(NamedTuple):
    """Paths of the two verified ONNX files."""

    backbone: Path
    head: Path


def shipped_models_dir() -> Path:
    """The folder of the shipped NanoTrack v2 files inside the installed package."""
    return Path(str(resources.files("caftrack") / "data" / "models" / "nanotrack-v2"))


#: files already verified: (resolved path, size, mtime_ns) -> sha256 matched
_VERIFIED: set[tuple[str, int, int]] = set()


def nanotrack_model_paths(folder: str | Path | None = None) -> NanoTrackModels:
    """The backbone and head ONNX files in ``folder`` (default: the shipped ones), each checked
    against its SHA-256 in :data:`MODEL_FILES` the first time it is seen (again if its size or
    modification time changes). A missing, unreadable or different file raises
    :class:`~caftrack.foundation.errors.WeightsError` with one line naming it."""
    base = Path(folder) if folder is not None else shipped_models_dir()
    out = {}
    for role, (name, digest) in MODEL_FILES.items():
        path = base / name
        try:
            st = path.stat()
        except OSError:
            raise WeightsError(f"NanoTrack {role} file {path} not found") from None
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
        if key not in _VERIFIED:
            try:
                got = hashlib.sha256(path.read_bytes()).hexdigest()
            except OSError as exc:
                raise WeightsError(f"NanoTrack {role} file {path} cannot be read: {exc.strerror or exc}") from None
            if got != digest:
                raise WeightsError(f"NanoTrack {role} file {path} has sha256 {got[:16]}..., expected {digest[:16]}... "
                                   f"(not the NanoTrack v2 file caftrack ships)")
            _VERIFIED.add(key)
        out[role] = path
    return NanoTrackModels(**out)


@dataclass(frozen=True)
class NanoTrackParams:
    """The tracking settings. Defaults are ``cv2.TrackerNano``'s (OpenCV 5.1)."""

    window_influence: float = 0.455
    penalty_k: float = 0.055
    #: size learning rate: lr = penalty * prob * size_lr at the best cell
    size_lr: float = 0.37
    context_amount: float = 0.5
    #: feed the network RGB (OpenCV's ``swapRB=true``); False feeds BGR
    swap_rb: bool = True
    #: the smallest width and height a tracked box may take (image pixels)
    min_size: float = 10.0

    @classmethod
    def author_v2(cls) -> NanoTrackParams:
        """The v2 settings of the author's configuration (window influence 0.49, penalty k 0.15,
        size lr 0.385; BGR input as its PySOT code reads frames). OpenCV's crop rules are kept."""
        return cls(window_influence=0.49, penalty_k=0.15, size_lr=0.385, swap_rb=False)


def as_bgr(frame: np.ndarray) -> np.ndarray:
    """``frame`` as a contiguous ``uint8`` ``(H, W, 3)`` array; gray is replicated to three channels."""
    img = np.asarray(frame)
    if img.dtype != np.uint8:
        raise FrameError(f"frames must be uint8, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.ndim == 3 and img.shape[2] == 3:
        return np.ascontiguousarray(img)
    raise FrameError(f"frames must be (H, W) gray or (H, W, 3) BGR, got shape {img.shape}")


def crop_square(frame: np.ndarray, center: tuple[Real, Real], crop_size: int, out_size: int,
                fill: tuple[float, ...] | None = None) -> np.ndarray:
    """OpenCV's ``getSubwindow``: the ``crop_size`` x ``crop_size`` square whose first pixel is
    ``int(center) - (crop_size + 1) // 2``, parts outside the frame filled with ``fill`` (default:
    the frame's mean colour, ``cv2.mean``), resized to ``out_size`` (``cv2.resize``, bilinear).
    ``frame`` is BGR ``(H, W, 3)``; the result is ``uint8`` ``(out_size, out_size, 3)``."""
    n = int(crop_size)
    if n < 1:
        raise FrameError(f"crop size {crop_size} is not positive")
    H, W = frame.shape[:2]
    c = (n + 1) // 2
    x0 = int(_F32(center[0])) - c
    y0 = int(_F32(center[1])) - c
    x1, y1 = x0 + n, y0 + n  # one past the last pixel
    left, top = max(0, -x0), max(0, -y0)
    right, bottom = max(0, x1 - W), max(0, y1 - H)
    patch: np.ndarray
    if left or top or right or bottom:
        if fill is None:
            fill = cv2.mean(frame)
        inner = frame[min(max(0, y0), H):min(max(0, y1), H), min(max(0, x0), W):min(max(0, x1), W)]
        if inner.size == 0:  # the square lies wholly outside the frame: all fill
            px = np.array([fill[:3]], dtype=np.float64).reshape(1, 1, 3)
            patch = np.broadcast_to(np.clip(np.rint(px), 0, 255).astype(np.uint8), (n, n, 3)).copy()
        else:
            patch = cv2.copyMakeBorder(inner, top, bottom, left, right, cv2.BORDER_CONSTANT, value=fill)
    else:
        patch = frame[y0:y1, x0:x1]
    return cv2.resize(patch, (out_size, out_size))


@dataclass(frozen=True)
class CropGeometry:
    """Where a search crop came from and OpenCV's mapping between it and the image.

    A search-crop pixel ``u`` (0..254) is the image point ``center + (u - 127) / scale_z``; a map
    cell ``(row i, col j)`` is the crop pixel ``(16 (j - 8) + 127, 16 (i - 8) + 127)``, hence the
    image point ``center + 16 ((j, i) - 8) / scale_z``.
    """

    center: tuple[float, float]  #: the target centre the crop was cut around (image pixels)
    target_size: tuple[float, float]  #: the target (w, h) the crop was sized for (image pixels)
    scale_z: float  #: search-crop pixels per image pixel, 127 / s
    crop_size: int  #: side of the square cut from the image (image pixels)
    origin: tuple[int, int]  #: image coordinates of the square's first pixel (negative: padded)
    frame_size: tuple[int, int]  #: (W, H) of the frame

    @property
    def cell_pixels(self) -> float:
        """Image pixels between two neighbouring cells of the maps (``16 / scale_z``)."""
        return STRIDE / self.scale_z

    def image_to_map(self, points: np.ndarray) -> np.ndarray:
        """Image points ``(N, 2)`` (x, y) -> map coordinates ``(N, 2)`` (col, row), fractional."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        c = np.asarray(self.center, dtype=np.float64)
        return GRID_CENTER + (p - c) * (self.scale_z / STRIDE)

    def map_to_image(self, coords: np.ndarray) -> np.ndarray:
        """Map coordinates ``(N, 2)`` (col, row) -> image points ``(N, 2)`` (x, y)."""
        q = np.asarray(coords, dtype=np.float64).reshape(-1, 2)
        return np.asarray(self.center, dtype=np.float64) + (q - GRID_CENTER) * (STRIDE / self.scale_z)


@dataclass(frozen=True)
class NanoTrackBox:
    """NanoTrack's own choice on one search: what ``cv2.TrackerNano.update`` returns and keeps."""

    box: tuple[float, float, float, float]  #: (x, y, w, h) 0-based float, the new state as a box
    center: tuple[float, float]  #: new target centre (float32 values, clipped to the frame)
    size: tuple[float, float]  #: new target (w, h) (float32 values, clipped to [10, W] x [10, H])
    rect: tuple[int, int, int, int]  #: the integer ``cv::Rect`` OpenCV reports
    score: float  #: penalised, windowed score at the best cell (``getTrackingScore``)
    prob: float  #: foreground probability at the best cell
    penalty: float  #: scale/ratio change penalty at the best cell
    lr: float  #: size learning rate used (penalty * prob * size_lr)
    index: tuple[int, int]  #: (row, col) of the best cell


@dataclass(frozen=True)
class SearchOutput:
    """The networks' answer on one search crop, decoded as OpenCV decodes it.

    ``prob[i, j]`` is the foreground probability (softmax) of cell row i, col j, in [0, 1];
    ``boxes[i, j]`` that cell's regressed box, 0-based ``(x, y, w, h)`` in image pixels;
    ``corners`` the same boxes as ``(x1, y1, x2, y2)`` in search-crop pixels (float32, OpenCV's
    numbers); ``penalty`` and ``pscore`` the scale/ratio penalty and the windowed score per cell.
    ``seconds`` holds the time of each stage (``crop``, ``backbone``, ``head``, ``post``).
    """

    prob: np.ndarray
    boxes: np.ndarray
    corners: np.ndarray
    penalty: np.ndarray
    pscore: np.ndarray
    geometry: CropGeometry
    params: NanoTrackParams
    logits: np.ndarray = field(repr=False)
    seconds: dict[str, float] = field(default_factory=dict, repr=False)

    @cached_property
    def margin(self) -> np.ndarray:
        """The classification logits' margin per cell, foreground minus background ``(16, 16)``
        (the probability is its sigmoid; unlike the probability it does not saturate)."""
        return self.logits[1] - self.logits[0]

    def image_to_map(self, points: np.ndarray) -> np.ndarray:
        """Image points ``(N, 2)`` -> map coordinates ``(N, 2)`` (col, row); see :class:`CropGeometry`."""
        return self.geometry.image_to_map(points)

    def map_to_image(self, coords: np.ndarray) -> np.ndarray:
        """Map coordinates ``(N, 2)`` (col, row) -> image points ``(N, 2)``."""
        return self.geometry.map_to_image(coords)

    def prob_at(self, points: np.ndarray, outside: float = 0.0) -> np.ndarray:
        """Foreground probability at image points ``(N, 2)``: bilinear between the four nearest
        cells; at a cell's grid point exactly that cell's value. Points whose map coordinates lie
        outside ``[0, 15] x [0, 15]`` (beyond the outermost grid points) get ``outside``."""
        return bilinear(self.prob, self.image_to_map(points), outside)

    def boxes_at(self, points: np.ndarray) -> np.ndarray:
        """The regressed box ``(N, 4)`` (x, y, w, h, image pixels) at image points ``(N, 2)``: the
        cells' boxes, bilinear between the four nearest; NaN outside the map."""
        return bilinear(self.boxes, self.image_to_map(points), np.nan)

    def best(self) -> NanoTrackBox:
        """The best cell and the state update, exactly as ``cv2.TrackerNano.update``."""
        i, j = np.unravel_index(int(np.argmax(self.pscore)), self.pscore.shape)
        g = self.geometry
        p = self.params
        x1, y1, x2, y2 = (self.corners[i, j, k] for k in range(4))
        scale_z = _F32(g.scale_z)
        pred_xs = (x1 + x2) / _F32(2)
        pred_ys = (y1 + y2) / _F32(2)
        pred_w = (x2 - x1) / scale_z
        pred_h = (y2 - y1) / scale_z
        diff_x = (pred_xs - _F32(GRID_OFFSET)) / scale_z
        diff_y = (pred_ys - _F32(GRID_OFFSET)) / scale_z
        # OpenCV scales the size into the crop and back: keep that rounding
        tw = (_F32(g.target_size[0]) * scale_z) / scale_z
        th = (_F32(g.target_size[1]) * scale_z) / scale_z
        pen = self.penalty[i, j]
        prob = self.prob[i, j]
        lr = pen * prob * _F32(p.size_lr)
        res_x = _F32(g.center[0]) + diff_x
        res_y = _F32(g.center[1]) + diff_y
        res_w = pred_w * lr + (_F32(1) - lr) * tw
        res_h = pred_h * lr + (_F32(1) - lr) * th
        W, H = (_F32(v) for v in g.frame_size)
        lo = _F32(p.min_size)
        res_x = max(_F32(0), min(W, res_x))
        res_y = max(_F32(0), min(H, res_y))
        res_w = max(lo, min(W, res_w))
        res_h = max(lo, min(H, res_h))
        left = res_x - res_w / _F32(2)
        top = res_y - res_h / _F32(2)
        return NanoTrackBox(
            box=(float(left), float(top), float(res_w), float(res_h)),
            center=(float(res_x), float(res_y)),
            size=(float(res_w), float(res_h)),
            rect=(int(left), int(top), int(res_w), int(res_h)),
            score=float(self.pscore[i, j]),
            prob=float(prob),
            penalty=float(pen),
            lr=float(lr),
            index=(int(i), int(j)),
        )


def bilinear(grid: np.ndarray, coords: np.ndarray, outside: float = 0.0) -> np.ndarray:
    """``grid`` (R, C), or (R, C, K) for K maps at once, read at fractional ``coords`` (N, 2) =
    (col, row): bilinear inside ``[0, C-1] x [0, R-1]``, ``outside`` elsewhere (and for non-finite
    coordinates); (N,) or (N, K) values, each map's the same numbers as read alone."""
    g = np.asarray(grid, dtype=np.float64)
    q = np.asarray(coords, dtype=np.float64).reshape(-1, 2)
    rows, cols = g.shape[:2]
    x, y = q[:, 0], q[:, 1]
    inside = np.isfinite(x) & np.isfinite(y) & (x >= 0) & (x <= cols - 1) & (y >= 0) & (y <= rows - 1)
    out = np.full((len(q), *g.shape[2:]), float(outside))
    if inside.any():
        xi, yi = x[inside], y[inside]
        x0 = np.minimum(np.floor(xi).astype(np.intp), cols - 2)
        y0 = np.minimum(np.floor(yi).astype(np.intp), rows - 2)
        fx, fy = xi - x0, yi - y0
        if g.ndim == 3:  # one weight per point, broadcast over the maps
            fx, fy = fx[:, None], fy[:, None]
        top = g[y0, x0] * (1 - fx) + g[y0, x0 + 1] * fx
        bot = g[y0 + 1, x0] * (1 - fx) + g[y0 + 1, x0 + 1] * fx
        out[inside] = top * (1 - fy) + bot * fy
    return out


def template_crop_size(w: Real, h: Real, context: float = 0.5) -> int:
    """Side of the template square for a ``w`` x ``h`` target, OpenCV's ``int(sqrt(...))`` in float32."""
    w32, h32 = _F32(w), _F32(h)
    s = w32 + h32
    return int(np.sqrt((w32 + _F32(context) * s) * (h32 + _F32(context) * s)))


def search_scale(w: Real, h: Real, context: float = 0.5) -> tuple[float, float, int]:
    """``(s, scale_z, crop_size)`` for a search around a ``w`` x ``h`` target (float32 as OpenCV):
    ``s = sqrt((w + c(w+h))(h + c(w+h)))``, ``scale_z = 127 / s``, ``crop_size = int(s * 255 / 127)``."""
    w32, h32 = _F32(w), _F32(h)
    total = w32 + h32
    s = np.sqrt((w32 + _F32(context) * total) * (h32 + _F32(context) * total))
    scale_z = _F32(EXEMPLAR_SIZE) / s
    crop = int(s * _F32(INSTANCE_SIZE) / _F32(EXEMPLAR_SIZE))
    return float(s), float(scale_z), crop


def _size_measure(w: np.ndarray | np.float32, h: np.ndarray | np.float32) -> Any:
    pad = (w + h) * _F32(0.5)
    return np.sqrt((w + pad) * (h + pad))


def _change(r: np.ndarray) -> np.ndarray:
    return np.maximum(r, _F32(1) / r)


#: runtimes for the per-frame search (the template always runs on cv2.dnn, see the module docstring)
RUNTIMES = ("onnxruntime", "cv2")


class NanoTrackNet:
    """NanoTrack v2's two networks, loaded once, and OpenCV's crops and decoding.

    ``template(frame, box)`` gives the template features, ``search(frame, center, target_size,
    features)`` a :class:`SearchOutput` whose :meth:`~SearchOutput.best` is ``cv2.TrackerNano``'s
    box. ``models`` is a folder with the two files (default: the shipped ones, checked by SHA-256).
    ``runtime`` runs the search: ``"onnxruntime"`` (default, the faster) or ``"cv2"`` (``cv2.dnn``,
    the engine of ``cv2.TrackerNano``: the same numbers to the last bit); ``threads`` is
    onnxruntime's intra-op thread count (``cv2.dnn`` uses ``cv2.setNumThreads``'s). The template
    always runs on ``cv2.dnn``: the backbone graph's input is fixed at 1x3x255x255, which
    ``cv2.dnn`` reshapes for a 127x127 crop and onnxruntime refuses.
    """

    def __init__(self, params: NanoTrackParams | None = None, models: str | Path | None = None,
                 runtime: str = "onnxruntime", threads: int = 1) -> None:
        if runtime not in RUNTIMES:
            raise ConfigError(f"NanoTrack runtime {runtime!r} unknown; valid: {', '.join(RUNTIMES)}")
        if int(threads) < 1:
            raise ConfigError(f"NanoTrack threads must be >= 1, got {threads}")
        self.params = params or NanoTrackParams()
        self.runtime = runtime
        self.threads = int(threads)
        paths = nanotrack_model_paths(models)
        self.models = paths
        self.backbone = _read_net(paths.backbone, "backbone")
        self.head = _read_net(paths.head, "head")
        self._ort: tuple[Any, Any] | None = None
        if runtime == "onnxruntime":
            self._ort = (_ort_session(paths.backbone, "backbone", self.threads),
                         _ort_session(paths.head, "head", self.threads))
        self.window = cv2.createHanningWindow((SCORE_SIZE, SCORE_SIZE), cv2.CV_32F)
        g = (np.arange(SCORE_SIZE, dtype=_F32) - _F32(GRID_CENTER)) * _F32(STRIDE) + _F32(GRID_OFFSET)
        self.grid_x = np.tile(g, (SCORE_SIZE, 1))
        self.grid_y = np.ascontiguousarray(self.grid_x.T)

    @property
    def thread_safe(self) -> bool:
        """Whether :meth:`search` may run from several threads at once: onnxruntime's sessions
        may, cv2.dnn's nets (``runtime="cv2"``; they hold their input between calls) may not."""
        return self._ort is not None

    # -- networks ------------------------------------------------------------------------------
    def blob(self, crop: np.ndarray) -> np.ndarray:
        """A ``uint8`` BGR crop as the network's input: float32 ``(1, 3, n, n)``, 0-255, RGB when
        ``params.swap_rb`` (``cv2.dnn.blobFromImage(crop, swapRB=...)``)."""
        img = crop[:, :, ::-1] if self.params.swap_rb else crop
        return np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32)

    def features(self, crop: np.ndarray) -> np.ndarray:
        """Backbone features of a ``uint8`` BGR crop: 255x255 -> ``(1, 48, 16, 16)`` on the search
        runtime, any other side (127x127 -> ``(1, 48, 8, 8)``) on ``cv2.dnn``."""
        blob = self.blob(crop)
        if self._ort is not None and crop.shape[:2] == (INSTANCE_SIZE, INSTANCE_SIZE):
            return np.asarray(self._ort[0].run(None, {"input": blob})[0], dtype=np.float32)
        self.backbone.setInput(blob)
        return np.array(self.backbone.forward(), dtype=np.float32, copy=True)

    def head_maps(self, template: np.ndarray, search: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The head on template and search features: logits ``(2, 16, 16)``, distances ``(4, 16, 16)``."""
        z = np.ascontiguousarray(template, dtype=np.float32)
        x = np.ascontiguousarray(search, dtype=np.float32)
        if self._ort is not None:
            cls, reg = self._ort[1].run(["output1", "output2"], {"input1": z, "input2": x})
        else:
            self.head.setInput(z, "input1")
            self.head.setInput(x, "input2")
            cls, reg = self.head.forward(["output1", "output2"])
        return (np.asarray(cls, dtype=np.float32).reshape(2, SCORE_SIZE, SCORE_SIZE),
                np.asarray(reg, dtype=np.float32).reshape(4, SCORE_SIZE, SCORE_SIZE))

    # -- the two steps -------------------------------------------------------------------------
    def template(self, frame: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
        """Template features ``(1, 48, 8, 8)`` of the target ``box`` (0-based x, y, w, h) in ``frame``:
        the context square around the box centre, resized to 127 (``cv2.TrackerNano.init``)."""
        img = as_bgr(frame)
        x, y, w, h = (_F32(v) for v in box)
        if not (np.isfinite([x, y, w, h]).all() and w > 0 and h > 0):
            raise BoxError(f"template box {tuple(float(v) for v in box)} is not finite with w, h > 0")
        center = (x + w * _F32(0.5), y + h * _F32(0.5))
        n = template_crop_size(w, h, self.params.context_amount)
        return self.features(crop_square(img, center, max(n, 1), EXEMPLAR_SIZE))

    def search(self, frame: np.ndarray, center: tuple[float, float], target_size: tuple[float, float],
               template: np.ndarray) -> SearchOutput:
        """Search ``frame`` around ``center`` for a target of ``target_size`` (w, h) (image pixels,
        the tracker's current state) with ``template`` features: the 255x255 crop of side
        ``int(s * 255 / 127)``, the two networks and OpenCV's decoding (:class:`SearchOutput`)."""
        t0 = time.perf_counter()
        img = as_bgr(frame)
        p = self.params
        cx, cy = _F32(center[0]), _F32(center[1])
        tw, th = _F32(target_size[0]), _F32(target_size[1])
        if not (np.isfinite([cx, cy, tw, th]).all() and tw > 0 and th > 0):
            raise BoxError(f"search around centre {(float(cx), float(cy))} for size {(float(tw), float(th))}: "
                           "not finite with w, h > 0")
        _, scale, n = search_scale(tw, th, p.context_amount)
        crop = crop_square(img, (cx, cy), max(n, 1), INSTANCE_SIZE)
        t1 = time.perf_counter()
        xf = self.features(crop)
        t2 = time.perf_counter()
        cls, reg = self.head_maps(template, xf)
        t3 = time.perf_counter()
        # softmax over the two channels (OpenCV: subtract the max, exp, divide by the sum)
        m = np.maximum(cls[1], cls[0])
        e = np.exp(cls - m)
        prob = (e[1] / (e[0] + e[1])).astype(_F32)
        x1 = self.grid_x - reg[0]
        y1 = self.grid_y - reg[1]
        x2 = self.grid_x + reg[2]
        y2 = self.grid_y + reg[3]
        scale_z = _F32(scale)
        sw, sh = tw * scale_z, th * scale_z  # the target in search-crop pixels
        bw, bh = x2 - x1, y2 - y1
        sc = _change(_size_measure(bw, bh) / _size_measure(sw, sh))
        rc = _change((sw / sh) / (bw / bh))
        penalty = np.exp((rc * sc - _F32(1)) * _F32(p.penalty_k) * _F32(-1)).astype(_F32)
        wi = _F32(p.window_influence)
        pscore = (penalty * prob * (_F32(1) - wi) + self.window * wi).astype(_F32)
        corners = np.stack([x1, y1, x2, y2], axis=-1).astype(_F32)
        boxes = np.stack([cx + (x1 - _F32(GRID_OFFSET)) / scale_z, cy + (y1 - _F32(GRID_OFFSET)) / scale_z,
                          bw / scale_z, bh / scale_z], axis=-1).astype(_F32)
        c = (n + 1) // 2
        geometry = CropGeometry(center=(float(cx), float(cy)), target_size=(float(tw), float(th)),
                                scale_z=float(scale_z), crop_size=int(n),
                                origin=(int(cx) - c, int(cy) - c), frame_size=(img.shape[1], img.shape[0]))
        t4 = time.perf_counter()
        return SearchOutput(prob=prob, boxes=boxes, corners=corners, penalty=penalty, pscore=pscore,
                            geometry=geometry, params=p, logits=cls,
                            seconds={"crop": t1 - t0, "backbone": t2 - t1, "head": t3 - t2, "post": t4 - t3})


@dataclass
class NanoTrackState:
    """NanoTrack's tracking state as ``cv2.TrackerNano`` keeps it: the target's centre (x + w/2,
    y + h/2) and size (w, h), float32 values. :meth:`step` is ``cv2.TrackerNano.update``'s."""

    center: tuple[float, float]
    size: tuple[float, float]

    @classmethod
    def of_box(cls, box: tuple[float, float, float, float]) -> NanoTrackState:
        """The state of a 0-based ``(x, y, w, h)`` box (``cv2.TrackerNano.init``)."""
        x, y, w, h = (_F32(v) for v in box)
        return cls((float(x + w * _F32(0.5)), float(y + h * _F32(0.5))), (float(w), float(h)))

    def step(self, net: NanoTrackNet, frame: np.ndarray,
             template: np.ndarray) -> tuple[SearchOutput, NanoTrackBox]:
        """One tracking step: ``net``'s search around the state, the state moved to its best cell's box."""
        out = net.search(frame, self.center, self.size, template)
        best = out.best()
        self.center, self.size = best.center, best.size
        return out, best


def _ort_session(path: Path, role: str, threads: int) -> Any:
    try:
        import onnxruntime as ort
    except ImportError:
        raise ConfigError("NanoTrack runtime 'onnxruntime' needs the onnxruntime package "
                          "(pip install onnxruntime); runtime='cv2' runs without it") from None
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.log_severity_level = 3  # errors only
    try:
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WeightsError(f"NanoTrack {role} file {path} cannot be loaded by onnxruntime: {msg}") from None


def _read_net(path: Path, role: str) -> Any:
    try:
        net = cv2.dnn.readNet(str(path))
    except cv2.error as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
        raise WeightsError(f"NanoTrack {role} file {path} cannot be loaded by cv2.dnn: {msg}") from None
    if net.empty():
        raise WeightsError(f"NanoTrack {role} file {path} gives an empty network")
    return net


__all__ = [
    "CropGeometry", "EXEMPLAR_SIZE", "INSTANCE_SIZE", "MODEL_FILES", "NanoTrackBox", "NanoTrackModels",
    "NanoTrackNet", "NanoTrackParams", "NanoTrackState", "RUNTIMES", "SCORE_SIZE", "STRIDE", "SearchOutput",
    "as_bgr", "bilinear", "crop_square", "nanotrack_model_paths", "search_scale", "shipped_models_dir",
    "template_crop_size",
]
