"""``caftrack score RESULTS_DIR``: OTB one-pass evaluation of a folder of ``<Seq>.txt`` results.

Prints the overall AUC (area under the success plot) and precision at 20 px, then one row per
OTB attribute, using the official toolkit v1.0 rules (:mod:`caftrack.bench.scoring`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from ..foundation.errors import DatasetError
from ..io.otb import ATTRIBUTE_NAMES, ATTRIBUTES, annotation_folders


def _default_annotations(results_dir: Path) -> Path:
    """``RESULTS_DIR/../annotations``, or ``RESULTS_DIR/../../annotations`` (``results/<Tracker>``):
    :func:`caftrack.io.otb.annotation_folders` of the results' parent."""
    found = annotation_folders(results_dir.parent)
    if not found:
        raise DatasetError(
            f"no annotations folder next to {results_dir} (looked for ../annotations); pass --annotations DIR"
        )
    return found[0]


def _num(v: float):
    return None if math.isnan(v) else round(float(v), 6)


def _as_json(ts, subset: str) -> dict:
    o = ts.overall()
    out = {
        "tracker": ts.tracker,
        "subset": subset,
        "overall": {
            "n_sequences": o.n_sequences,
            "auc": _num(o.auc),
            "precision20": _num(o.precision20),
            "success": [_num(v) for v in o.success],
            "precision": [_num(v) for v in o.precision],
        },
        "attributes": {},
        "sequences": {
            n: {"auc": _num(s.auc), "precision20": _num(s.precision20), "frames": int(len(s.ious))}
            for n, s in ts.sequences.items()
        },
    }
    for code in ATTRIBUTES:
        c = ts.attribute(code)
        out["attributes"][code] = {
            "name": ATTRIBUTE_NAMES[code],
            "n_sequences": c.n_sequences,
            "auc": _num(c.auc),
            "precision20": _num(c.precision20),
        }
    return out


def _table(ts) -> str:
    o = ts.overall()
    lines = [
        f"{ts.tracker}: OPE on {o.n_sequences} sequences",
        f"{'':5s} {'':24s} {'n':>3s} {'AUC':>6s} {'P@20':>6s}",
        f"{'ALL':5s} {'overall':24s} {o.n_sequences:3d} {o.auc:6.3f} {o.precision20:6.3f}",
    ]
    for code in ATTRIBUTES:
        c = ts.attribute(code)
        if c.n_sequences:
            nums = f"{c.auc:6.3f} {c.precision20:6.3f}"
        else:
            nums = f"{'-':>6s} {'-':>6s}"
        lines.append(f"{code:5s} {ATTRIBUTE_NAMES[code]:24s} {c.n_sequences:3d} {nums}")
    return "\n".join(lines)


@click.command("score")
@click.argument("results_dir", type=click.Path(path_type=Path))
@click.option("--annotations", type=click.Path(path_type=Path), default=None,
              help="Folder of toolkit <Seq>.txt ground truth [default: RESULTS_DIR/../annotations].")
@click.option("--subset", default="available", show_default=True,
              help="available (every target with both a results file and ground truth, as bench's default), "
                   "otb2013, otb100, or a comma list of sequence names.")
@click.option("--attributes", type=click.Choice(["otb2013", "otb100"]), default="otb2013",
              show_default=True, help="Attribute flag table.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON: overall, per-attribute and per-sequence scores.")
@click.option("--format", "fmt", type=click.Choice(["otb", "got10k", "pysot"]), default="otb", show_default=True,
              help="Layout of RESULTS_DIR (got10k names Jogging-1 'Jogging.1'); see caftrack export.")
def score(results_dir: Path, annotations: Path | None, subset: str, attributes: str, as_json: bool, fmt: str) -> None:
    """Score a folder of OTB results (<Seq>.txt, 1-based x,y,w,h) with the OTB toolkit's OPE rules."""
    from ..bench.scoring import score_results_dir

    if not results_dir.is_dir():
        raise DatasetError(f"results folder {results_dir} not found")
    ann = annotations if annotations is not None else _default_annotations(results_dir)
    ts = score_results_dir(results_dir, ann, subset=subset, attributes=attributes, fmt=fmt)
    if as_json:
        click.echo(json.dumps(_as_json(ts, subset), indent=2))
    else:
        click.echo(_table(ts))
