"""``caftrack trackers``: every tracker name the registry knows, with what it is: the CAF presets
(read from their data files, :mod:`caftrack.presets`: version, parent, description) and the
baselines. Any of them takes CAF overrides in brackets (``caf-plus[motion.velocity=0.0]``)."""

from __future__ import annotations

import click

from .. import presets
from ..registry import ENTRIES, RECOMMENDED


@click.command("trackers")
def trackers():
    """List the tracker names (CAF presets with their version and parent, then the baselines)."""
    table = presets.presets()
    width = max(len(n) for n in ENTRIES)
    for name, entry in ENTRIES.items():
        p = table.get(name)
        if p is not None:
            where = f"{p.version}, over {p.parent}" if p.parent else p.version
            mark = "  (recommended)" if name == RECOMMENDED else ""
            click.echo(f"{name:<{width}}  {entry.description} [{where}]{mark}")
        else:
            click.echo(f"{name:<{width}}  {entry.description}")
