"""The run folder of ``caftrack bench`` (``RUNS``): where every file of a job goes, and the
manifest. The runner (:mod:`caftrack.bench.runner`), the job records
(:mod:`caftrack.bench.job_record`), the report and the exporter all find files here.

Layout::

    RUNS/manifest.json                   what was run: trackers and their folders, subset, seeds,
                                         root, versions, wall time, workers, executor,
                                         per-sequence attributes, and per invocation the jobs
                                         rerun and why and the versions it ran with
    RUNS/errors.log                      every failed job: a header line + its traceback
    RUNS/<tracker>/<Seq>.txt             seed 0: OTB results, one 1-based "x,y,w,h" line per frame
    RUNS/<tracker>/<Seq>.times.txt       seconds per frame (init for frame 1, update after), one a line
    RUNS/<tracker>/<Seq>.frames.csv      CAF variants: per-frame log (box, confidence, fusion
                                         weights, updated, seconds; caftrack.io.track_log)
    RUNS/<tracker>/<Seq>.present.txt     trackers that say whether the target is there: 1 / 0 per frame
    RUNS/<tracker>/<Seq>.confidence.txt  ... and their score per frame (NaN where none), caftrack.io.results
    RUNS/<tracker>/<Seq>.job.json        the job's record: fingerprint and the files' SHA-256
    RUNS/<tracker>/<Seq>.error.txt       the traceback of a failed job (removed when it succeeds)
    RUNS/<tracker>/.<Seq>.txt.partial    local executors: the boxes of a running job, flushed per
                                         frame (left by a failed or killed job until it reruns)
    RUNS/<tracker>/stale/<Seq>.*         the files of a job that was rerun (damaged or stale); earlier
                                         generations as <file>.1, <file>.2, ... (oldest first)
    RUNS/<tracker>/seed-<k>/<Seq>.*      the same files for seed k >= 1

So ``RUNS/<tracker>`` is an ordinary OTB results folder (what ``caftrack score`` and published
results use) for seed 0. Temporary files are ``.<Seq>.*`` (:mod:`caftrack.foundation.atomic`), which
:meth:`JobFiles.remove_leftovers` clears before a job reruns.

**Names become paths here, and only here** (:func:`tracker_folder`, :func:`check_sequence_name`),
so nothing a job writes lands outside ``RUNS``:

* ``<tracker>`` is the tracker's canonical name when that is a safe folder name
  (:func:`unsafe_name`: no ``/``, ``\\``, ``..``, NUL or control character, no leading ``.``, at
  most :data:`MAX_NAME` bytes), which every registry name and ordinary variant is; any other
  name (a variant holding a path, ``caf[weights=/path/w.safetensors]``) gets one folder named
  by a readable slug and a short hash of the name, ``caf_weights=_path_w.safetensors_-<12 hex>``.
  ``manifest.json``'s ``folders`` records every tracker's folder, and the report and the
  exporter list the tracker under its own name;
* ``<Seq>`` must be a safe file name itself: a sequence named by a path is refused
  (:class:`~caftrack.foundation.errors.DatasetError`), since a sequence is a folder of ``--root``.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import DatasetError, OutputError
from ..io.otb import ATTRIBUTES

MANIFEST = "manifest.json"
ERRORS_LOG = "errors.log"
STALE = "stale"
RECORD_SUFFIX = ".job.json"
PRESENT_SUFFIX = ".present.txt"
CONFIDENCE_SUFFIX = ".confidence.txt"
#: the ``.txt`` files of a tracker folder that are not ``<Seq>.txt`` results
SIDE_FILES = (".times.txt", ".error.txt", PRESENT_SUFFIX, CONFIDENCE_SUFFIX)
#: what ``manifest.json`` says about the layout
LAYOUT = ("RUNS/<tracker>/<Seq>.txt (seed 0), RUNS/<tracker>/seed-<k>/<Seq>.txt (seed k), <tracker> being "
          "the tracker's folder in 'folders'; "
          "<Seq>.times.txt seconds per frame; <Seq>.frames.csv per-frame CAF log; <Seq>.job.json the job's "
          "fingerprint and file checksums")


#: the longest name (UTF-8 bytes) used as a file or folder name as it is; with ``.``, the
#: suffixes (``.job.json``, ``.txt.partial``) and a temporary file's random part it stays far
#: below the 255 bytes file systems allow
MAX_NAME = 120
#: characters a slug keeps (a tracker folder of a name that is not safe as it is)
_SLUG_DROP = re.compile(r"[^A-Za-z0-9._+=,\[\]()-]+")
_SLUG_LEN = 60


def unsafe_name(name: str) -> str | None:
    """Why ``name`` cannot be used as one file or folder name inside the run folder, or ``None``
    when it can (it then stays one path component, inside ``RUNS``, visible)."""
    if not name:
        return "it is empty"
    if "/" in name or "\\" in name:
        return "it holds a path separator"
    if "\0" in name or any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "it holds a NUL or control character"
    if name.startswith("."):
        return "it starts with '.'"
    if ".." in name:
        return "it holds '..'"
    if len(name.encode("utf-8", "surrogatepass")) > MAX_NAME:
        return f"it is longer than {MAX_NAME} bytes"
    return None


def tracker_folder(tracker: str) -> str:
    """The one folder name of ``tracker`` (a canonical name) under ``RUNS``: the name itself when it
    is safe (:func:`unsafe_name`), else a readable slug of it and the first 12 hex digits of its
    SHA-256, e.g. ``caf[weights=/w/a.safetensors]`` -> ``caf[weights=_w_a.safetensors]-1f0c...``.
    Safe names map to themselves, so a folder name maps to itself too."""
    if unsafe_name(tracker) is None:
        return tracker
    digest = hashlib.sha256(tracker.encode("utf-8", "surrogatepass")).hexdigest()[:12]
    slug = _SLUG_DROP.sub("_", tracker)
    while ".." in slug:
        slug = slug.replace("..", "_")
    slug = slug.lstrip("._")[:_SLUG_LEN] or "tracker"
    return f"{slug}-{digest}"


def check_sequence_name(name: str) -> str:
    """``name`` if a sequence of that name can have its files in a tracker folder, else
    :class:`DatasetError` saying why (a path is not a sequence name)."""
    why = unsafe_name(str(name))
    if why is not None:
        raise DatasetError(f"sequence name {str(name)[:200]!r} cannot name files in the run folder: {why} "
                           f"(a sequence is a folder of --root, named without its path)")
    return str(name)


def job_dir(runs: str | os.PathLike, tracker: str, seed: int = 0) -> Path:
    """Folder of one tracker's files for ``seed``: ``RUNS/<tracker>`` or ``RUNS/<tracker>/seed-<k>``,
    ``<tracker>`` being :func:`tracker_folder` of the name."""
    base = Path(runs) / tracker_folder(tracker)
    return base if int(seed) == 0 else base / f"seed-{int(seed)}"


@dataclass(frozen=True)
class JobFiles:
    """The files of one job (tracker x sequence x seed): ``folder/<seq>.*``."""

    folder: Path
    seq: str

    def __post_init__(self) -> None:
        check_sequence_name(self.seq)

    @classmethod
    def of(cls, runs: str | os.PathLike, tracker: str, seq: str, seed: int = 0) -> "JobFiles":
        return cls(job_dir(runs, tracker, seed), seq)

    @property
    def results(self) -> Path:
        return self.folder / f"{self.seq}.txt"

    @property
    def times(self) -> Path:
        return self.folder / f"{self.seq}.times.txt"

    @property
    def log(self) -> Path:
        return self.folder / f"{self.seq}.frames.csv"

    @property
    def present(self) -> Path:
        return self.folder / f"{self.seq}{PRESENT_SUFFIX}"

    @property
    def confidence(self) -> Path:
        return self.folder / f"{self.seq}{CONFIDENCE_SUFFIX}"

    @property
    def record(self) -> Path:
        return self.folder / f"{self.seq}{RECORD_SUFFIX}"

    @property
    def error(self) -> Path:
        return self.folder / f"{self.seq}.error.txt"

    @property
    def stale(self) -> Path:
        """Where the files of a job that is rerun are moved first: ``<job folder>/stale``."""
        return self.folder / STALE

    def outputs(self) -> list[Path]:
        """The files a finished job leaves: results, times, per-frame log, present flags and
        confidences, record."""
        return [self.results, self.times, self.log, self.present, self.confidence, self.record]

    def set_aside(self) -> None:
        """Move the files of a job about to be rerun into ``stale/``, so that until the rerun
        succeeds no stale or damaged ``<Seq>.txt`` stands where finished results belong."""
        if not self.results.exists():
            return  # without results nothing can be mistaken for a finished job; the rerun overwrites
        present = [p for p in self.outputs() if p.exists()]
        self.stale.mkdir(parents=True, exist_ok=True)
        for p in present:
            kept = self.stale / p.name
            if kept.exists():  # an earlier generation: kept as <name>.1, .2, ... (oldest first), not replaced
                n = 1
                while (self.stale / f"{p.name}.{n}").exists():
                    n += 1
                os.replace(kept, self.stale / f"{p.name}.{n}")
            os.replace(p, kept)

    def remove_leftovers(self) -> None:
        """Delete what an interrupted run of this job left (``.<Seq>.*.tmp``, ``.<Seq>.txt.partial``)."""
        if self.folder.is_dir():
            for p in self.folder.glob(f".{self.seq}.*"):
                try:
                    p.unlink()
                except OSError:
                    pass


def is_results_file(path: Path) -> bool:
    """Whether ``path`` (a ``*.txt`` in a tracker folder) is a ``<Seq>.txt`` results file, not
    times, an error or a hidden partial / temporary file."""
    name = path.name
    return name.endswith(".txt") and not name.startswith(".") and not name.endswith(SIDE_FILES)


def list_seeds(runs: str | os.PathLike, tracker: str) -> list[int]:
    """Seeds present for ``tracker`` in ``runs`` (0 when ``RUNS/<tracker>/<Seq>.txt`` exist)."""
    base = job_dir(runs, tracker, 0)
    seeds = []
    if any(is_results_file(p) for p in base.glob("*.txt")):
        seeds.append(0)
    for d in sorted(base.glob("seed-*")):
        if d.is_dir() and d.name[5:].isdecimal():
            seeds.append(int(d.name[5:]))
    return sorted(seeds)


def result_names(folder: Path) -> list[str]:
    """Sequence names of the results files in ``folder``, sorted."""
    return sorted(p.name[:-4] for p in folder.glob("*.txt") if is_results_file(p))


def run_trackers(runs: str | os.PathLike) -> list[str]:
    """The trackers of ``runs`` that have seed-0 results, by name: the manifest's trackers first
    (in its order; their folders per :func:`tracker_folder`), then any other tracker folder
    (named by its folder)."""
    manifest = read_manifest(runs)
    found = [d.name for d in sorted(Path(runs).iterdir())
             if d.is_dir() and unsafe_name(d.name) is None and 0 in list_seeds(runs, d.name)]
    named = [str(t) for t in manifest.get("trackers", []) if tracker_folder(str(t)) in found]
    claimed = {tracker_folder(t) for t in named}
    return list(dict.fromkeys(named)) + [d for d in found if d not in claimed]


def check_writable(folder: Path) -> None:
    """Create ``folder`` and a file in it, or raise :class:`OutputError` naming it."""
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"run folder {folder} cannot be written: it is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OutputError(f"run folder {folder} cannot be written: {exc.strerror or exc}") from None


def append_error(runs: Path, key: str, traceback: str) -> None:
    """Add a failed job's header line and traceback to ``RUNS/errors.log``."""
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    with open(Path(runs) / ERRORS_LOG, "a", encoding="utf-8") as fh:
        fh.write(f"=== {stamp} job {key} failed ===\n{traceback.rstrip()}\n\n")


# ----------------------------------------------------------------------------- manifest


def read_manifest(runs: str | os.PathLike) -> dict:
    """``RUNS/manifest.json`` as a dict ({} when absent); a file that cannot be read, is not JSON
    or not a JSON object raises :class:`DatasetError` naming it (it is never replaced then)."""
    path = Path(runs) / MANIFEST
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DatasetError(f"{path} cannot be read: {exc.strerror or exc}") from None
    except ValueError:
        raise DatasetError(f"{path} is not valid JSON (damaged?): repair it or move it away; "
                           f"it records what was run in {Path(runs)}") from None
    if not isinstance(data, dict):
        raise DatasetError(f"{path} is not a caftrack manifest (a JSON {type(data).__name__}, not an object)")
    for key, want, check in _MANIFEST_FIELDS:
        if key in data and not check(data[key]):
            raise DatasetError(f"{path} is damaged: its {key!r} is {json.dumps(data[key])[:40]}, not {want}: "
                               "repair it or move it away")
    return data


def _is_str_list(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) and x for x in v)


#: the manifest's fields that are read back, with the type each must have (a manifest that is valid
#: JSON with ``{"trackers": 5}`` or ``{"seeds": "x"}`` used to run every job and then fail)
_MANIFEST_FIELDS: tuple[tuple[str, str, Any], ...] = (
    ("trackers", "a list of tracker names", _is_str_list),
    ("folders", "an object of tracker name -> folder name",
     lambda v: isinstance(v, dict) and all(isinstance(k, str) and isinstance(x, str) and x for k, x in v.items())),
    ("seeds", "a whole number >= 0", lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0),
    ("sequences", "an object of sequence name -> frames and attributes",
     lambda v: isinstance(v, dict) and all(isinstance(x, dict) for x in v.values())),
    ("root", "a folder path", lambda v: v is None or isinstance(v, str)),
    ("annotations", "a folder path", lambda v: v is None or isinstance(v, str)),
    ("invocations", "a list of objects", lambda v: isinstance(v, list) and all(isinstance(x, dict) for x in v)),
)


def check_root(runs: Path, meta: Mapping[str, Any]) -> None:
    """Refuse a run folder whose manifest cannot be read (:func:`read_manifest`), and one made
    from another sequences root (mixing sequences of two roots in one run folder)."""
    old = read_manifest(runs)
    before, now = old.get("root"), meta.get("root")
    if before and now and Path(before) != Path(now):
        raise DatasetError(f"{runs} holds runs on the sequences in {before}, not {now}: pass --root {before}, "
                           f"or use another --out")


def data_folders(manifest: Mapping[str, Any], root: str | os.PathLike | None = None,
                 annotations: str | os.PathLike | None = None) -> tuple[Path | None, Path | None]:
    """The sequences root and annotations folder a run's ground truth comes from: the ones
    given, else the ones in its manifest (``None`` where neither says). A run on a UAV123, LaSOT,
    GOT-10k or VOT folder (``manifest["dataset"]``) is refused: its ground truth is not OTB's, and
    ``bench`` printed its measures (:mod:`caftrack.bench.benchmark_scores`)."""
    dataset = manifest.get("dataset")
    if dataset not in (None, "otb", "folders"):
        raise DatasetError(f"this run is on a {dataset} folder: the OTB report does not read its ground truth; "
                           "caftrack bench prints its measures (rerun it: finished jobs are skipped)")
    r = root or manifest.get("root")
    a = annotations or manifest.get("annotations")
    return (Path(r) if r else None), (Path(a) if a else None)


#: the packages whose versions a run records (``versions()``); ``opencv`` is ``cv2.__version__``
VERSION_KEYS = ("caftrack", "torch", "opencv", "numpy")


def versions() -> dict:
    """The versions this process runs with: ``caftrack``'s ``__version__``, ``torch`` and ``numpy``
    from their package metadata (no import: torch alone takes seconds to import), ``opencv`` as ``cv2``
    reports it and the package it came from, plus Python, the platform and Dask."""
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    # caftrack: the code that runs (an editable install's metadata keeps the version it was installed with)
    out = {"python": platform.python_version(), "platform": platform.platform(), "caftrack": __version__}
    for dist in ("torch", "numpy", "opencv-contrib-python-headless", "dask", "distributed"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    try:
        import cv2

        out["opencv"] = str(cv2.__version__)
    except ImportError:  # pragma: no cover - a dependency
        pass
    return out


def run_versions(manifest: Mapping[str, Any]) -> list[dict]:
    """The distinct :data:`VERSION_KEYS` versions a run folder's invocations ran with, oldest
    first (a manifest from before per-invocation versions gives its one top-level record)."""
    found = [inv.get("versions") for inv in manifest.get("invocations", []) if isinstance(inv, dict)]
    records: list[dict] = [r for r in found if isinstance(r, dict)] or (
        [manifest["versions"]] if isinstance(manifest.get("versions"), dict) else [])
    out: list[dict] = []
    for r in records:
        v = {k: str(r.get(k, "?")) for k in VERSION_KEYS}
        if r.get("opencv") is None and r.get("opencv-contrib-python-headless"):  # older manifests
            v["opencv"] = str(r["opencv-contrib-python-headless"])
        if v not in out:
            out.append(v)
    return out


def format_versions(v: Mapping[str, Any]) -> str:
    """``caftrack 0.1.0, torch 2.13.0, OpenCV 5.1.0, NumPy 2.4.6``."""
    label = {"caftrack": "caftrack", "torch": "torch", "opencv": "OpenCV", "numpy": "NumPy"}
    return ", ".join(f"{label[k]} {v.get(k, '?')}" for k in VERSION_KEYS)


def write_manifest(runs: Path, sequences: Iterable, trackers: list[str], seeds: int,
                   invocation: Mapping[str, Any], meta: Mapping[str, Any]) -> None:
    """Merge this invocation into ``RUNS/manifest.json``: ``meta`` (root, subset, ...), the
    trackers (and their folders, :func:`tracker_folder`) and sequences (frames, attribute flags)
    of every invocation so far, the versions, and ``invocation`` (wall time, workers, executor,
    scheduler, job counts, reruns, the versions it ran with) appended. A manifest that cannot be
    read is not replaced (:func:`read_manifest` raises)."""
    path = Path(runs) / MANIFEST
    old = read_manifest(runs)
    seqs = dict(old.get("sequences", {}))
    for s in sequences:
        seqs[s.name] = {"frames": len(s), "attributes": [a for a in ATTRIBUTES if a in s.attributes]}
    names = list(dict.fromkeys(list(old.get("trackers", [])) + list(trackers)))
    now = versions()
    manifest = {
        **dict(meta),
        "trackers": names,
        "folders": {t: tracker_folder(str(t)) for t in names},
        "seeds": max(int(seeds), int(old.get("seeds", 0))),
        "sequences": seqs,
        "layout": LAYOUT,
        "versions": now,
        **{k: invocation[k] for k in ("wall_seconds", "workers", "executor", "scheduler")},
        "invocations": list(old.get("invocations", [])) + [{**dict(invocation), "versions": now}],
    }
    atomic_write_text(path, json.dumps(manifest, indent=2) + "\n", mkdir=True)
