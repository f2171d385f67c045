"""Run trackers over OTB sequences: the one-pass evaluation (OPE) runs behind Tables 1-2 and
Figs. 4-5 of the paper (OTB-2013, each tracker started from the first frame's ground truth and
run to the end without re-initialisation, as the OTB toolkit's ``main_running.m``).

One **job** = ``(tracker, sequence, seed)``; :func:`run_job` is the only function executors
run, so the serial, process-pool and Dask executors give the same result files. Workers
*return* a job's results and the client writes them (:func:`store_result`), so Dask workers
need no access to ``RUNS``.

The run folder (``RUNS``: results, times, per-frame logs, job records, ``stale/``,
``manifest.json``, ``errors.log``) is laid out by :mod:`caftrack.bench.layout`. Every file is
written atomically (temporary file + ``os.replace``) and ``<Seq>.txt`` is written **last**. A
rerun skips a job only when it is done in the sense of :mod:`caftrack.bench.job_record` (files
complete, one entry per frame, checksums and fingerprint - tracker and full config, weights,
seed, sequence, package version - unchanged); every other job is rerun after its files are moved
to ``stale/``, and leftover temporary and partial files of unfinished jobs are removed. The run
folder and every job folder are checked to be writable before the first job, and a run folder
made from another sequences root is refused.

A job tracks its sequence with the same loop as ``caftrack track``
(:func:`caftrack.io.run_loop.run_tracker`): the benchmark's :class:`~caftrack.bench.datasets.Sequence`
is a frame source like any other.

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

import os
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generator, Mapping

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import CaftrackError, DatasetError, OutputError
from ..foundation.seeds import SEED_MAX
from .datasets import Sequence
from .job_record import (
    NOT_RUN,
    job_fingerprint,
    job_state,
    sequence_fingerprint,
    text_sha256,
    tracker_fingerprint,
    write_record,
)
from .layout import (
    JobFiles,
    append_error,
    check_root,
    check_sequence_name,
    check_writable,
    job_dir,
    tracker_folder,
    write_manifest,
)

EXECUTORS = ("local", "dask")

#: the most seeds one benchmark runs per tracker and sequence (the job list is built up front)
MAX_SEEDS = min(1000, SEED_MAX + 1)


# ----------------------------------------------------------------------------- jobs


@dataclass(frozen=True)
class Job:
    """One OPE run: ``tracker`` on ``sequence`` with ``seed``, files under ``runs``.

    ``stream``: the worker writes the boxes as it goes into ``.<Seq>.txt.partial`` in the job's
    folder (local executors, which share the client's disk); Dask workers write nothing and only
    return their results. ``fingerprint`` is computed by the client (:mod:`.job_record`).
    """

    tracker: str
    sequence: Sequence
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

    @property
    def files(self) -> JobFiles:
        return JobFiles(self.folder, self.sequence.name)

    def wants_log(self) -> bool:
        from ..registry import is_caf

        return is_caf(self.tracker)

    def state(self) -> str | None:
        """``None`` when the job is done (:func:`caftrack.bench.job_record.job_state`), else why not."""
        fp = dict(self.fingerprint or fingerprint_of(self.tracker, self.sequence, self.seed))
        return job_state(self.files, len(self.sequence), fp, self.wants_log())


@dataclass(frozen=True)
class JobResult:
    """What a job sends back to the client (:func:`run_job`; :func:`store_result` writes it).

    ``ok`` jobs carry the texts of ``<Seq>.txt`` (``boxes``), ``<Seq>.times.txt`` (``times``),
    for CAF ``<Seq>.frames.csv`` (``log``) and, for a tracker that says whether the target is
    there (``TrackResult.present`` not ``None``), ``<Seq>.present.txt`` and ``<Seq>.confidence.txt``;
    the number of ``frames``, the tracker
    ``seconds`` in all and torch's thread count; failed ones their ``traceback``.
    """

    key: str
    ok: bool
    frames: int = 0
    seconds: float = 0.0
    traceback: str = ""
    boxes: str | None = None
    times: str | None = None
    log: str | None = None
    threads: int | None = None
    present: str | None = None
    confidence: str | None = None
    #: the settings the tracker resolved on the machine that ran the job (``settings_in_force``)
    settings: dict[str, str] | None = None

    @classmethod
    def failure(cls, job: Job, tb: str) -> "JobResult":
        """The result of a job that raised (or whose worker was lost) with traceback ``tb``."""
        return cls(job.key, ok=False, traceback=tb)


def side_files(rows) -> dict[str, str]:
    """``{"present": text, "confidence": text}`` of a run's rows (:class:`~caftrack.io.track_log.LogRow`)
    when the tracker answered ``present`` on some frame after the first (a frame it left ``None``
    counts as present: its box is its answer), else ``{}``: ``<Seq>.present.txt`` and
    ``<Seq>.confidence.txt``."""
    from ..io.results import format_values

    if all(r.present is None for r in rows[1:]):
        return {}
    return {"present": format_values([r.present is not False for r in rows]),
            "confidence": format_values([r.confidence for r in rows])}


def fingerprint_of(tracker: str, sequence: Sequence, seed: int, _cache: dict | None = None) -> dict:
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


def _torch_threads() -> int | None:
    if "torch" not in sys.modules:
        return None
    import torch

    return int(torch.get_num_threads())


def run_job(job: Job) -> JobResult:
    """Run one job; never raises (a failure comes back as ``ok=False`` with its traceback).
    The one function every executor runs.

    The sequence is tracked by :func:`caftrack.io.run_loop.run_tracker`, the loop ``caftrack
    track`` uses. With ``job.stream`` the boxes also go, frame by frame, into
    ``.<Seq>.txt.partial`` in the job's folder; a job that fails or is killed leaves the boxes
    it tracked there until it is rerun. The other files are the client's to write.
    """
    from ..io.results import format_box_line
    from ..io.run_loop import run_tracker
    from ..io.track_log import format_track_log
    from ..registry import make_tracker

    seq = job.sequence
    try:
        import cv2

        cv2.setNumThreads(1)
        tracker = make_tracker(job.tracker, seed=job.seed, threads=job.threads)
        run = run_tracker(tracker, seq, results_path=job.files.results if job.stream else None,
                          progress=False, keep_partial=True)
        if run.error is not None:
            raise run.error
        if run.n_frames != len(seq):
            raise CaftrackError(f"{job.key}: tracker returned {run.n_frames} boxes for {len(seq)} frames")
        return JobResult(
            job.key, ok=True, frames=run.n_frames,
            seconds=float(sum(r.seconds for r in run.rows)),
            boxes="".join(format_box_line(r.box) + "\n" for r in run.rows),
            times="".join(f"{r.seconds:.6f}\n" for r in run.rows),
            log=(format_track_log(run.rows, run.classifier_names)
                 if (job.wants_log() or run.has_fusion_weights) else None),
            threads=_torch_threads(),
            settings=run.settings or None,
            **side_files(run.rows),
        )
    except Exception:  # noqa: BLE001 - recorded, the run goes on
        return JobResult.failure(job, traceback.format_exc())


def store_result(job: Job, result: JobResult) -> None:
    """Write what a job returned, on the client: for a finished job its times, per-frame log,
    record and, last, ``<Seq>.txt`` (the partial file is then removed); for a failed one
    ``<Seq>.error.txt``. Every file is written atomically."""
    try:
        _store(job, result)
    except OSError as exc:
        raise OutputError(f"the results of {job.key} cannot be written in {job.folder}: "
                          f"{exc.strerror or exc}") from None


def _store(job: Job, result: JobResult) -> None:
    files = job.files
    if not result.ok:
        atomic_write_text(files.error, result.traceback, mkdir=True)
        return
    assert result.boxes is not None and result.times is not None
    texts = {files.times: result.times}
    if result.log is not None:
        texts[files.log] = result.log
    if result.present is not None and result.confidence is not None:
        texts[files.present] = result.present
        texts[files.confidence] = result.confidence
    texts[files.results] = result.boxes  # LAST: its presence (with a valid record) means done
    digests = {path.name: text_sha256(text) for path, text in texts.items()}
    paths = list(texts)
    for path in paths[:-1]:
        atomic_write_text(path, texts[path], mkdir=True)
    fp = job.fingerprint or fingerprint_of(job.tracker, job.sequence, job.seed)
    write_record(files.record, dict(fp), digests,
                 {"frames": result.frames, "seconds": round(result.seconds, 6), "threads": result.threads,
                  "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
                  **({"settings_in_force": result.settings} if result.settings else {})})
    atomic_write_text(paths[-1], texts[paths[-1]], mkdir=True)
    if files.error.exists():
        files.error.unlink()
    files.remove_leftovers()


def _init_worker() -> None:  # process-pool initializer
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


# ----------------------------------------------------------------------------- executors


def _iter_local(jobs: list[Job], workers: int) -> Generator[tuple[Job, JobResult], None, None]:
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
                    yield j, JobResult.failure(j, traceback.format_exc())
        finally:  # the client stopped (an error storing results, Ctrl-C): start no more jobs
            for f in futs:
                f.cancel()


def _iter_dask(jobs: list[Job], workers: int,
               scheduler: str | None) -> Generator[tuple[Job, JobResult], None, None]:
    from dask.distributed import Client, LocalCluster, as_completed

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
                yield j, JobResult.failure(j, traceback.format_exc())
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


def run_benchmark(
    sequences: list[Sequence],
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

    trackers = list(dict.fromkeys(check_names(trackers)))  # a tracker named twice runs once
    if executor not in EXECUTORS:
        raise CaftrackError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if seeds < 1:
        raise CaftrackError("--seeds must be at least 1")
    if seeds > MAX_SEEDS:  # every job is listed before the first runs: bound the list
        raise CaftrackError(f"--seeds must be at most {MAX_SEEDS}, got {seeds}")
    if workers < 1:
        raise CaftrackError("--workers must be at least 1")
    if not sequences:
        raise DatasetError("no sequences to run")
    names = [s.name for s in sequences]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise DatasetError(f"two sequences named {twice[0]}: their files would be the same")
    for n in names:  # a sequence's name becomes its files' names: refuse a path before writing anything
        check_sequence_name(n)
    folders: dict[str, str] = {}
    for t in trackers:
        other = folders.setdefault(tracker_folder(t), t)
        if other != t:
            raise CaftrackError(f"trackers {other} and {t} would share the folder {tracker_folder(t)}")
    runs = Path(runs)
    meta = dict(meta or {})
    check_writable(runs)
    check_root(runs, meta)
    parallel = workers > 1 or executor == "dask"
    threads = 1 if parallel else None
    stream = executor == "local"
    cache: dict = {}
    jobs = [
        Job(t, s, k, str(runs), threads, stream, fingerprint_of(t, s, k, cache))
        for t in trackers for s in sequences for k in range(seeds)
    ]
    for folder in dict.fromkeys(j.folder for j in jobs):
        check_writable(folder)
    todo, reruns = [], {}
    for j in jobs:
        why = j.state()
        if why is None:
            continue
        todo.append(j)
        if why != NOT_RUN:
            reruns[j.key] = why
        j.files.set_aside()
        j.files.remove_leftovers()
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
                if not r.ok:
                    summary.failed.append(r.key)
                    append_error(runs, r.key, r.traceback)
                bar.set_postfix_str(r.key, refresh=False)
                bar.update(1)
        finally:
            it.close()
            bar.close()
    summary.wall_seconds = time.perf_counter() - t0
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
    write_manifest(runs, sequences, trackers, seeds, invocation, meta)
    return summary
