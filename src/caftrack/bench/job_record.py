"""When a benchmark job is done: its fingerprint and the checks a resume makes.

A job (tracker x sequence x seed) is **done** only when all of these hold:

* ``<Seq>.txt`` parses and has one box per frame of the sequence;
* ``<Seq>.times.txt`` parses and has one value per frame; CAF jobs' ``<Seq>.frames.csv`` has
  one row per frame;
* ``<Seq>.job.json``, the job's record, holds the same **fingerprint** as the job about to run
  and the SHA-256 of each of those files as they are now.

The fingerprint says what made the results: the package version; the tracker's canonical name
and, for CAF, its full :class:`~caftrack.tracking.config.CAFConfig` (seed and thread count aside) and
the SHA-256 of its weights file, or for OpenCV trackers the OpenCV version (for ``opencv-nano`` and
``nanotrack`` also the SHA-256 of the two NanoTrack files, and for ``nanotrack`` the onnxruntime
version); the seed; and the
sequence: name, number of frames, first and last image, a digest of the image names and sizes
and one of the ground truth. Anything else is rerun, and :func:`job_state` says why.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import CaftrackError
from ..io.results import read_boxes
from ..io.track_log import read_track_log
from ..training.data import array_digest, source_digest
from .datasets import Sequence
from .layout import JobFiles

#: the reason :func:`job_state` gives for a job that has no results at all
NOT_RUN = "not run yet"


def file_sha256(path: str | os.PathLike) -> str | None:
    """SHA-256 of a file's bytes (:func:`~caftrack.training.data.source_digest`), ``None`` if it
    cannot be read."""
    try:
        return source_digest(Path(path))
    except OSError:
        return None


def text_sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _package_version() -> str:
    from .. import __version__

    return __version__


def tracker_fingerprint(name: str) -> dict[str, Any]:
    """Canonical name and settings of tracker ``name`` (see the module docstring)."""
    from ..registry import parse

    spec = parse(name)
    if spec.family == "caf":
        from ..classifiers.autoencoder.weights import shipped_weights_path

        cfg = spec.config(0).to_dict()
        for k in ("seed", "threads"):  # the seed is the job's; threads is how it ran, not what
            cfg.pop(k, None)
        path = cfg["autoencoder"]["weights"]
        weights = Path(path) if path else shipped_weights_path()
        return {"name": spec.name, "family": "caf", "config": _plain(cfg), "weights_sha256": file_sha256(weights)}
    import cv2

    out: dict[str, Any] = {"name": spec.name, "family": spec.family, "opencv": cv2.__version__}
    if spec.family == "nanotrack" or spec.entry.settings.get("kind") == "nano":
        from ..networks.nanotrack import MODEL_FILES, nanotrack_model_paths

        paths = nanotrack_model_paths()  # checks both files against MODEL_FILES
        out["models_sha256"] = {role: MODEL_FILES[role][1] for role in paths._fields}
    if spec.family == "nanotrack":
        import onnxruntime

        out["onnxruntime"] = onnxruntime.__version__
    return out


def sequence_fingerprint(seq: Sequence) -> dict[str, Any]:
    """Name, frame range and content digests of a :class:`~caftrack.bench.datasets.Sequence`."""
    files = []
    for f in seq.frames:
        try:
            size = f.stat().st_size
        except OSError:
            size = None
        files.append([f.name, size])
    gt = np.ascontiguousarray(np.asarray(seq.ground_truth, dtype="<f8"))
    return {
        "name": seq.name,
        "frames": len(seq),
        "first": seq.frames[0].name,
        "last": seq.frames[-1].name,
        "images_sha256": text_sha256(json.dumps(files)),
        "ground_truth_sha256": array_digest(gt),
    }


def job_fingerprint(tracker: dict[str, Any], sequence: dict[str, Any], seed: int) -> dict[str, Any]:
    """The fingerprint of one job from its tracker's and sequence's fingerprints."""
    return {"caftrack": _package_version(), "tracker": tracker, "seed": int(seed), "sequence": sequence}


def _plain(v: Any) -> Any:
    """``v`` as JSON gives it back (tuples -> lists), so that a fresh and a read fingerprint compare."""
    return json.loads(json.dumps(v))


def first_difference(old: Any, new: Any, path: str = "") -> str | None:
    """``"tracker.config.num_particles: 1000 -> 600"`` for the first place two fingerprints
    differ, ``None`` when they are equal."""
    if isinstance(old, dict) and isinstance(new, dict):
        for k in list(old) + [k for k in new if k not in old]:
            sub = f"{path}.{k}" if path else str(k)
            if k not in old:
                return f"{sub}: (none) -> {_short(new[k])}"
            if k not in new:
                return f"{sub}: {_short(old[k])} -> (none)"
            d = first_difference(old[k], new[k], sub)
            if d:
                return d
        return None
    if old != new:
        return f"{path or 'fingerprint'}: {_short(old)} -> {_short(new)}"
    return None


def _short(v: Any) -> str:
    text = json.dumps(v) if not isinstance(v, str) else v
    return text if len(text) <= 40 else text[:37] + "..."


def write_record(path: Path, fingerprint: dict, files: dict[str, str], extra: dict | None = None) -> None:
    """Write a job record: the fingerprint and ``{file name: sha256}`` of the job's files."""
    record = {"fingerprint": fingerprint, "files": files, **(extra or {})}
    atomic_write_text(path, json.dumps(record, indent=1, sort_keys=True) + "\n", mkdir=True)


def _count_values(path: Path) -> int:
    vals = [float(x) for x in path.read_text(encoding="utf-8").split()]
    if not all(np.isfinite(vals)) or any(v < 0 for v in vals):
        raise ValueError("a value is negative or not finite")
    return len(vals)


def job_state(files: JobFiles, n_frames: int, fingerprint: dict, wants_log: bool) -> str | None:
    """``None`` when the job whose files are ``files`` is done (module docstring); otherwise the
    reason, one line, e.g. ``"results file has 10 boxes for 15 frames"``."""
    results, times, log, record_path = files.results, files.times, files.log, files.record
    if not results.is_file():
        if files.error.is_file():
            return "failed last time"
        return NOT_RUN
    if not record_path.is_file():
        return f"no job record {record_path.name} (results of an older caftrack, or of an interrupted run)"
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        old_fp, digests = record["fingerprint"], dict(record["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return f"job record {record_path.name} is damaged"
    diff = first_difference(old_fp, _plain(fingerprint))
    if diff:
        return f"settings changed ({diff})"
    try:
        n = len(read_boxes(results))
    except CaftrackError as exc:
        return f"results file damaged ({exc})"
    if n != n_frames:
        return f"results file has {n} boxes for {n_frames} frames"
    try:
        n = _count_values(times)
    except FileNotFoundError:
        return f"times file {times.name} is missing"
    except (OSError, ValueError, UnicodeDecodeError):
        return f"times file {times.name} is damaged"
    if n != n_frames:
        return f"times file has {n} values for {n_frames} frames"
    if wants_log:
        if not log.is_file():
            return f"per-frame log {log.name} is missing"
        try:
            n = len(read_track_log(log))
        except CaftrackError:
            return f"per-frame log {log.name} is damaged"
        if n != n_frames:
            return f"per-frame log has {n} rows for {n_frames} frames"
    for name, digest in digests.items():
        if file_sha256(files.folder / name) != digest:
            return f"{name} changed after the job wrote it (checksum)"
    return None


def changed_files(folder: Path, names: list[str]) -> list[str]:
    """The files of the jobs ``names`` (sequence names) in ``folder`` whose SHA-256 differs from
    the one their ``<Seq>.job.json`` recorded when ``bench`` wrote them (files without a readable
    record are not judged here: ``bench`` says why it would rerun them)."""
    out = []
    for n in names:
        record_path = folder / f"{n}.job.json"
        try:
            digests = dict(json.loads(record_path.read_text(encoding="utf-8"))["files"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        out += [name for name, digest in digests.items()
                if (folder / name).is_file() and file_sha256(folder / name) != digest]
    return out
