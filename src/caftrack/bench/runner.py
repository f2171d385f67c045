"""Run trackers over OTB sequences: the one-pass evaluation (OPE) runs behind Tables 1-2 and
Figs. 4-5 of the paper (OTB-2013, each tracker started from the first frame's ground truth and
run to the end without re-initialisation, as the OTB toolkit's ``main_running.m``).

One **job** = ``(tracker, sequence, seed)``; :func:`run_job` is the only function executors
run, so the serial, process-pool and Dask executors give the same result files. Workers
*return* a job's results and the client writes them (:func:`store_result`), so Dask workers
need no access to ``RUNS``.

Run folder layout (``RUNS``)::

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
results use) for seed 0. Every file is written atomically (temporary file + ``os.replace``)
and ``<Seq>.txt`` is written **last**. A rerun skips a job only when it is done in the sense of
:mod:`caftrack.bench.job_record` (files complete, one entry per frame, checksums and
fingerprint - tracker and full config, weights, seed, sequence, package version - unchanged);
every other job is rerun after its files are moved to ``stale/``, and leftover temporary and
partial files of unfinished jobs are removed. The run folder and every job folder are checked
to be writable before the first job, and a run folder made from another sequences root is
refused.

Executors
---------
* ``local`` with ``workers=1``: jobs run in this process, one after another;
* ``local`` with ``workers=N>1``: a :class:`concurrent.futures.ProcessPoolExecutor` with the
  ``spawn`` start method;
* ``dask``: a :class:`dask.distributed.Client`, on a fresh
  ``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)`` or, with ``scheduler``,
  on an existing scheduler (``Client(address)``). To run on a SLURM cluster, start a
  dask-jobqueue cluster next to a shared file system holding the data and ``RUNS``::

      from dask_jobqueue import SLURMCluster
      cluster = SLURMCluster(cores=1, processes=1, memory="4GB", walltime="02:00:00",
                             python="/path/to/.venv/bin/python")
      cluster.scale(jobs=32)
      print(cluster.scheduler_address)    # e.g. tcp://10.0.0.5:8786

  and pass that address: ``caftrack bench ... --executor dask --scheduler tcp://10.0.0.5:8786``
  (keep the Python process holding ``cluster`` alive meanwhile). The workers need caftrack
  installed and the sequences at the same paths; ``RUNS`` only has to exist on the client.

Whatever the executor, each job sets OpenCV to one thread and seeds the tracker, and CAF gets
``threads=1`` (torch) whenever jobs run in parallel (``workers > 1`` or Dask): results are then
identical between the process pool and Dask. A job that raises is recorded (``errors.log``,
``<Seq>.error.txt``) and the others go on.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import CaftrackError, DatasetError, OutputError
from ..io.atomic import atomic_write_text
from ..seeds import SEED_MAX
from .job_record import (NOT_RUN, RECORD_SUFFIX, job_fingerprint, job_state, sequence_fingerprint, text_sha256,
                         tracker_fingerprint, write_record)

EXECUTORS = ("local", "dask")


# ----------------------------------------------------------------------------- layout


def job_dir(runs: Path, tracker: str, seed: int) -> Path:
    """Folder of one tracker's files for ``seed``: ``RUNS/<tracker>`` or ``RUNS/<tracker>/seed-<k>``."""
    base = Path(runs) / tracker
    return base if int(seed) == 0 else base / f"seed-{int(seed)}"


def results_path(runs: Path, tracker: str, seq: str, seed: int = 0) -> Path:
    return job_dir(runs, tracker, seed) / f"{seq}.txt"


def times_path(runs: Path, tracker: str, seq: str, seed: int = 0) -> Path:
    return job_dir(runs, tracker, seed) / f"{seq}.times.txt"


def frames_log_path(runs: Path, tracker: str, seq: str, seed: int = 0) -> Path:
    return job_dir(runs, tracker, seed) / f"{seq}.frames.csv"


def error_path(runs: Path, tracker: str, seq: str, seed: int = 0) -> Path:
    return job_dir(runs, tracker, seed) / f"{seq}.error.txt"


def list_seeds(runs: Path, tracker: str) -> list[int]:
    """Seeds present for ``tracker`` in ``runs`` (0 when ``RUNS/<tracker>/*.txt`` exist)."""
    base = Path(runs) / tracker
    seeds = []
    if any(p.suffix == ".txt" and p.name.count(".") == 1 for p in base.glob("*.txt")):
        seeds.append(0)
    for d in sorted(base.glob("seed-*")):
        if d.is_dir() and d.name[5:].isdigit():
            seeds.append(int(d.name[5:]))
    return sorted(seeds)


# ----------------------------------------------------------------------------- jobs


def record_path(runs: Path, tracker: str, seq: str, seed: int = 0) -> Path:
    return job_dir(runs, tracker, seed) / f"{seq}{RECORD_SUFFIX}"


def stale_dir(runs: Path, tracker: str, seed: int = 0) -> Path:
    """Where the files of a job that is rerun are moved first: ``<job folder>/stale``."""
    return job_dir(runs, tracker, seed) / "stale"


@dataclass(frozen=True)
class Job:
    """One OPE run: ``tracker`` on ``sequence`` with ``seed``, files under ``runs``.

    ``stream``: the worker writes the boxes as it goes into ``.<Seq>.txt.partial`` in the job's
    folder (local executors, which share the client's disk); Dask workers write nothing and only
    return their results. ``fingerprint`` is computed by the client (:mod:`.job_record`).
    """

    tracker: str
    sequence: Any  # caftrack.bench.datasets.Sequence (picklable)
    seed: int
    runs: str
    threads: int | None = None
    stream: bool = True
    fingerprint: Mapping[str, Any] | None = field(default=None, compare=False)

    @property
    def key(self) -> str:
        return f"{self.tracker}/{self.sequence.name}/seed-{self.seed}"

    @property
    def folder(self) -> Path:
        return job_dir(Path(self.runs), self.tracker, self.seed)

    def wants_log(self) -> bool:
        from ..registry import is_caf

        return is_caf(self.tracker)

    def state(self) -> str | None:
        """``None`` when the job is done (:func:`caftrack.bench.job_record.job_state`), else why not."""
        fp = self.fingerprint or fingerprint_of(self.tracker, self.sequence, self.seed)
        return job_state(self.folder, self.sequence.name, len(self.sequence), fp, self.wants_log())

    def done(self) -> bool:
        return self.state() is None


def fingerprint_of(tracker: str, sequence, seed: int, _cache: dict | None = None) -> dict:
    """The job fingerprint of ``(tracker, sequence, seed)``; ``_cache`` shares the tracker and
    sequence parts between jobs."""
    cache = _cache if _cache is not None else {}
    t = cache.get(("t", tracker))
    if t is None:
        t = cache[("t", tracker)] = tracker_fingerprint(tracker)
    q = cache.get(("s", id(sequence)))
    if q is None:
        q = cache[("s", id(sequence))] = sequence_fingerprint(sequence)
    return job_fingerprint(t, q, seed)


def _remove_leftovers(folder: Path, seq: str) -> None:
    """Delete what an interrupted run of this job left (``.<Seq>.*.tmp``, ``.<Seq>.txt.partial``)."""
    if folder.is_dir():
        for p in folder.glob(f".{seq}.*"):
            try:
                p.unlink()
            except OSError:
                pass


def _job_files(folder: Path, seq: str) -> list[Path]:
    return [folder / f"{seq}{suffix}" for suffix in (".txt", ".times.txt", ".frames.csv", RECORD_SUFFIX)]


def _set_aside(job: Job) -> None:
    """Move the files of a job that is about to be rerun into ``stale/``: until the rerun
    succeeds, no stale or damaged ``<Seq>.txt`` stands where finished results belong."""
    present = [p for p in _job_files(job.folder, job.sequence.name) if p.exists()]
    if not (job.folder / f"{job.sequence.name}.txt").exists():
        return  # without results nothing can be mistaken for a finished job; the rerun overwrites
    dest = stale_dir(Path(job.runs), job.tracker, job.seed)
    dest.mkdir(parents=True, exist_ok=True)
    for p in present:
        os.replace(p, dest / p.name)


def run_job(job: Job) -> dict:
    """Run one job; never raises (errors come back in the dict). The one function every
    executor runs.

    Returns ``{"key", "tracker", "sequence", "seed", "status": "ok"|"error", "frames",
    "seconds", "traceback", "boxes", "times", "log", "threads"}``: ``boxes`` / ``times`` / ``log``
    are the texts of ``<Seq>.txt``, ``<Seq>.times.txt`` and (CAF) ``<Seq>.frames.csv``, which the
    client writes (:func:`store_result`). With ``job.stream`` the boxes also go, frame by frame,
    into ``.<Seq>.txt.partial`` in the job's folder; a job that fails or is killed leaves the
    boxes it tracked there until it is rerun.
    """
    from ..io.atomic import PartialFile
    from ..io.results import format_box_line
    from ..io.track_log import format_track_log, row_from_result
    from ..registry import make_tracker

    seq = job.sequence
    out = {"key": job.key, "tracker": job.tracker, "sequence": seq.name, "seed": job.seed,
           "status": "error", "frames": 0, "seconds": 0.0, "traceback": "", "boxes": None, "times": None,
           "log": None, "threads": None}
    partial = None
    try:
        import cv2

        cv2.setNumThreads(1)
        if job.stream:
            partial = PartialFile(results_path(Path(job.runs), job.tracker, seq.name, job.seed), "results file")
        tracker = make_tracker(job.tracker, seed=job.seed, threads=job.threads)
        frames = (seq.read_frame(i) for i in range(len(seq)))
        lines, seconds, rows = [], [], []
        has_weights = False
        for i, (res, secs) in enumerate(tracker.track(frames, seq.init_box())):
            has_weights = has_weights or "weight_gray" in (res.info or {})
            line = format_box_line(res.box) + "\n"
            lines.append(line)
            if partial is not None:
                partial.write(line)
            seconds.append(secs)
            rows.append(row_from_result(i + 1, res, secs))
        if len(lines) != len(seq):
            raise CaftrackError(f"{job.key}: tracker returned {len(lines)} boxes for {len(seq)} frames")
        try:
            import torch

            threads = torch.get_num_threads() if "torch" in sys.modules else None
        except ImportError:  # pragma: no cover
            threads = None
        out.update(status="ok", frames=len(lines), seconds=float(sum(seconds)), boxes="".join(lines),
                   times="".join(f"{s:.6f}\n" for s in seconds),
                   log=format_track_log(rows) if (job.wants_log() or has_weights) else None, threads=threads)
    except Exception:  # noqa: BLE001 - recorded, the run goes on
        out["traceback"] = traceback.format_exc()
    finally:
        if partial is not None:
            partial.close()  # kept: the client removes it once the results are stored
    return out


def store_result(job: Job, result: Mapping[str, Any]) -> None:
    """Write what a job returned, on the client: for a finished job its times, per-frame log,
    record and, last, ``<Seq>.txt`` (the partial file is then removed); for a failed one
    ``<Seq>.error.txt``. Every file is written atomically."""
    try:
        _store(job, result)
    except OSError as exc:
        raise OutputError(f"the results of {job.key} cannot be written in {job.folder}: "
                          f"{exc.strerror or exc}") from None


def _store(job: Job, result: Mapping[str, Any]) -> None:
    runs, seq, folder = Path(job.runs), job.sequence.name, job.folder
    if result["status"] != "ok":
        atomic_write_text(error_path(runs, job.tracker, seq, job.seed), result["traceback"], mkdir=True)
        return
    files = {f"{seq}.times.txt": result["times"]}
    if result.get("log") is not None:
        files[f"{seq}.frames.csv"] = result["log"]
    files[f"{seq}.txt"] = result["boxes"]  # LAST: its presence (with a valid record) means done
    digests = {name: text_sha256(text) for name, text in files.items()}
    names = list(files)
    for name in names[:-1]:
        atomic_write_text(folder / name, files[name], mkdir=True)
    fp = job.fingerprint or fingerprint_of(job.tracker, job.sequence, job.seed)
    write_record(record_path(runs, job.tracker, seq, job.seed), dict(fp), digests,
                 {"frames": result["frames"], "seconds": round(result["seconds"], 6), "threads": result.get("threads"),
                  "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    atomic_write_text(folder / names[-1], files[names[-1]], mkdir=True)
    err = error_path(runs, job.tracker, seq, job.seed)
    if err.exists():
        err.unlink()
    _remove_leftovers(folder, seq)


def _init_worker() -> None:  # process-pool initializer
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


# ----------------------------------------------------------------------------- executors


def _iter_local(jobs: list[Job], workers: int) -> Iterable[tuple[Job, dict]]:
    if workers <= 1:
        for j in jobs:
            yield j, run_job(j)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_init_worker) as ex:
        futs = {ex.submit(run_job, j): j for j in jobs}
        try:
            for f in as_completed(futs):
                j = futs[f]
                try:
                    yield j, f.result()
                except Exception:  # a worker died (e.g. killed, segfault in OpenCV)
                    yield j, _crash(j)
        finally:  # the client stopped (an error storing results, Ctrl-C): start no more jobs
            for f in futs:
                f.cancel()


def _crash(j: Job) -> dict:
    return {"key": j.key, "tracker": j.tracker, "sequence": j.sequence.name, "seed": j.seed,
            "status": "error", "frames": 0, "seconds": 0.0, "traceback": traceback.format_exc()}


def _iter_dask(jobs: list[Job], workers: int, scheduler: str | None) -> Iterable[tuple[Job, dict]]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover
        raise CaftrackError(f"--executor dask needs dask[distributed] ({exc})") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="30s")
        except Exception as exc:  # noqa: BLE001
            raise CaftrackError(f"cannot connect to the dask scheduler {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(
            n_workers=max(1, workers), threads_per_worker=1, processes=True,
            dashboard_address=None, silence_logs=40,
        )
        client = Client(cluster)
    try:
        client.run(_init_worker)
        futs = [client.submit(run_job, j, key=f"caftrack-{j.key}-{time.time_ns()}", pure=False) for j in jobs]
        by_key = {f.key: j for f, j in zip(futs, jobs)}
        for f in as_completed(futs):
            j = by_key[f.key]
            try:
                yield j, f.result()
            except Exception:  # noqa: BLE001 - worker lost
                yield j, _crash(j)
            f.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ----------------------------------------------------------------------------- the run


@dataclass
class RunSummary:
    total: int
    skipped: int
    ran: int
    failed: list[str] = field(default_factory=list)
    wall_seconds: float = 0.0
    #: job key -> why it was (re)run, for jobs that had files (damaged, stale, incomplete)
    reruns: dict[str, str] = field(default_factory=dict)

    def line(self) -> str:
        s = f"{self.total} jobs: {self.ran} ran, {self.skipped} already done, {len(self.failed)} failed"
        if self.failed:
            s += f" ({', '.join(self.failed[:3])}{' ...' if len(self.failed) > 3 else ''}; see errors.log)"
        return s + f" in {self.wall_seconds:.1f} s"

    def rerun_line(self) -> str | None:
        """One line counting the jobs rerun per reason, or ``None`` when there were none."""
        if not self.reruns:
            return None
        counts: dict[str, int] = {}
        for why in self.reruns.values():
            kind = why.split(" (")[0]
            counts[kind] = counts.get(kind, 0) + 1
        parts = ", ".join(f"{k} ({v})" for k, v in counts.items())
        return f"reran {len(self.reruns)} job(s) whose files were not complete and current: {parts}; " \
               f"reasons per job in manifest.json, old files in <tracker>/stale/"


def _versions() -> dict:
    """Package versions from their metadata (no import: torch alone takes seconds to import)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("caftrack", "numpy", "opencv-contrib-python-headless", "torch", "dask", "distributed"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return out


def _append_errors(runs: Path, failures: list[dict]) -> None:
    if not failures:
        return
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    with open(runs / "errors.log", "a", encoding="utf-8") as fh:
        for r in failures:
            fh.write(f"=== {stamp} job {r['key']} failed ===\n{r['traceback'].rstrip()}\n\n")


def _check_writable(folder: Path) -> None:
    """Create ``folder`` and a file in it, or raise :class:`OutputError` naming it."""
    import tempfile

    if folder.exists() and not folder.is_dir():
        raise OutputError(f"run folder {folder} cannot be written: it is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OutputError(f"run folder {folder} cannot be written: {exc.strerror or exc}") from None


def _check_root(runs: Path, meta: Mapping[str, Any]) -> None:
    """Refuse to mix sequences of two roots in one run folder."""
    old = {}
    try:
        old = read_manifest(runs)
    except DatasetError:
        pass
    before, now = old.get("root"), meta.get("root")
    if before and now and Path(before) != Path(now):
        raise DatasetError(f"{runs} holds runs on the sequences in {before}, not {now}: pass --root {before}, "
                           f"or use another --out")


def run_benchmark(
    sequences: list,
    trackers: list[str],
    runs: str | os.PathLike,
    seeds: int = 1,
    workers: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = True,
    meta: Mapping[str, Any] | None = None,
) -> RunSummary:
    """Run every ``(tracker, sequence, seed)`` job not yet done; write the manifest.

    ``seeds`` = number of seeds (0 .. seeds-1). A job is done only when its files are complete
    and its fingerprint matches (:mod:`caftrack.bench.job_record`); any other job with files is
    rerun after they are moved to ``<tracker>/stale/``, and the manifest says why. The run folder
    and every job folder are checked to be writable before the first job, and a ``meta["root"]``
    other than the one in the folder's manifest is refused. Results come back from the workers
    (processes or Dask) and are written here. Returns a :class:`RunSummary`; failed jobs are in
    ``errors.log``. ``meta`` (root, subset, ...) is recorded in ``manifest.json``.
    """
    from ..registry import check_names

    trackers = check_names(trackers)
    if executor not in EXECUTORS:
        raise CaftrackError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if seeds < 1:
        raise CaftrackError("--seeds must be at least 1")
    if seeds - 1 > SEED_MAX:
        raise CaftrackError(f"--seeds must be at most {SEED_MAX + 1}")
    if workers < 1:
        raise CaftrackError("--workers must be at least 1")
    if not sequences:
        raise DatasetError("no sequences to run")
    runs = Path(runs)
    meta = dict(meta or {})
    _check_writable(runs)
    _check_root(runs, meta)
    parallel = workers > 1 or executor == "dask"
    threads = 1 if parallel else None
    stream = executor == "local"
    cache: dict = {}
    jobs = [
        Job(t, s, k, str(runs), threads, stream, fingerprint_of(t, s, k, cache))
        for t in trackers for s in sequences for k in range(seeds)
    ]
    for folder in dict.fromkeys(j.folder for j in jobs):
        _check_writable(folder)
    todo, reruns = [], {}
    for j in jobs:
        why = j.state()
        if why is None:
            continue
        todo.append(j)
        if why != NOT_RUN:
            reruns[j.key] = why
        _set_aside(j)
        _remove_leftovers(j.folder, j.sequence.name)
    t0 = time.perf_counter()
    summary = RunSummary(total=len(jobs), skipped=len(jobs) - len(todo), ran=0, reruns=reruns)
    from tqdm import tqdm

    bar = tqdm(total=len(todo), desc="bench", unit="job", disable=not progress, file=sys.stderr)
    if todo:
        it = _iter_dask(todo, workers, scheduler) if executor == "dask" else _iter_local(todo, workers)
        try:
            for job, r in it:
                store_result(job, r)  # as each job ends: a later crash loses only the jobs still running
                summary.ran += 1
                if r["status"] != "ok":
                    summary.failed.append(r["key"])
                    _append_errors(runs, [r])
                bar.set_postfix_str(r["key"], refresh=False)
                bar.update(1)
        finally:
            it.close()
            bar.close()
    summary.wall_seconds = time.perf_counter() - t0
    _write_manifest(runs, sequences, trackers, seeds, workers, executor, scheduler, summary, meta)
    return summary


def _write_manifest(runs, sequences, trackers, seeds, workers, executor, scheduler, summary, meta):
    from .datasets import ATTRIBUTES

    path = runs / "manifest.json"
    old = {}
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
    invocation = {
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "wall_seconds": round(summary.wall_seconds, 3),
        "workers": workers,
        "executor": executor,
        "scheduler": scheduler,
        "jobs": summary.total,
        "ran": summary.ran,
        "skipped": summary.skipped,
        "failed": summary.failed,
        "reruns": summary.reruns,
    }
    seqs = dict(old.get("sequences", {}))
    for s in sequences:
        seqs[s.name] = {
            "frames": len(s),
            "attributes": [a for a in ATTRIBUTES if a in s.attributes],
        }
    all_trackers = list(dict.fromkeys(list(old.get("trackers", [])) + list(trackers)))
    manifest = {
        **{k: v for k, v in meta.items()},
        "trackers": all_trackers,
        "seeds": max(int(seeds), int(old.get("seeds", 0))),
        "sequences": seqs,
        "layout": "RUNS/<tracker>/<Seq>.txt (seed 0), RUNS/<tracker>/seed-<k>/<Seq>.txt (seed k); "
        "<Seq>.times.txt seconds per frame; <Seq>.frames.csv per-frame CAF log; <Seq>.job.json the job's "
        "fingerprint and file checksums",
        "versions": _versions(),
        **{k: invocation[k] for k in ("wall_seconds", "workers", "executor", "scheduler")},
        "invocations": list(old.get("invocations", [])) + [invocation],
    }
    atomic_write_text(path, json.dumps(manifest, indent=2) + "\n", mkdir=True)


def read_manifest(runs: str | os.PathLike) -> dict:
    """``RUNS/manifest.json`` as a dict ({} when absent)."""
    path = Path(runs) / "manifest.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except ValueError:
        raise DatasetError(f"{path} is not valid JSON") from None


# ----------------------------------------------------------------------------- attributes


def read_attribute_tsv(path: str | os.PathLike) -> dict[str, frozenset[str]]:
    """A ``sequence<TAB>IV<TAB>OPR ...`` flag table (the layout of the toolkit-derived
    ``attributes_otb2013.tsv``) as ``name -> frozenset of codes``."""
    import csv

    from .datasets import ATTRIBUTES

    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise DatasetError(f"attribute table {path} cannot be read ({exc.strerror})") from None
    rows = list(csv.DictReader(lines, delimiter="\t"))
    if not rows or "sequence" not in rows[0]:
        raise DatasetError(f"attribute table {path} needs a header 'sequence<TAB>IV<TAB>...'")
    return {
        r["sequence"]: frozenset(a for a in ATTRIBUTES if str(r.get(a, "0")).strip() == "1") for r in rows
    }


def resolve_attributes(spec: str | None):
    """``otb2013``/``otb100`` (table name, returned as is), a TSV path (read), or ``None``."""
    if spec is None or spec in ("otb2013", "otb100"):
        return spec
    return read_attribute_tsv(spec)
