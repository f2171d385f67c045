"""The benchmark's sequence: :class:`Sequence`, one target's frames and annotations, whatever the
dataset it came from.

A :class:`Sequence` is a frame source (:class:`caftrack.io.frames.FrameSource`, the contract every
tracking loop reads) of one target's evaluated frames, so ``frames[0]`` is the frame the tracker is
initialised on and ``ground_truth[0]`` its box, plus what a benchmark's rule needs to score it:

* ``attributes``: the target's attribute flags (OTB's IV, OPR, ...);
* ``absent``: one flag per frame, ``True`` where the dataset says the target is not in the frame
  (UAV123's ``NaN`` rows, LaSOT's full occlusion or out of view, GOT-10k's ``absence.label``, VOT's
  empty regions); the frames are tracked through, each benchmark's rule decides how they count;
* ``labels``: the dataset's other per-frame labels by name (GOT-10k's ``cover``, LaSOT's
  ``full_occlusion`` and ``out_of_view``, ...);
* ``regions``: VOT's ground-truth polygons ``(n, 8)`` where the file holds polygons (``ground_truth``
  is then their axis-aligned boxes, as the VOT toolkit gives them to rectangle trackers);
* ``benchmark``: which benchmark's measure scores it (``otb``, ``uav123``, ``lasot``, ``got10k``,
  ``vot``), and ``meta``: the dataset's per-sequence metadata (GOT-10k's ``meta_info.ini``, VOT's
  ``sequence`` file).

Gray JPEGs come out as BGR ``(H, W, 3)`` (``expand_gray``), so every tracker of a benchmark gets
three channels. Ground-truth rows with any value <= 0 (OTB's invalid frames) or NaN are kept; the
scorers decide.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from ...foundation.errors import DatasetError, FrameError
from ...io import otb
from ...io.frames import ImageFolderSource

#: the benchmarks whose measures can score a sequence
BENCHMARKS = ("otb", "uav123", "lasot", "got10k", "vot")


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class Sequence(ImageFolderSource):
    """One tracking target: its frames, 0-based ground truth, attribute flags and per-frame
    annotations (module docstring). Read-only.

    ``Sequence(name, frames, ground_truth, attributes=frozenset(), *, absent=None, labels=None,
    regions=None, benchmark="otb", meta=None)``: ``frames`` are image paths, ``ground_truth`` has one
    row per frame, ``absent`` one flag per frame (default: the rows that are all NaN), every label
    and region array one row per frame (:class:`DatasetError` otherwise).
    """

    frames: tuple[Path, ...]
    ground_truth: np.ndarray  # (len(frames), 4) 0-based; invalid rows (any value <= 0 in the file) kept
    attributes: frozenset[str]
    absent: np.ndarray  # (len(frames),) bool
    labels: Mapping[str, np.ndarray]
    regions: np.ndarray | None  # (len(frames), 2k) polygons, VOT only
    benchmark: str
    meta: Mapping[str, str]

    def __init__(self, name: str, frames: Iterable[str | os.PathLike], ground_truth,
                 attributes: Iterable[str] = frozenset(), *, absent=None,
                 labels: Mapping[str, Any] | None = None, regions=None, benchmark: str = "otb",
                 meta: Mapping[str, str] | None = None) -> None:
        files = tuple(Path(f) for f in frames)
        if not files:
            raise DatasetError(f"sequence {name}: no frames")
        gt = np.array(ground_truth, dtype=float).reshape(-1, 4)
        if len(gt) != len(files):
            raise DatasetError(f"sequence {name}: {len(gt)} ground-truth boxes for {len(files)} frames")
        if benchmark not in BENCHMARKS:
            raise DatasetError(f"sequence {name}: unknown benchmark {benchmark!r}; one of {', '.join(BENCHMARKS)}")
        flags = np.isnan(gt).all(axis=1) if absent is None else np.array(absent, dtype=bool).reshape(-1)
        per_frame = {"absent flags": flags, **{f"{k} labels": np.asarray(v) for k, v in (labels or {}).items()}}
        if regions is not None:
            per_frame["regions"] = np.array(regions, dtype=float).reshape(len(files), -1)
        for what, arr in per_frame.items():
            if len(arr) != len(files):
                raise DatasetError(f"sequence {name}: {len(arr)} {what} for {len(files)} frames")
        super().__init__(files[0].parent, files, name=name, ground_truth=_frozen(gt), expand_gray=True)
        self.frames = self.files
        self.attributes = frozenset(attributes)
        self.absent = _frozen(flags)
        self.labels = {k: _frozen(np.array(v)) for k, v in (labels or {}).items()}
        self.regions = _frozen(per_frame["regions"]) if regions is not None else None
        self.benchmark = benchmark
        self.meta = dict(meta or {})
        self._frozen = True

    def __setattr__(self, key: str, value: Any) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"a Sequence is read-only: cannot set {key}")
        super().__setattr__(key, value)

    def read_frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based) as a BGR ``uint8`` ``(H, W, 3)`` array; gray JPEGs are expanded.

        Raises :class:`FrameError` naming the sequence, the frame and the file when it cannot be
        read or decoded.
        """
        try:
            return super().read_frame(i)
        except FrameError as exc:
            raise FrameError(f"sequence {self.name}: {exc}") from None

    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the frames: the dataset's metadata where it says (GOT-10k's
        ``resolution``, VOT's ``width`` / ``height``), else the first frame's."""
        res = self.meta.get("resolution")
        if res:
            w, h = (int(float(v)) for v in res.strip("()[] ").split(","))
            return w, h
        if "width" in self.meta and "height" in self.meta:
            return int(self.meta["width"]), int(self.meta["height"])
        h, w = self.read_frame(0).shape[:2]
        return w, h

    def __repr__(self) -> str:
        attrs = ",".join(a for a in otb.ATTRIBUTES if a in self.attributes)
        extra = f", {self.benchmark}" if self.benchmark != "otb" else ""
        return f"Sequence({self.name!r}, {len(self)} frames, attributes={attrs or '-'}{extra})"
