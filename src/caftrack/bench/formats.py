"""Result layouts of other toolkits: export a ``caftrack bench`` run to them, and name the files
back so that ``caftrack score --format FMT`` reads them.

``otb`` (caftrack's own, the OTB toolkit's and the published results')::

    <tracker>/<Seq>.txt            one 1-based "x,y,w,h" line per OPE frame
    <tracker>/<Seq>.times.txt      seconds per frame

``got10k`` (``got10k.experiments.ExperimentOTB``: ``result_dir/OTB<version>/<tracker>/``)::

    <tracker>/<Seq>.txt            comma-separated boxes, as the dataset's annotation gives them
    <tracker>/times/<Seq>_time.txt seconds per frame, one a line

  got10k's OTB reader names the targets of a shared folder ``Jogging.1``/``Jogging.2`` and
  ``Skating2.1``/``Skating2.2`` and the one target of ``Human4`` ``Human4``; caftrack (like the
  toolkit and pysot) says ``Jogging-1`` ... ``Human4-2``. got10k's reader also starts Tiger1 at
  image 1 where the OTB toolkit starts its OPE at image 6 (``initOmit``), so an OTB Tiger1
  result has 5 boxes fewer than got10k's annotation: it is left out of a got10k export, with a
  note, rather than padded with invented boxes.

``pysot`` (pysot-toolkit's ``OTBDataset``/``OPEBenchmark``, ``--tracker_result_dir DIR``)::

    <tracker>/<Seq>.txt            comma-separated "x,y,w,h" lines (pysot splits on ',' only)

  with the OTB100.json names (``Jogging-1``, ``Skating2-1``, ``Human4-2``: caftrack's).

The box lines are copied unchanged (1-based OTB numbers, as the OTB-format annotations both
toolkits read give them), so an exported run scores exactly as the original.
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from ..foundation.atomic import atomic_write_text
from ..foundation.errors import DatasetError
from .layout import job_dir, list_seeds, result_names, run_trackers, tracker_folder

FORMATS = ("otb", "got10k", "pysot")

#: caftrack/OTB-toolkit target name -> got10k OTB reader's name, where they differ
_GOT10K_NAMES = {
    "Jogging-1": "Jogging.1",
    "Jogging-2": "Jogging.2",
    "Skating2-1": "Skating2.1",
    "Skating2-2": "Skating2.2",
    "Human4-2": "Human4",
}
_FROM_GOT10K = {v: k for k, v in _GOT10K_NAMES.items()}
#: targets whose OTB OPE frames differ from got10k's reader: name -> why
GOT10K_LEFT_OUT = {
    "Tiger1": "got10k's OTB reader starts Tiger1 at image 1, the OTB toolkit's OPE at image 6 (initOmit)",
}
_SAFE = re.compile(r"[^A-Za-z0-9._+=,\[\]()-]")


def check_format(fmt: str) -> str:
    if fmt not in FORMATS:
        raise DatasetError(f"unknown results format {fmt!r}; valid: {', '.join(FORMATS)}")
    return fmt


def file_name(name: str, fmt: str) -> str:
    """The results file name of target ``name`` (caftrack's name) in layout ``fmt``."""
    check_format(fmt)
    if fmt == "got10k":
        name = _GOT10K_NAMES.get(name, name)
    return f"{name}.txt"


def target_name(stem: str, fmt: str) -> str:
    """caftrack's name of the target whose ``fmt`` results file is ``<stem>.txt``."""
    check_format(fmt)
    return _FROM_GOT10K.get(stem, stem) if fmt == "got10k" else stem


def results_file(folder: str | os.PathLike, name: str, fmt: str = "otb") -> Path:
    """``folder``'s results file of target ``name`` in layout ``fmt`` (the name it is written under)."""
    return Path(folder) / file_name(name, fmt)


def find_results_file(folder: str | os.PathLike, name: str, fmt: str = "otb") -> Path | None:
    """The results file of target ``name`` in ``folder`` (layout ``fmt``), or ``None``.

    The exact name (:func:`results_file`) first, else the one file whose name matches it but for
    case (published results come as ``Jogging-1.txt`` or ``jogging-1.txt``). The scorer, the
    report and the HTML page all look results up here, so they agree on what a folder holds.
    """
    path = results_file(folder, name, fmt)
    if path.is_file():
        return path
    lower = path.name.lower()
    try:
        entries = sorted(path.parent.iterdir())
    except OSError:
        return None
    for p in entries:
        if p.name.lower() == lower and p.is_file():
            return p
    return None


def times_file(folder: str | os.PathLike, name: str, fmt: str = "otb") -> Path | None:
    """``folder``'s seconds-per-frame file of ``name`` in ``fmt`` (``None``: pysot keeps none)."""
    check_format(fmt)
    if fmt == "otb":
        return Path(folder) / f"{name}.times.txt"
    if fmt == "got10k":
        return Path(folder) / "times" / f"{Path(file_name(name, fmt)).stem}_time.txt"
    return None


@dataclass
class ExportSummary:
    """What :func:`export_run` wrote: ``files[tracker] = [target, ...]`` and notes on what it left out."""

    out: Path
    fmt: str
    files: dict[str, list[str]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def line(self) -> str:
        n = sum(len(v) for v in self.files.values())
        s = f"{n} result files of {len(self.files)} trackers in {self.fmt} layout under {self.out}"
        return s + (f"; {len(self.notes)} notes" if self.notes else "")


def _folder_name(tracker: str) -> str:
    """A tracker folder name every toolkit accepts (variant names keep their brackets): the run
    folder's own (:func:`~caftrack.bench.layout.tracker_folder`, never a path), other
    characters replaced by ``_``."""
    return _SAFE.sub("_", tracker_folder(tracker))


def export_run(
    runs: str | os.PathLike,
    out: str | os.PathLike,
    fmt: str,
    trackers: Iterable[str] | None = None,
    seed: int = 0,
) -> ExportSummary:
    """Copy the seed-``seed`` results of ``trackers`` (default: all) of the run folder ``runs``
    into ``out`` in layout ``fmt`` (``got10k`` or ``pysot``, or ``otb`` for a plain copy)."""
    check_format(fmt)
    runs, out = Path(runs), Path(out)
    if not runs.is_dir():
        raise DatasetError(f"run folder {runs} not found")
    r, o = runs.resolve(), out.resolve()
    if o == r or r in o.parents:
        raise DatasetError(f"--out {out} is inside the run folder {runs}: export to a folder outside it")
    names = list(trackers) if trackers is not None else run_trackers(runs)
    if not names:
        raise DatasetError(f"no tracker results in {runs}")
    summary = ExportSummary(out, fmt)
    for t in names:
        if seed not in list_seeds(runs, t):
            raise DatasetError(f"tracker {t}: no seed-{seed} results in {runs}")
        src = job_dir(runs, t, seed)
        dst = out / _folder_name(t)
        done = []
        for name in result_names(src):
            if fmt == "got10k" and name in GOT10K_LEFT_OUT:
                summary.notes.append(f"{t}/{name} left out: {GOT10K_LEFT_OUT[name]}")
                continue
            text = (src / f"{name}.txt").read_text(encoding="utf-8")
            atomic_write_text(results_file(dst, name, fmt), text if text.endswith("\n") or not text else text + "\n",
                              mkdir=True)
            tsrc = times_file(src, name, "otb")
            tdst = times_file(dst, name, fmt)
            if tdst is not None and tsrc is not None and tsrc.is_file():
                tdst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(tsrc, tdst)
            done.append(name)
        if not done:
            summary.notes.append(f"{t}: no results to export")
        summary.files[t] = done
    return summary
