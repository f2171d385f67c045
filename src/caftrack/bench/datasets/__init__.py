"""The benchmark's sequences, one reader per dataset layout (plug-ins), all giving
:class:`~caftrack.bench.datasets.sequence.Sequence` objects.

=========  =====================================================================  ==========================
name       layout                                                                 module
=========  =====================================================================  ==========================
otb        OTB-2013 / OTB-100 targets (``<Seq>/img``, ``groundtruth_rect.txt``)   :mod:`.otb`, :mod:`caftrack.io.otb`
folders    OTB-style folders of any name (``img/`` and a ground truth)            :mod:`.otb`
uav123     ``data_seq/UAV123/<seq>`` + ``anno/UAV123/<seq>.txt``, NaN rows        :mod:`.uav123`
lasot      ``<class>/<class>-<n>/img``, ``groundtruth.txt``, occlusion flags      :mod:`.lasot`
got10k     ``<split>/GOT-10k_*/``, ``absence.label``, ``cover.label``, meta       :mod:`.got10k`
vot        ``<seq>/color``, ``groundtruth.txt`` (rectangles or polygons)           :mod:`.vot`
=========  =====================================================================  ==========================

:func:`detect_dataset` names the layout of a folder (the order of :data:`DETECTION_ORDER`: the
most specific first); :func:`available_sequences` lists a layout's sequences with the folders it
skipped and why; :func:`load_dataset` loads them. The OTB loaders keep their names here
(``load_otb``, ``load_otb_sequence``, ``load_folder_sequence``, ``Sequence``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Iterable, NamedTuple

from ...foundation.errors import DatasetError
from ...io import otb as otb_files
from . import got10k, lasot, uav123, vot
from .otb import load_folder_sequence, load_otb, load_otb_sequence
from .sequence import BENCHMARKS, Sequence

__all__ = ["BENCHMARKS", "DATASETS", "Sequence", "available_sequences", "detect_dataset", "load_dataset",
           "load_folder_sequence", "load_otb", "load_otb_sequence"]


class Layout(NamedTuple):
    """One dataset reader: whether a folder is in its layout, its sequences (and what it skipped,
    with why), and one sequence by name."""

    detect: Callable[[Path], bool]
    available: Callable[[Path], tuple[list[str], dict[str, str]]]
    load: Callable[[Path, str], Sequence]


def _otb_detect(root: Path) -> bool:
    return any((d / "img").is_dir() for d in root.iterdir() if d.is_dir())


def _otb_load(root: Path, name: str) -> Sequence:
    return load_otb_sequence(root, name, attributes="otb100" if name not in otb_files.otb2013_frames() else "otb2013")


_OTB = Layout(_otb_detect, otb_files.available_targets, _otb_load)

#: dataset name -> its reader (``otb`` and ``folders`` share one: OTB targets keep their frame ranges)
DATASETS: dict[str, Layout] = {
    "otb": _OTB,
    "folders": _OTB,
    "uav123": Layout(uav123.detect, uav123.available, uav123.load),
    "lasot": Layout(lasot.detect, lasot.available, lasot.load),
    "got10k": Layout(got10k.detect, got10k.available, got10k.load),
    "vot": Layout(vot.detect, vot.available, vot.load),
}
#: the order :func:`detect_dataset` tries the layouts in
DETECTION_ORDER = ("uav123", "got10k", "lasot", "vot", "folders")


def detect_dataset(root: str | os.PathLike) -> str:
    """The name of the layout of ``root`` (:data:`DETECTION_ORDER`), or :class:`DatasetError`
    saying what was looked for."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"sequences root {root} is not a folder")
    for name in DETECTION_ORDER:
        if DATASETS[name].detect(root):
            return name
    raise DatasetError(f"{root}: no dataset layout recognised (looked for UAV123's data_seq/ + anno/, GOT-10k's "
                       "absence.label, LaSOT's full_occlusion.txt, VOT's color/ or sequence file, OTB's img/); "
                       "pass --dataset")


def check_dataset(name: str) -> str:
    """``name`` if it is a dataset of :data:`DATASETS`, else :class:`DatasetError` listing them."""
    if name not in DATASETS:
        raise DatasetError(f"unknown dataset {name!r}; one of {', '.join(DATASETS)}")
    return name


def available_sequences(root: str | os.PathLike, dataset: str) -> tuple[list[str], dict[str, str]]:
    """``(names, skipped)``: every sequence the ``dataset`` reader finds under ``root``, and the
    folders or annotations it skipped with the reason."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"sequences root {root} is not a folder")
    return DATASETS[check_dataset(dataset)].available(root)


def load_dataset(root: str | os.PathLike, dataset: str, names: Iterable[str] | None = None) -> list[Sequence]:
    """The sequences ``names`` (default: every one :func:`available_sequences` finds) of ``root``
    read as ``dataset``; :class:`DatasetError` when there are none."""
    root = Path(root)
    reader = DATASETS[check_dataset(dataset)]
    if names is None:
        found, skipped = available_sequences(root, dataset)
        if not found:
            why = "; ".join(f"{d}: {r}" for d, r in list(skipped.items())[:5])
            raise DatasetError(f"no sequences to run: {root} holds no {dataset} sequence"
                               + (f" (skipped {why})" if why else ""))
        names = found
    return [reader.load(root, n) for n in names]
