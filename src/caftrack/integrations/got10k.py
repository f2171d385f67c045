"""The got10k toolkit (``got10k`` 0.1.3) runs caftrack trackers.

* :class:`Got10kTracker` is a ``got10k.trackers.Tracker`` around any registry tracker
  (:func:`caftrack.registry.make_tracker`): got10k hands it PIL RGB images and boxes
  ``(left, top, width, height)``, it answers with a box as a numpy array. The box is passed
  through as given: got10k's GOT-10k and LaSOT readers give 0-based boxes, which is caftrack's
  convention; its OTB reader gives the annotation files' 1-based numbers as they are (so does
  every got10k tracker, and the results are scored in that same frame);
* :func:`local_otb_experiment` is got10k's ``ExperimentOTB`` (its OTB sequence reader, run loop,
  ``report()`` and plots) over the OTB sequence folders at hand. ``ExperimentOTB.__init__``
  always builds ``OTB(root, version, download=True)``, which downloads every sequence of the
  benchmark that is missing; here the same reader is built with ``download=False`` over a
  folder holding only the chosen sequences (symbolic links), so nothing is fetched;
* :func:`experiment` is the same ``ExperimentOTB`` over any dataset object, e.g. a
  :class:`Got10kOTBDataset` of caftrack sequences (the OTB toolkit's frame ranges) or of a
  toolkit ``annotations`` folder alone (to ``report()`` on published results).

got10k scores OTB differently from the OTB toolkit (and from ``caftrack score``, which follows
the toolkit): docs/got10k-vs-otb-toolkit.md gives the rules and the measured differences.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..foundation.boxes import as_box
from ..foundation.errors import CaftrackError, DatasetError
from ..foundation.interface import Tracker, TrackResult
from ..registry import RECOMMENDED


def _got10k() -> tuple[Any, Any]:
    try:
        import got10k.trackers  # noqa: F401
        from got10k.datasets import OTB
        from got10k.experiments import ExperimentOTB
    except ImportError as exc:
        raise CaftrackError(f"the got10k integration needs got10k ({exc}); pip install 'caftrack[toolkits]'") from None
    return OTB, ExperimentOTB


def _base() -> Any:
    try:
        from got10k.trackers import Tracker as Got10kBase
    except ImportError:  # pragma: no cover - the class below is only usable with got10k
        return object
    return Got10kBase


_Base: Any = _base()


class Got10kTracker(_Base):
    """A got10k tracker running caftrack's ``name`` (registry name or variant).

    ``seed`` and ``threads`` go to :func:`~caftrack.registry.make_tracker`; a fresh tracker is
    made on every ``init`` (got10k calls it once per sequence). ``last_result`` keeps the last
    :class:`~caftrack.foundation.interface.TrackResult` (confidence, CAF fusion weights).
    """

    def __init__(self, name: str = RECOMMENDED, seed: int = 0, threads: int | None = None, label: str | None = None):
        from ..registry import parse

        _got10k()  # without got10k: the install hint, not object.__init__'s TypeError
        spec = parse(name)
        self.tracker_name = spec.name
        self.seed = int(seed)
        self.threads = threads
        self._tracker: Tracker | None = None
        self.last_result: TrackResult | None = None
        # got10k names the results folder after .name; a CAF run is deterministic given its seed
        super().__init__(name=label or spec.name, is_deterministic=True)

    @staticmethod
    def to_bgr(image) -> np.ndarray:
        """A PIL image (got10k converts frames to RGB) as caftrack's uint8 BGR array."""
        arr = np.asarray(image)
        if arr.dtype != np.uint8:
            arr = arr.astype(np.uint8)
        if arr.ndim == 2:
            return np.ascontiguousarray(np.repeat(arr[:, :, None], 3, axis=2))
        return np.ascontiguousarray(arr[:, :, 2::-1])

    def init(self, image, box) -> None:
        from ..registry import make_tracker

        self._tracker = make_tracker(self.tracker_name, seed=self.seed, threads=self.threads)
        self._tracker.init(self.to_bgr(image), as_box(box))

    def update(self, image) -> np.ndarray:
        if self._tracker is None:
            raise CaftrackError("Got10kTracker.update before init")
        self.last_result = self._tracker.update(self.to_bgr(image))
        return np.asarray(self.last_result.box, dtype=float)


class Got10kOTBDataset:
    """A got10k-style OTB dataset object (what ``ExperimentOTB`` iterates): ``seq_names``,
    ``len``, and ``[i]`` / ``[name]`` -> ``(img_files, anno)`` with ``anno`` the annotation's
    1-based ``x, y, w, h`` numbers (what got10k's own OTB reader gives).

    :meth:`from_sequences` takes caftrack :class:`~caftrack.bench.datasets.Sequence` objects, so
    the frames are the OTB toolkit's OPE frames (Tiger1 from image 6, as published results);
    :meth:`from_annotations` takes a toolkit ``annotations`` folder and no images, which is
    enough for ``ExperimentOTB.report()`` on results made elsewhere (published ones).
    """

    def __init__(self, names, annos, img_files=None):
        self.seq_names = list(names)
        self._annos = [np.asarray(a, dtype=float).reshape(-1, 4) for a in annos]
        self._imgs = [list(f) for f in img_files] if img_files is not None else [[] for _ in self.seq_names]
        if not self.seq_names:
            raise DatasetError("a got10k dataset needs at least one sequence")

    @classmethod
    def from_sequences(cls, sequences) -> "Got10kOTBDataset":
        from ..foundation.boxes import to_otb

        seqs = list(sequences)
        annos = [np.array([to_otb(b) for b in s.ground_truth]) for s in seqs]
        return cls([s.name for s in seqs], annos, [[str(p) for p in s.frames] for s in seqs])

    @classmethod
    def from_annotations(cls, annotations: str | os.PathLike, names: Iterable[str]) -> "Got10kOTBDataset":
        from ..foundation.boxes import to_otb
        from ..io.otb import annotation_ground_truth

        names = list(names)
        annos = [np.array([to_otb(b) for b in annotation_ground_truth(annotations, n)]) for n in names]
        return cls(names, annos)

    def __len__(self) -> int:
        return len(self.seq_names)

    def __getitem__(self, index):
        if isinstance(index, str):
            if index not in self.seq_names:
                raise DatasetError(f"sequence {index} not in this dataset")
            index = self.seq_names.index(index)
        return self._imgs[index], self._annos[index].copy()

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]


def experiment(dataset, result_dir: str | os.PathLike, report_dir: str | os.PathLike, version="local"):
    """got10k's ``ExperimentOTB`` (run loop, ``report()``, plots) over ``dataset`` (e.g. a
    :class:`Got10kOTBDataset`); folders ``result_dir/OTB<version>``, ``report_dir/OTB<version>``."""
    base: Any = _got10k()[1]

    class DatasetExperimentOTB(base):
        def __init__(self):  # replaces ExperimentOTB.__init__, which downloads
            self.dataset = dataset
            self.result_dir = os.path.join(str(result_dir), "OTB" + str(version))
            self.report_dir = os.path.join(str(report_dir), "OTB" + str(version))
            self.nbins_iou = 21
            self.nbins_ce = 51

    return DatasetExperimentOTB()


def link_otb_subset(root: str | os.PathLike, names: Iterable[str], folder: str | os.PathLike) -> Path:
    """A folder of symbolic links ``folder/<Seq> -> root/<Seq>`` for ``names`` (OTB folder names)."""
    root, folder = Path(root), Path(folder)
    names = list(names)
    for n in names:  # a name is one folder of root, never a path: no link may leave ``folder``
        if not n or n in (".", "..") or "/" in n or "\\" in n or Path(n).is_absolute():
            raise DatasetError(f"sequence {n!r}: a sequence is named by its folder under {root}, not a path")
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        src = root / n
        if not (src / "img").is_dir():
            raise DatasetError(f"sequence {n}: {src}/img not found")
        dst = folder / n
        if not dst.exists():
            os.symlink(src.resolve(), dst)
    return folder


def local_otb_experiment(
    root: str | os.PathLike,
    result_dir: str | os.PathLike,
    report_dir: str | os.PathLike,
    names: Iterable[str] | None = None,
    version=2015,
):
    """got10k's ``ExperimentOTB`` over the sequences at hand, never downloading.

    ``root`` is an OTB folder (``<Seq>/img``, ``groundtruth_rect*.txt``). With ``names``, a
    folder of links to just those sequences is made beside ``report_dir`` and read instead.
    Results go to ``result_dir/OTB<version>/<tracker>/`` (got10k's layout), reports to
    ``report_dir/OTB<version>/<tracker>/performance.json`` and its plots.
    """
    OTB, _ = _got10k()
    root = Path(root)
    if names is not None:
        names = list(names)
        key = hashlib.sha256("\n".join(names).encode()).hexdigest()[:12]  # one folder per subset
        root = link_otb_subset(root, names, Path(report_dir).parent / f"otb-subset-{key}")
    with contextlib.redirect_stdout(io.StringIO()):  # got10k prints a line per sequence it does not find
        dataset = OTB(str(root), version, download=False)
    if len(dataset) == 0:
        raise DatasetError(f"got10k's OTB reader found no sequence of OTB{version} in {root}")
    return experiment(dataset, result_dir, report_dir, version)
