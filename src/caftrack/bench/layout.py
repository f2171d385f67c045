"""The run folder of ``caftrack bench`` (``RUNS``): where every file of a job goes, and the
manifest. The runner (:mod:`caftrack.bench.runner`), the job records
(:mod:`caftrack.bench.job_record`), the report and the exporter all find files here.

Layout::

    RUNS/manifest.json                   what was run: trackers, subset, seeds, root, versions,
                                         wall time, workers, executor, per-sequence attributes,
                                         and per invocation the jobs rerun and why
    RUNS/errors.log                      every failed job: a header line + its traceback
    RUNS/<tracker>/<Seq>.txt             seed 0: OTB results, one 1-based "x,y,w,h" line per frame
    RUNS/<tracker>/<Seq>.times.txt       seconds per frame (init for frame 1, update after), one a line
    RUNS/<tracker>/<Seq>.frames.csv      CAF variants: per-frame log (box, confidence, fusion
                                         weights, updated, seconds; caftrack.io.track_log)
    RUNS/<tracker>/<Seq>.job.json        the job's record: fingerprint and the files' SHA-256
    RUNS/<tracker>/<Seq>.error.txt       the traceback of a failed job (removed when it succeeds)
    RUNS/<tracker>/.<Seq>.txt.partial    local executors: the boxes of a running job, flushed per
                                         frame (left by a failed or killed job until it reruns)
    RUNS/<tracker>/stale/<Seq>.*         the files of a job that was rerun (damaged or stale)
    RUNS/<tracker>/seed-<k>/<Seq>.*      the same files for seed k >= 1

So ``RUNS/<tracker>`` is an ordinary OTB results folder (what ``caftrack score`` and published
results use) for seed 0. Temporary files are ``.<Seq>.*`` (:mod:`caftrack.foundation.atomic`), which
:meth:`JobFiles.remove_leftovers` clears before a job reruns.
"""

from __future__ import annotations

import json
import os
import platform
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
#: what ``manifest.json`` says about the layout
LAYOUT = ("RUNS/<tracker>/<Seq>.txt (seed 0), RUNS/<tracker>/seed-<k>/<Seq>.txt (seed k); "
          "<Seq>.times.txt seconds per frame; <Seq>.frames.csv per-frame CAF log; <Seq>.job.json the job's "
          "fingerprint and file checksums")


def job_dir(runs: str | os.PathLike, tracker: str, seed: int = 0) -> Path:
    """Folder of one tracker's files for ``seed``: ``RUNS/<tracker>`` or ``RUNS/<tracker>/seed-<k>``."""
    base = Path(runs) / tracker
    return base if int(seed) == 0 else base / f"seed-{int(seed)}"


@dataclass(frozen=True)
class JobFiles:
    """The files of one job (tracker x sequence x seed): ``folder/<seq>.*``."""

    folder: Path
    seq: str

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
        """The files a finished job leaves: results, times, per-frame log, record."""
        return [self.results, self.times, self.log, self.record]

    def set_aside(self) -> None:
        """Move the files of a job about to be rerun into ``stale/``, so that until the rerun
        succeeds no stale or damaged ``<Seq>.txt`` stands where finished results belong."""
        if not self.results.exists():
            return  # without results nothing can be mistaken for a finished job; the rerun overwrites
        present = [p for p in self.outputs() if p.exists()]
        self.stale.mkdir(parents=True, exist_ok=True)
        for p in present:
            os.replace(p, self.stale / p.name)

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
    return name.endswith(".txt") and not name.startswith(".") and not name.endswith((".times.txt", ".error.txt"))


def list_seeds(runs: str | os.PathLike, tracker: str) -> list[int]:
    """Seeds present for ``tracker`` in ``runs`` (0 when ``RUNS/<tracker>/<Seq>.txt`` exist)."""
    base = Path(runs) / tracker
    seeds = []
    if any(is_results_file(p) for p in base.glob("*.txt")):
        seeds.append(0)
    for d in sorted(base.glob("seed-*")):
        if d.is_dir() and d.name[5:].isdigit():
            seeds.append(int(d.name[5:]))
    return sorted(seeds)


def result_names(folder: Path) -> list[str]:
    """Sequence names of the results files in ``folder``, sorted."""
    return sorted(p.name[:-4] for p in folder.glob("*.txt") if is_results_file(p))


def run_trackers(runs: str | os.PathLike) -> list[str]:
    """Tracker folders of ``runs`` (those holding seed-0 results), manifest order first."""
    manifest = read_manifest(runs)
    found = [d.name for d in sorted(Path(runs).iterdir()) if d.is_dir() and 0 in list_seeds(runs, d.name)]
    order = [t for t in manifest.get("trackers", []) if t in found]
    return order + [t for t in found if t not in order]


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
    """``RUNS/manifest.json`` as a dict ({} when absent)."""
    path = Path(runs) / MANIFEST
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except ValueError:
        raise DatasetError(f"{path} is not valid JSON") from None


def check_root(runs: Path, meta: Mapping[str, Any]) -> None:
    """Refuse to mix sequences of two roots in one run folder."""
    old: dict = {}
    try:
        old = read_manifest(runs)
    except DatasetError:
        pass
    before, now = old.get("root"), meta.get("root")
    if before and now and Path(before) != Path(now):
        raise DatasetError(f"{runs} holds runs on the sequences in {before}, not {now}: pass --root {before}, "
                           f"or use another --out")


def data_folders(manifest: Mapping[str, Any], root: str | os.PathLike | None = None,
                 annotations: str | os.PathLike | None = None) -> tuple[Path | None, Path | None]:
    """The sequences root and annotations folder a run's ground truth comes from: the ones
    given, else the ones in its manifest (``None`` where neither says)."""
    r = root or manifest.get("root")
    a = annotations or manifest.get("annotations")
    return (Path(r) if r else None), (Path(a) if a else None)


def versions() -> dict:
    """Package versions from their metadata (no import: torch alone takes seconds to import)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("caftrack", "numpy", "opencv-contrib-python-headless", "torch", "dask", "distributed"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return out


def write_manifest(runs: Path, sequences: Iterable, trackers: list[str], seeds: int,
                   invocation: Mapping[str, Any], meta: Mapping[str, Any]) -> None:
    """Merge this invocation into ``RUNS/manifest.json``: ``meta`` (root, subset, ...), the
    trackers and sequences (frames, attribute flags) of every invocation so far, versions, and
    ``invocation`` (wall time, workers, executor, scheduler, job counts, reruns) appended."""
    path = Path(runs) / MANIFEST
    old: dict = {}
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
    seqs = dict(old.get("sequences", {}))
    for s in sequences:
        seqs[s.name] = {"frames": len(s), "attributes": [a for a in ATTRIBUTES if a in s.attributes]}
    manifest = {
        **dict(meta),
        "trackers": list(dict.fromkeys(list(old.get("trackers", [])) + list(trackers))),
        "seeds": max(int(seeds), int(old.get("seeds", 0))),
        "sequences": seqs,
        "layout": LAYOUT,
        "versions": versions(),
        **{k: invocation[k] for k in ("wall_seconds", "workers", "executor", "scheduler")},
        "invocations": list(old.get("invocations", [])) + [dict(invocation)],
    }
    atomic_write_text(path, json.dumps(manifest, indent=2) + "\n", mkdir=True)
