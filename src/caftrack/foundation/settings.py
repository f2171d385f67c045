"""The settings machinery every component's settings are made of: typed, range-checked sections.

A component's settings are one frozen dataclass, a :class:`Section`, whose fields are declared
with :func:`setting` (default, type, range). Creating or changing a section coerces and checks
every value and raises :class:`~caftrack.foundation.errors.ConfigError` with one line naming the
field (``siamese.size_lr must be in [0, 1], got 2.0``); :meth:`Section.check` adds the rules
between one section's fields. The tracker's settings (:class:`caftrack.tracking.config.CAFConfig`)
are the sections of its loop and of the classifiers it can fuse, each declared beside the code it
configures (``classifiers/siamese.py`` holds ``SiameseConfig``).

It sits in the foundation, below the classifiers and the tracking loop, so both can declare
settings without importing each other (vot-toolkit's typed settings, attributee, are the model).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, Field, dataclass, field, fields, replace
from typing import Any, Mapping

from .errors import ConfigError


def setting(default: Any, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
            kind: type | None = None, choices: tuple[str, ...] | None = None, length: int | None = None,
            zero_or_at_least: float | None = None, items: type = float) -> Any:
    """A settings field: its default, its type (``kind``; default: the default's type) and its
    range: ``[lo, hi]`` (``lo_open``: ``(lo, hi]``), one of ``choices``, a tuple of ``length``
    values each in the range (numbers, or with ``items=str`` names), or ``zero_or_at_least``: 0 or
    at least that value."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "kind": kind, "choices": choices, "length": length,
            "zero_or_at_least": zero_or_at_least, "items": items}
    return field(default=default, metadata=meta)


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _check_number(where: str, value: Any, kind: type, meta: Mapping[str, Any]) -> Any:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where} takes {_article(kind.__name__)} {kind.__name__}, got {value!r}")
    if kind is int:
        if not isinstance(value, numbers.Integral):
            raise ConfigError(f"{where} takes an int, got {value!r}")
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {value!r}")
    lo, hi, z = meta["lo"], meta["hi"], meta["zero_or_at_least"]
    if z is not None:
        if value != 0 and not z <= value <= (hi if hi is not None else math.inf):
            raise ConfigError(f"{where} must be 0 (off) or in [{z:g}, {hi:g}], got {value!r}")
        return value
    below = lo is not None and (value <= lo if meta["lo_open"] else value < lo)
    if below or (hi is not None and value > hi):
        left = "(" if meta["lo_open"] else "["
        raise ConfigError(f"{where} must be in {left}{lo:g}, {hi:g}], got {value!r}")
    return value


def _coerce(section: str, f: Field, value: Any) -> Any:
    """``value`` of field ``f`` of ``section``, coerced to its type and checked against its range."""
    meta = f.metadata
    where = f"{section}.{f.name}" if section else f.name
    default = f.default if f.default is not MISSING else None
    kind = meta.get("kind") or type(default)
    if value is None and default is None:
        return None
    if meta.get("choices") is not None:
        if value not in meta["choices"]:
            raise ConfigError(f"{where} must be one of {', '.join(meta['choices'])}; got {value!r}")
        return str(value)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} takes true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} takes a string, got {value!r}")
        return value
    if kind is tuple:
        if not isinstance(value, (tuple, list)):
            raise ConfigError(f"{where} takes a tuple, got {value!r}")
        if meta.get("length") is not None and len(value) != meta["length"]:
            raise ConfigError(f"{where} takes {meta['length']} values, got {len(value)}")
        if meta.get("items") is str:
            for i, v in enumerate(value):
                if not isinstance(v, str):
                    raise ConfigError(f"{where}[{i}] takes a name, got {v!r}")
            return tuple(value)
        return tuple(_check_number(f"{where}[{i}]", v, float, meta) for i, v in enumerate(value))
    return _check_number(where, value, kind, meta)


@dataclass(frozen=True)
class Section:
    """Base of every settings dataclass: every value is coerced and range-checked on creation."""

    #: the section's key in :class:`CAFConfig` (error messages, dotted keys)
    KEY = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _coerce(self.KEY, f, getattr(self, f.name)))
        self.check()

    def check(self) -> None:
        """Rules between this section's fields (after each field's own range)."""

    def replace(self, **changes: Any):
        """A copy with ``changes`` applied (validated); an unknown name raises :class:`ConfigError`."""
        names = [f.name for f in fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            where = f"{self.KEY}." if self.KEY else ""
            raise ConfigError(f"unknown parameter {where}{unknown[0]}; valid: {', '.join(where + n for n in names)}")
        return replace(self, **changes)


__all__ = ["Section", "setting"]
