"""``caftrack report RUNS``: the paper's Tables 1-2 (precision at 20 px, success AUC; score/rank,
best in bold), OTB success/precision plots (Figs. 4-5), per-sequence scores, speed, seed spread
and fusion-weight curves (Fig. 7) from a ``caftrack bench`` run folder. See
:mod:`caftrack.bench.report`.
"""

from __future__ import annotations

from pathlib import Path

import click


@click.command("report")
@click.argument("runs", type=click.Path(path_type=Path))
@click.option("--published", multiple=True, type=click.Path(path_type=Path),
              help="Folder of published results, one sub-folder per tracker (repeatable).")
@click.option("--annotations", default=None, type=click.Path(path_type=Path),
              help="Toolkit annotations folder (<Seq>.txt) for the ground truth.")
@click.option("--root", default=None, type=click.Path(path_type=Path),
              help="Sequences folder for the ground truth (default: the one in RUNS/manifest.json).")
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Report folder.")
@click.option("--fusion-seqs", default="",
              help="Comma list of sequences whose CAF fusion weights to plot (e.g. CarDark).")
@click.option("--no-plots", is_flag=True, help="Skip the success/precision PNGs.")
@click.option("--no-html", is_flag=True, help="Skip OUT/index.html (with its thumbnails and fusion plots).")
def report(runs, published, annotations, root, out, fusion_seqs, no_plots, no_html):
    """Score RUNS (plus --published trackers on the same sequences) and write OUT/report.md and
    OUT/index.html (a self-contained page: plots, tables, thumbnails, fusion weights)."""
    from ..bench.report import build_report, fusion_notes, write_report

    rep = build_report(runs, published=published, annotations=annotations, root=root)
    seqs = list(dict.fromkeys(s.strip() for s in fusion_seqs.split(",") if s.strip()))
    for note in fusion_notes(rep, runs, seqs) if seqs else []:
        click.echo(f"note: --fusion-seqs: {note}", err=True)
    warning = rep.versions_warning()
    if warning:
        click.echo(f"warning: {warning}", err=True)
    for note in rep.notes:
        if "changed after bench wrote them" in note:
            click.echo(f"warning: {note}", err=True)
    path = write_report(rep, out, runs=runs, fusion_seqs=seqs, plots=not no_plots)
    click.echo(f"{len(rep.columns)} trackers on {len(rep.sequences)} sequences: {path}")
    if not no_html:
        from ..bench.html_report import write_html

        page = write_html(rep, out, runs=runs, root=root, annotations=annotations, fusion_seqs=seqs,
                          plots=not no_plots)
        click.echo(f"page: {page}")
