"""The one tracking loop, behind ``caftrack track``, every ``caftrack bench`` job
(:func:`caftrack.bench.runner.run_job`) and ``examples/demo.py``.

:func:`run_tracker` drives any :class:`caftrack.foundation.interface.Tracker` over any
:class:`~caftrack.io.frames.FrameSource` (an image folder, a video, a benchmark
:class:`~caftrack.bench.datasets.Sequence`) and writes, as asked: the OTB results file (1-based,
as :mod:`caftrack.io.results` formats it), the per-frame CSV log (0-based,
:mod:`caftrack.io.track_log`) and an annotated video (:mod:`caftrack.io.video`). Frames are
``uint8`` gray or **BGR**; boxes are 0-based ``(x, y, w, h)``.

Every output path is checked before anything is opened (no two outputs, and no output and the
source video, may be one file: :func:`~caftrack.foundation.atomic.check_distinct`) and then opened before
the first frame: an unwritable one fails at once. Boxes and log rows are written frame by frame
(:class:`~caftrack.foundation.atomic.PartialFile`: ``.<name>.partial`` beside the target, flushed), the video
into ``.<name>.partial<suffix>`` (:class:`~caftrack.io.video.AnnotatedVideoWriter`), and all are
moved onto their targets when the run ends, if it tracked a frame: an existing output is
replaced only by a run that tracked at least one frame, and a killed run leaves it as it was.
Errors before the first frame is tracked (empty source, bad box, wrong weights) are raised at
once and nothing is written. A :class:`~caftrack.foundation.errors.CaftrackError` in the middle (a corrupt
or truncated image, a frame of another size) stops the run cleanly: everything tracked so far is
written and the video closed, and the error is returned in :attr:`RunResult.error` for the
caller to report.

A *live* source (a camera or a stream, :mod:`caftrack.io.camera`) drops the frames the tracker had
no time for: the log then has a ``dropped`` column, and :attr:`RunResult.dropped` and the summary
line say how many. A ``view`` (the ``--show`` window, :mod:`caftrack.io.live_view`) is shown every
tracked frame (:class:`Shown`) and can end the run (the window closed): it then ends as if the
source had, everything tracked written.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from ..foundation.atomic import PartialFile, check_distinct
from ..foundation.boxes import Box, iou_many, valid_ground_truth, validate_box
from ..foundation.errors import BoxError, CaftrackError, FrameError, OutputError
from ..foundation.interface import Tracker
from .frames import FrameSource
from .results import format_box_line
from .track_log import LogRow, format_log_line, header_line, row_from_result
from .video import AnnotatedVideoWriter


@dataclass(frozen=True)
class Shown:
    """What a ``view`` of :func:`run_tracker` gets for each tracked frame."""

    frame: np.ndarray
    row: LogRow
    #: the tracker's answer: target in this frame? (``None``: the tracker does not say)
    present: bool | None
    gt_box: tuple[float, ...] | None
    #: a live source's frames dropped so far; ``None`` for files and folders
    dropped: int | None


@dataclass
class RunResult:
    """What a run produced. ``rows[i]`` is frame ``i + 1``; ``boxes`` are 0-based."""

    name: str
    rows: list[LogRow] = field(default_factory=list)
    ground_truth: np.ndarray | None = None
    error: CaftrackError | None = None
    wall_seconds: float = 0.0
    outputs: dict[str, Path] = field(default_factory=dict)
    #: the tracker's classifier names: the fusion-weight columns of its log
    classifier_names: tuple[str, ...] = ()
    #: settings the tracker resolved for this machine (``Tracker.settings_in_force``), e.g.
    #: ``{"autoencoder.precision": "float32"}`` where the preset says "auto"
    settings: dict[str, str] = field(default_factory=dict)
    #: whether the source was live (a camera or stream: frames dropped rather than fallen behind)
    live: bool = False
    #: the live source's frames dropped (never tracked) after the first frame
    dropped: int = 0
    #: the ``view`` ended the run (its window was closed) after the last row
    stopped_by_view: bool = False

    @property
    def has_fusion_weights(self) -> bool:
        """Whether the tracker reported a fusion weight (``info["weight_<name>"]``) on some frame."""
        return any(not math.isnan(w) for r in self.rows for w in r.weights.values())

    @property
    def n_frames(self) -> int:
        return len(self.rows)

    @property
    def boxes(self) -> np.ndarray:
        """``(n, 4)`` 0-based boxes, one per tracked frame (frame 1 = the initial box)."""
        return np.asarray([r.box for r in self.rows], float).reshape(-1, 4)

    @property
    def seconds(self) -> np.ndarray:
        return np.asarray([r.seconds for r in self.rows], float)

    @property
    def mean_fps(self) -> float:
        """Frames per second of tracker time (``init`` + every ``update``; reading, drawing and
        writing excluded), over all tracked frames."""
        total = float(np.nansum(self.seconds))
        return self.n_frames / total if total > 0 else float("nan")

    @property
    def init_seconds(self) -> float:
        """Seconds of the tracker's ``init`` (the first frame: first-frame training included)."""
        return float(self.seconds[0]) if self.rows else float("nan")

    @property
    def update_fps(self) -> float:
        """Frames per second over the frames after the first (every ``update``, fine-tuning and
        recovery frames included; the ``init`` left out: :attr:`init_seconds`)."""
        total = float(np.nansum(self.seconds[1:]))
        return (self.n_frames - 1) / total if total > 0 else float("nan")

    def ious(self) -> np.ndarray | None:
        """Per-frame IoU with the ground truth (OTB inclusive-pixel rule), ``nan`` where the
        ground-truth row is invalid (:func:`caftrack.foundation.boxes.valid_ground_truth`, the scorer's rule:
        any value of the 1-based row <= 0 or NaN); ``None`` without ground truth."""
        if self.ground_truth is None:
            return None
        n = min(self.n_frames, len(self.ground_truth))
        gt = np.asarray(self.ground_truth[:n], float)
        out = iou_many(self.boxes[:n], gt)
        return np.where(valid_ground_truth(gt), out, np.nan)

    @property
    def mean_iou(self) -> float | None:
        """Mean IoU over the frames with a valid ground-truth box (``None`` without ground truth)."""
        v = self.ious()
        if v is None:
            return None
        v = v[np.isfinite(v)]
        return float(v.mean()) if len(v) else float("nan")

    def summary(self) -> str:
        """One line: name, frames tracked, the ``init``'s time apart from the frame rate of the
        frames after it, the settings resolved for this machine, mean IoU if the ground truth is known."""
        parts = [f"{self.name}: {self.n_frames} frames", f"init {1e3 * self.init_seconds:.0f} ms"]
        if self.n_frames > 1:
            parts.append(f"{self.update_fps:.1f} frames/s after it")
        parts += [f"{k}={v}" for k, v in self.settings.items()]
        miou = self.mean_iou
        if miou is not None:
            parts.append(f"mean IoU {miou:.3f}")
        if self.live:
            parts.append(f"{self.dropped} camera frames dropped")
        if self.stopped_by_view:
            parts.append("window closed")
        if self.error is not None:
            parts.append(f"stopped early after frame {self.n_frames}")
        return ", ".join(parts)


def _open_outputs(results_path, log_path, names, live: bool = False, present: bool = False) -> dict[str, PartialFile]:
    """The streaming outputs, opened now: an unwritable path raises :class:`OutputError` here."""
    outputs: dict[str, PartialFile] = {}
    try:
        if results_path is not None:
            outputs["results"] = PartialFile(results_path, "results file")
        if log_path is not None:
            outputs["log"] = PartialFile(log_path, "log", header=header_line(names, live, present))
    except BaseException:
        for f in outputs.values():
            f.abort()
        raise
    return outputs


def _inputs(source: FrameSource) -> dict[str, Path]:
    """The files ``source`` reads (its video, or its image files, and its annotation files), which
    no output may overwrite; none for a camera or stream)."""
    if getattr(source, "target", None) is not None:
        return {}
    out = {f"source's annotation {Path(f).name}": Path(f) for f in getattr(source, "annotation_files", ())}
    files = getattr(source, "files", None)
    if files is not None:
        return {**out, **{f"source's frame {i + 1}": Path(f) for i, f in enumerate(files)}}
    return {**out, **({"source video": source.path} if source.path.is_file() else {})}


def run_tracker(
    tracker: Tracker,
    source: FrameSource,
    box: Sequence[float] | None = None,
    *,
    max_frames: int | None = None,
    results_path: str | Path | None = None,
    log_path: str | Path | None = None,
    video_path: str | Path | None = None,
    progress: bool = True,
    keep_partial: bool = False,
    view: Callable[[Shown], bool] | None = None,
) -> RunResult:
    """Track ``source`` from ``box`` (0-based; ``None`` = the source's first ground-truth box).

    Every output given a path is opened before the first frame is read (the results file and
    the log) or tracked (the video), so an unwritable path fails at once with an
    :class:`~caftrack.foundation.errors.OutputError` and nothing is tracked. Boxes and log rows are written
    as the run goes into ``.<name>.partial`` beside each target (flushed every frame: a killed
    run leaves them there) and moved onto the target when the run ends, also after a mid-run
    error or an unexpected exception (which is re-raised); if nothing was tracked they are
    removed and existing targets are left alone. With ``keep_partial`` the partial files are
    closed and left where they are, for a caller that stores the results itself (a benchmark job:
    its client writes the files and removes the partial one). ``progress`` shows a tqdm bar with frames/s on
    a terminal (it stays silent when stderr is not a TTY). Returns a :class:`RunResult`; a
    mid-run :class:`CaftrackError` (or a failure to move an output onto its target, whose lines
    then stay in the partial file) is in ``.error``. ``view`` is called with a :class:`Shown` after
    each tracked frame is written; when it returns false the run ends there, as if the source had.
    """
    from tqdm import tqdm

    from_truth = box is None
    if box is None:
        if source.init_box is None:
            raise BoxError(f"no initial box: give --box x,y,w,h (source {source.name} has no ground truth)")
        box = source.init_box
    live = bool(getattr(source, "live", False))
    result = RunResult(name=source.name, ground_truth=source.ground_truth, live=live)
    check_distinct({"results file": results_path, "log": log_path, "video": video_path}, _inputs(source))
    names = tuple(getattr(tracker, "classifier_names", ()))
    result.classifier_names = names
    result.settings = dict(getattr(tracker, "settings_in_force", lambda: {})())
    answers = bool(getattr(tracker, "reports_presence", False))  # the log's present column
    outputs = _open_outputs(results_path, log_path, names, live, answers)
    video = None
    reader: Iterator[np.ndarray] | None = None
    interrupted = False
    total: int | None = None
    try:
        reader = iter(source)
        frames = reader
        if max_frames is not None:
            frames = itertools.islice(frames, min(int(max_frames), sys.maxsize))  # any count is "all" beyond
        try:
            first = next(frames)
        except StopIteration:
            raise FrameError(f"source {source.name} yielded no frames") from None
        try:
            init_box: Box = validate_box(box, first.shape)
        except BoxError as exc:
            if not from_truth:
                raise
            files: tuple[Path, ...] = tuple(getattr(source, "annotation_files", ()))
            where = f"{files[0]} line 1" if len(files) == 1 else f"{source.name}'s first ground-truth line"
            raise BoxError(f"the first ground-truth box ({where}): {exc}; fix the line or give --box x,y,w,h") from None

        try:
            total = len(source)
        except TypeError:
            total = None
        if total is not None and max_frames is not None:
            total = min(total, int(max_frames))

        gt = source.ground_truth
        # open the video before the (slow) init so that a bad --video path fails at once
        if video_path is not None:
            video = AnnotatedVideoWriter(video_path, source.fps, (first.shape[1], first.shape[0]))
        bar = tqdm(total=total, unit="frame", desc=source.name, disable=None if progress else True, leave=True)
        # Tracker.track yields results only; the frame each result belongs to is the one it pulled
        # last (it pulls the next frame only after we resume it), which `current` remembers.
        current: list[np.ndarray] = [first]
        gaps: list[int] = [0]  # a live source's frames dropped just before the current one

        def remember(it):
            for f in it:
                current[0] = f
                gaps[0] = int(getattr(source, "last_gap", 0)) if live else 0
                yield f

        t_start = time.perf_counter()
        try:
            for i, (res, secs) in enumerate(tracker.track(remember(itertools.chain([first], frames)), init_box)):
                row = row_from_result(i + 1, res, secs)
                if live:
                    row = dataclasses.replace(row, dropped=gaps[0])
                    result.dropped += gaps[0]
                result.rows.append(row)
                if "results" in outputs:
                    outputs["results"].write(format_box_line(row.box) + "\n")
                if "log" in outputs:
                    outputs["log"].write(format_log_line(row, names, live, answers))
                gt_box = tuple(float(v) for v in gt[i]) if gt is not None and i < len(gt) else None
                if video is not None:
                    video.write(
                        current[0], row.box, gt_box=gt_box, frame_number=i + 1, weights=row.weights)
                bar.update(1)
                if view is not None and not view(Shown(current[0], row, getattr(res, "present", None), gt_box,
                                                       result.dropped if live else None)):
                    result.stopped_by_view = True
                    break
        except CaftrackError as exc:
            if not result.rows:  # nothing tracked: the init itself failed (e.g. weights, box)
                raise
            result.error = exc
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            bar.close()
            result.wall_seconds = time.perf_counter() - t_start
    finally:
        close = getattr(reader, "close", None)  # the source's generator: ends a camera's grabber
        if close is not None:
            close()
        failures = []
        kept: list[str] = []  # interrupted: an existing target is kept, the run's lines stay in the partial file
        if video is not None:
            try:
                if interrupted and video.path.exists() and video.frames_written:
                    video.release()
                    kept.append(f"{video.path} kept; this run's {video.frames_written} frames are in {video.partial}")
                else:
                    video.close()  # moved onto the target if a frame was written, else removed
                    if video.committed:
                        result.outputs["video"] = video.path
            except OutputError as exc:
                failures.append(exc)
        for kind, f in outputs.items():
            if not result.rows:
                f.abort()
                continue
            if keep_partial:
                f.close()
                continue
            if interrupted and f.path.exists():
                f.close()
                kept.append(f"{f.path} kept; this run's {f.lines} lines are in {f.partial}")
                continue
            try:
                result.outputs[kind] = f.commit()
            except OutputError as exc:
                failures.append(exc)
        if failures and result.error is None:
            result.error = failures[0]
        if kept:
            total_text = f" of {total}" if total is not None else ""
            sys.stderr.write(f"caftrack: interrupted after {len(result.rows)}{total_text} frames: "
                             + "; ".join(kept) + "\n")
    return result
