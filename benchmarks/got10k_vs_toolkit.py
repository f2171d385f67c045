"""How far got10k's OTB scores are from the OTB toolkit's (``caftrack score``) on the same files.

For each published tracker in ``SHARED/data/otb/results`` (13 trackers, the 51 OTB-2013 targets)
the script scores the very same result files twice:

* **got10k**: ``got10k.experiments.ExperimentOTB.report()`` (got10k 0.1.3's own code), over a
  :class:`caftrack.integrations.got10k.Got10kOTBDataset` of the toolkit's annotations (the OPE
  frames: Tiger1 from image 6, as the published files);
* **toolkit**: :func:`caftrack.bench.scoring.score_results_dir`, the OTB toolkit v1.0 rules.

and splits the difference into its two causes by scoring a third time with got10k's metric code
on boxes repaired by the toolkit's rule (NaN / w<=0 / h<=0 rows take the previous box):
``repair`` = got10k - got10k-on-repaired boxes, ``grid`` = got10k-on-repaired - toolkit (the
threshold grid ``linspace(0, 1, 21)`` vs MATLAB's ``0:0.05:1`` and got10k's ``+eps`` in the IoU
denominator). Writes ``OUT/got10k_vs_toolkit.csv`` (one row per tracker and target) and prints
the Markdown tables of docs/got10k-vs-otb-toolkit.md.

    python benchmarks/got10k_vs_toolkit.py [--shared ../shared] [--out /tmp/got10k-vs-toolkit]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import shutil
import tempfile
from pathlib import Path

import numpy as np

TOL = 1e-9


def _d(v: float) -> str:
    """A difference to 4 decimals, ``0`` when it is below half the last digit (no ``-0.0000``)."""
    return "0" if abs(v) < 5e-5 else f"{v:+.4f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "got10k-vs-toolkit")
    ap.add_argument("--subset", default="otb2013", help="otb2013 (51 targets) or a comma list")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    from got10k.utils.metrics import center_error, rect_iou

    from caftrack.bench.scoring import _repair, score_results_dir
    from caftrack.foundation.boxes import from_otb, to_otb
    from caftrack.integrations.got10k import Got10kOTBDataset, experiment
    from caftrack.io.otb import otb_names

    otb = args.shared / "data" / "otb"
    ann, published = otb / "annotations", otb / "results"
    names = otb_names(args.subset)
    trackers = sorted(d.name for d in published.iterdir() if d.is_dir())
    args.out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="got10k-vs-toolkit-"))
    try:
        # got10k's layout: result_dir/OTB<version>/<tracker>/<Seq>.txt, the published files as they are
        res_root = work / "results" / "OTBlocal"
        for t in trackers:
            (res_root / t).mkdir(parents=True)
            for n in names:
                shutil.copyfile(published / t / f"{n}.txt", res_root / t / f"{n}.txt")
        dataset = Got10kOTBDataset.from_annotations(ann, names)
        exp = experiment(dataset, work / "results", work / "reports")
        with contextlib.redirect_stdout(io.StringIO()):
            perf = exp.report(trackers)

        rows = []
        thr_iou, thr_ce = np.linspace(0, 1, 21), np.arange(51)
        for t in trackers:
            ts = score_results_dir(published / t, ann, subset=names, attributes="otb2013")
            for i, n in enumerate(names):
                g = perf[t]["seq_wise"][n]
                c = ts.sequences[n]
                _, anno = dataset[n]
                raw = np.loadtxt(res_root / t / f"{n}.txt", delimiter=",").reshape(-1, 4)
                gt0 = np.array([from_otb(b) for b in anno])
                rep = np.array([to_otb(b) for b in _repair(np.array([from_otb(b) for b in raw]), gt0)])
                ious, ces = rect_iou(rep, anno), center_error(rep, anno)
                rs = (ious[:, None] > thr_iou[None, :]).mean(0)
                rp = (ces[:, None] <= thr_ce[None, :]).mean(0)
                bad = int((np.isnan(raw).any(1) | (raw[:, 2] <= 0) | (raw[:, 3] <= 0))[1:].sum())
                rows.append({
                    "tracker": t, "sequence": n, "frames": len(anno), "repaired_rows": bad,
                    "got10k_auc": g["success_score"], "toolkit_auc": c.auc, "repaired_auc": float(rs.mean()),
                    "got10k_p20": g["precision_score"], "toolkit_p20": c.precision20, "repaired_p20": float(rp[20]),
                })
            o = ts.overall()
            rows.append({
                "tracker": t, "sequence": "OVERALL", "frames": sum(len(dataset[n][1]) for n in names),
                "repaired_rows": sum(r["repaired_rows"] for r in rows if r["tracker"] == t),
                "got10k_auc": perf[t]["overall"]["success_score"], "toolkit_auc": o.auc,
                "repaired_auc": float(np.mean([r["repaired_auc"] for r in rows
                                               if r["tracker"] == t and r["sequence"] != "OVERALL"])),
                "got10k_p20": perf[t]["overall"]["precision_score"], "toolkit_p20": o.precision20,
                "repaired_p20": float(np.mean([r["repaired_p20"] for r in rows
                                               if r["tracker"] == t and r["sequence"] != "OVERALL"])),
            })
    finally:
        shutil.rmtree(work, ignore_errors=True)

    path = args.out / "got10k_vs_toolkit.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})

    print(f"{len(trackers)} trackers x {len(names)} targets; rows in {path}\n")
    print("| tracker | rows repaired | AUC got10k | AUC toolkit | diff | of which repair | of which grid "
          "| P@20 got10k | P@20 toolkit | diff | of which repair | of which grid |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in (r for r in rows if r["sequence"] == "OVERALL"):
        da, dp = r["got10k_auc"] - r["toolkit_auc"], r["got10k_p20"] - r["toolkit_p20"]
        print(f"| {r['tracker']} | {r['repaired_rows']} | {r['got10k_auc']:.4f} | {r['toolkit_auc']:.4f} | {_d(da)} | "
              f"{_d(r['got10k_auc'] - r['repaired_auc'])} | {_d(r['repaired_auc'] - r['toolkit_auc'])} | "
              f"{r['got10k_p20']:.4f} | {r['toolkit_p20']:.4f} | {_d(dp)} | "
              f"{_d(r['got10k_p20'] - r['repaired_p20'])} | {_d(r['repaired_p20'] - r['toolkit_p20'])} |")
    seq = [r for r in rows if r["sequence"] != "OVERALL"]
    clean = [r for r in seq if r["repaired_rows"] == 0]
    print()
    for label, sel in (("all", seq), ("no repaired rows", clean)):
        da = np.array([abs(r["got10k_auc"] - r["toolkit_auc"]) for r in sel])
        dp = np.array([abs(r["got10k_p20"] - r["toolkit_p20"]) for r in sel])
        dg = np.array([abs(r["repaired_auc"] - r["toolkit_auc"]) for r in sel])
        worst = max(sel, key=lambda r: abs(r["got10k_auc"] - r["toolkit_auc"]))
        print(f"- per target ({label}, {len(sel)}): |AUC diff| max {da.max():.4f} (mean {da.mean():.5f}, "
              f"{int((da > TOL).sum())} nonzero; worst {worst['tracker']}/{worst['sequence']}), "
              f"|P@20 diff| max {dp.max():.4f} ({int((dp > TOL).sum())} nonzero); "
              f"grid part |AUC| max {dg.max():.5f} ({int((dg > TOL).sum())} nonzero)")


if __name__ == "__main__":
    main()
