"""``caftrack export RUNS --format got10k|pysot --out DIR``: a ``caftrack bench`` run in another
toolkit's results layout (:mod:`caftrack.bench.formats`); ``caftrack score DIR/<tracker>
--format FMT`` reads it back."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("export")
@click.argument("runs", type=click.Path(path_type=Path))
@click.option("--format", "fmt", type=click.Choice(["got10k", "pysot", "otb"]), required=True, help="Target layout.")
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Folder to write <tracker>/... into.")
@click.option("--trackers", default=None, help="Comma list of tracker folders of RUNS (default: all).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Which seed's results.")
def export(runs, fmt, out, trackers, seed):
    """Copy the results of RUNS into OUT in the got10k or pysot-toolkit layout."""
    from ..bench.formats import export_run
    from ..registry import split_top_level

    names = split_top_level(trackers) if trackers else None
    summary = export_run(runs, out, fmt, trackers=names, seed=seed)
    for note in summary.notes:
        click.echo(f"note: {note}", err=True)
    click.echo(summary.line())
