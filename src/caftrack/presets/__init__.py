"""The CAF trackers' presets as versioned data: one TOML file per preset in this folder.

A preset file ``<name>.toml`` (the name is the file's stem, the registry name) holds:

* ``description``: one line (the CLI's tracker list, the registry);
* ``version``: the caftrack release it shipped in;
* ``parent``: the preset its ``[settings]`` are a diff over (none: ``CAFConfig()``, the paper's
  values); each setting's reason is the comment above it;
* ``order``: its place in listings and reports;
* ``fixture``: the file of ``tests/fixtures`` that pins its boxes on the bundled clip (seed 0,
  threads 1; ``file:label`` for a file of several trackers' rows);
* ``[settings]``: ``CAFConfig`` keys (``"motion.velocity" = 0.5``); arrays are tuples.

Old presets stay runnable under their names (pytracking keeps ``dimp50_vot18`` and
``dimp50_vot19`` as sibling parameter files): when a release changes ``caf-plus``, its file is
first copied to ``caf-plus-<version>.toml``. :func:`settings` resolves a preset's chain of parents
into one diff over ``CAFConfig()``. Only the standard library reads them (``tomllib``).
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from importlib import resources
from typing import Any

from ..foundation.errors import ConfigError

#: the keys a preset file may hold besides ``[settings]``
FIELDS = ("description", "version", "parent", "order", "fixture")


@dataclass(frozen=True)
class Preset:
    """One preset file (module docstring); ``diff`` is its ``[settings]`` over ``parent``."""

    name: str
    description: str
    version: str
    parent: str | None
    order: int
    fixture: str
    diff: dict[str, Any]


def format_value(value: Any) -> str:
    """A setting's value as a tracker name writes it: ``true`` / ``false``, tuples in parentheses
    without spaces, strings bare, numbers by ``repr`` (``caf-plus[fusion.cascade=(gray,gradient)]``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "(" + ",".join(format_value(v) for v in value) + ")"
    return value if isinstance(value, str) else repr(value)


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _read(name: str, text: str) -> Preset:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"preset {name}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - set(FIELDS) - {"settings"})
    missing = [k for k in FIELDS if k != "parent" and k not in data]
    if unknown or missing:
        raise ConfigError(f"preset {name}: " + (f"unknown key {unknown[0]!r}" if unknown else f"no {missing[0]!r}"))
    diff = data.get("settings", {})
    if not isinstance(diff, dict):
        raise ConfigError(f"preset {name}: [settings] must be a table of CAFConfig keys")
    return Preset(name, str(data["description"]), str(data["version"]), data.get("parent"), int(data["order"]),
                  str(data["fixture"]), {k: _tuples(v) for k, v in diff.items()})


@functools.lru_cache(maxsize=1)
def presets() -> dict[str, Preset]:
    """Every preset shipped in this folder, name -> :class:`Preset`, in listing order."""
    found = []
    for entry in resources.files(__package__).iterdir():
        if entry.name.endswith(".toml"):
            found.append(_read(entry.name[: -len(".toml")], entry.read_text(encoding="utf-8")))
    by_name = {p.name: p for p in sorted(found, key=lambda p: (p.order, p.name))}
    for p in by_name.values():
        if p.parent is not None and p.parent not in by_name:
            raise ConfigError(f"preset {p.name}: parent {p.parent!r} is not a preset")
    return by_name


def settings(name: str) -> dict[str, Any]:
    """Preset ``name``'s settings as one diff over ``CAFConfig()``: its parents' diffs, oldest
    first, then its own (a later value of a key replaces an earlier one)."""
    table = presets()
    if name not in table:
        raise ConfigError(f"unknown preset {name!r}; presets: {', '.join(table)}")
    chain: list[Preset] = []
    p: Preset | None = table[name]
    while p is not None:
        if p in chain:
            raise ConfigError(f"preset {name}: its parents loop ({' -> '.join(q.name for q in chain)})")
        chain.append(p)
        p = table[p.parent] if p.parent else None
    out: dict[str, Any] = {}
    for q in reversed(chain):
        out.update(q.diff)
    return out


__all__ = ["Preset", "format_value", "presets", "settings"]
