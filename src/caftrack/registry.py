"""Named trackers, and variants of them as data.

A **name** is a registry entry (:data:`ENTRIES`), optionally followed by parameter overrides
in brackets, the way pytracking's parameter files and run ids make variants without code::

    caf                              the paper's tracker (adaptive fusion, Eq. 1-5)
    caf-average / caf-gray / caf-gradient
                                     its ablations (fixed 0.5/0.5; one network only)
    caf-plus                         the robust preset, CAFConfig.plus() (docs/caf-plus.md)
    caf-plus-0.10, ..., caf-plus-0.1 the presets of earlier releases, each runnable as it shipped
    caf-plus[motion.velocity=0,dcf.seed_fraction=0.2]
    caf[particles.num_particles=600] any CAFConfig key (section.field), values as Python literals
    opencv-csrt, opencv-kcf, ...     the OpenCV baselines (caftrack.baselines.opencv)
    opencv-nano                      OpenCV's NanoTrack v2 (cv2.TrackerNano, the shipped ONNX files)
    nanotrack                        the same tracker run by caftrack (caftrack.baselines.nanotrack)

The CAF entries are the preset files of :mod:`caftrack.presets` (one TOML file each, a diff over
its parent); the OpenCV and NanoTrack entries are the baselines. A CAF variant's name is the
preset it was typed against, with the overridden keys in brackets; a
:class:`~caftrack.tracking.tracker.CAFTracker` built from a config alone names itself after the
preset it differs from least, with the differing keys written the same way
(:func:`caftrack.tracking.tracker.tracker_name`), so ``caf-plus[particles.num_particles=400]`` is
one name either way; a variant typed against an older preset that it equals or is nearer to
(``caf-plus-0.9[recovery.absent_below=0.13]``) keeps its typed name here.

:func:`parse` turns a name into a :class:`TrackerSpec` whose :attr:`~TrackerSpec.name` is
canonical (overrides sorted, values normalised), so that ``bench`` resumes the same folder
whatever order the overrides were typed in, and results folders are named after the variant.
The benchmark only ever uses the :class:`~caftrack.foundation.interface.Tracker` interface of what
:func:`make_tracker` returns.

``threads`` sets torch's intra-op threads for CAF (``CAFConfig.threads``; the runner passes 1
when several jobs run in parallel, to avoid oversubscription) and onnxruntime's for ``nanotrack``
(default 1); OpenCV trackers ignore it (they run on OpenCV's threads, ``cv2.setNumThreads``).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from typing import Any, Callable, Literal

from . import presets
from .foundation.errors import CaftrackError, ConfigError
from .foundation.interface import Tracker

Factory = Callable[..., Tracker]
Family = Literal["caf", "opencv", "nanotrack"]


@dataclass(frozen=True)
class Entry:
    """A registry entry: a tracker family and the settings that make this entry."""

    family: Family
    #: CAF: the preset's settings, a diff over CAFConfig() (:func:`caftrack.presets.settings`);
    #: OpenCV: {"kind": ...}
    settings: dict[str, Any] = field(default_factory=dict)
    description: str = ""


#: the tracker every "track something" entry point uses when none is named (``caftrack track``,
#: ``caftrack vot``, ``Got10kTracker``, ``make demo``): the most robust one here (README "Which tracker
#: to use"); the paper's tracker is ``caf``
RECOMMENDED = "caf-plus"

_OPENCV_KINDS = ("tld", "mil", "boosting", "kcf", "csk", "mosse", "medianflow", "csrt", "nano")

#: every tracker name the benchmark knows, in report order
ENTRIES: dict[str, Entry] = {
    **{name: Entry("caf", presets.settings(name), p.description) for name, p in presets.presets().items()},
    **{f"opencv-{k}": Entry("opencv", {"kind": k}, description=f"OpenCV {k}") for k in _OPENCV_KINDS},
    "nanotrack": Entry("nanotrack", {}, description="NanoTrack v2 run by caftrack (cv2.TrackerNano's steps)"),
}


@dataclass(frozen=True)
class TrackerSpec:
    """A parsed tracker name: registry ``base`` plus CAFConfig ``overrides``."""

    base: str
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def entry(self) -> Entry:
        return ENTRIES[self.base]

    @property
    def family(self) -> Family:
        return self.entry.family

    @property
    def name(self) -> str:
        """Canonical name: ``base`` or ``base[k1=v1,k2=v2]`` with keys sorted."""
        if not self.overrides:
            return self.base
        return f"{self.base}[{','.join(f'{k}={presets.format_value(v)}' for k, v in self.overrides)}]"

    def config(self, seed: int = 0, threads: int | None = None):
        """The :class:`~caftrack.tracking.config.CAFConfig` of a CAF spec (validated)."""
        from .tracking.config import CAFConfig

        if self.family != "caf":
            raise ConfigError(f"{self.base} is not a CAF tracker")
        changes = {**self.entry.settings, **dict(self.overrides), "seed": int(seed)}
        if threads is not None:
            changes["threads"] = int(threads)
        return CAFConfig().replace(**changes)


def _value(text: str) -> Any:
    t = text.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    if (t.startswith("(") and t.endswith(")")) or (t.startswith("[") and t.endswith("]")):
        return tuple(_value(x) for x in split_top_level(t[1:-1]))
    try:
        v = ast.literal_eval(t)
    except (ValueError, SyntaxError):
        return t  # a bare word: a string value (e.g. fusion=average)
    return v


def split_top_level(text: str, sep: str = ",") -> list[str]:
    """Split ``text`` on ``sep`` outside brackets and parentheses (tracker lists, override lists)."""
    parts: list[str] = []
    cur: list[str] = []
    depth = 0
    for ch in text:
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        if ch == sep and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts if p.strip()]


#: the deepest bracket nesting a tracker name may have (a variant's tuples go two deep)
MAX_NESTING = 8


def parse(name: str) -> TrackerSpec:
    """``"caf-plus[velocity=0]"`` -> :class:`TrackerSpec`; unknown names or parameters raise
    :class:`~caftrack.foundation.errors.ConfigError` naming them."""
    text = str(name).strip()
    base, overrides = text, {}
    depth = deepest = 0
    for ch in text:
        depth += (ch in "[(") - (ch in "])")
        deepest = max(deepest, depth)
    if deepest > MAX_NESTING:
        raise ConfigError(f"tracker {text[:40]!r}...: brackets nested {deepest} deep (at most {MAX_NESTING})")
    if "[" in text:
        if not text.endswith("]"):
            raise ConfigError(f"tracker {text!r}: overrides go in brackets at the end, "
                              "e.g. caf[particles.num_particles=600]")
        base, inner = text[:-1].split("[", 1)
        base = base.strip()
        for item in split_top_level(inner):
            if "=" not in item:
                raise ConfigError(f"tracker {text!r}: override {item!r} is not key=value")
            k, v = item.split("=", 1)
            k = k.strip()
            if "." not in k and "__" in k:  # the library's keyword spelling, particles__num_particles
                k = k.replace("__", ".", 1)
            if k in overrides:
                raise ConfigError(f"tracker {text!r}: {k} is given twice")
            overrides[k] = _value(v)
    if base not in ENTRIES:
        raise ConfigError(f"unknown tracker {base!r}; valid: {', '.join(ENTRIES)}")
    spec = TrackerSpec(base, tuple(sorted(overrides.items())))
    if overrides:
        if spec.family != "caf":
            raise ConfigError(f"tracker {text!r}: only CAF trackers take parameter overrides")
        if "seed" in overrides or "threads" in overrides:
            raise ConfigError(f"tracker {text!r}: seed and threads are set by the run, not the variant")
        from .tracking.config import section_classes

        whole = [k for k in overrides if k in section_classes()]
        if whole:  # a name must say each value: section.field keys only
            raise ConfigError(f"tracker {text!r}: {whole[0]} is a whole settings section; give its keys "
                              f"({whole[0]}.<field>=value)")
        cfg = spec.config()  # validate names and values now, not inside a worker
        # canonical values: as the config holds them (velocity=0 and velocity=0.0 are one variant)
        spec = TrackerSpec(base, tuple((k, cfg.value(k)) for k, _ in spec.overrides))
    return spec


def is_caf(name: str) -> bool:
    """Whether ``name`` is a CAF tracker (its runs log fusion weights, paper Fig. 7); False for a
    name the registry does not know (e.g. a published tracker's results folder)."""
    try:
        return parse(name).family == "caf"
    except ConfigError:
        return False


def check_names(names) -> list[str]:
    """Canonical names of ``names``, raising :class:`CaftrackError` on an unknown one."""
    return [parse(n).name for n in names]


def _caf_factory(spec: TrackerSpec) -> Factory:
    def factory(seed: int = 0, threads: int | None = None) -> Tracker:
        from .tracking.tracker import CAFTracker  # lazy: pulls in torch

        return CAFTracker(spec.config(seed, threads))

    return factory


def _opencv_factory(kind: str) -> Factory:
    def factory(seed: int = 0, threads: int | None = None) -> Tracker:
        from .baselines.opencv import OpenCVTracker

        return OpenCVTracker(kind, seed=seed)

    return factory


def _nanotrack_factory(seed: int = 0, threads: int | None = None) -> Tracker:
    from .baselines.nanotrack import NanoTrackReplica  # deterministic: no seed

    return NanoTrackReplica(threads=threads or 1)  # onnxruntime's threads (1: the faster here)


def _factory(name: str, e: Entry) -> Factory:
    if e.family == "caf":
        return _caf_factory(TrackerSpec(name))
    if e.family == "opencv":
        return _opencv_factory(e.settings["kind"])
    return _nanotrack_factory


#: name -> factory(seed, threads) for the plain registry names (tests substitute entries here)
TRACKERS: dict[str, Factory] = {n: _factory(n, e) for n, e in ENTRIES.items()}


def make_tracker(name: str, seed: int = 0, threads: int | None = None) -> Tracker:
    """A fresh tracker ``name`` (a registry name or variant) seeded with ``seed``; its ``.name`` is
    the canonical name."""
    spec = parse(name)
    if spec.overrides:
        tracker = _caf_factory(spec)(seed=seed, threads=threads)
    else:
        tracker = TRACKERS[spec.base](seed=seed, threads=threads)
    try:
        tracker.name = spec.name
    except AttributeError:  # pragma: no cover - a read-only name property
        pass
    return tracker


__all__ = ["ENTRIES", "Entry", "TrackerSpec", "TRACKERS", "check_names", "is_caf", "make_tracker", "parse",
           "split_top_level", "CaftrackError"]
