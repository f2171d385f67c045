"""Acceptance: published OTB-2013 OPE results scored against the toolkit annotations give the
published numbers (OTB-2013 paper: CSK, Struck; MDNet paper: MDNet), +-0.001."""

import json

import pytest

from caftrack.bench.scoring import score_results_dir
from caftrack.cli import main

PUBLISHED = {  # tracker: (AUC, precision@20 px), OPE on the 51 OTB-2013 targets
    "CSK": (0.398, 0.545),
    "Struck": (0.474, 0.656),
    "MDNet": (0.708, 0.948),
}


@pytest.fixture(scope="module")
def otb(shared_dir):
    otb = shared_dir / "data" / "otb"
    if not (otb / "results").is_dir() or not (otb / "annotations").is_dir():
        pytest.skip(f"{otb}/results or {otb}/annotations not found")
    return otb


@pytest.mark.slow
@pytest.mark.parametrize("tracker", sorted(PUBLISHED))
def test_published_results_reproduce_published_scores(otb, tracker):
    ts = score_results_dir(otb / "results" / tracker, otb / "annotations")
    o = ts.overall()
    auc, p20 = PUBLISHED[tracker]
    assert o.n_sequences == 51
    assert abs(o.auc - auc) <= 0.001 + 1e-9, o.auc
    assert abs(o.precision20 - p20) <= 0.001 + 1e-9, o.precision20
    # the quirky sequences are aligned: Tiger1 = frames 6-354, David = 300-770, Football1 = 1-74
    assert len(ts.sequences["Tiger1"].ious) == 349
    assert len(ts.sequences["David"].ious) == 471
    assert len(ts.sequences["Football1"].ious) == 74
    assert len(ts.sequences["Jogging-1"].ious) == len(ts.sequences["Jogging-2"].ious) == 307
    assert ts.attribute_counts() == {"IV": 25, "OPR": 39, "SV": 28, "OCC": 29, "DEF": 19, "MB": 12,
                                     "FM": 17, "IPR": 31, "OV": 6, "BC": 21, "LR": 4}


@pytest.mark.slow
def test_cli_scores_published_struck(otb, capsys):
    rc = main(["score", str(otb / "results" / "Struck")])  # annotations found as ../../annotations
    out = capsys.readouterr().out
    assert rc == 0
    overall = next(ln for ln in out.splitlines() if ln.startswith("ALL"))
    assert overall.split()[-3:] == ["51", "0.474", "0.656"]
    # Struck's attribute AUCs in the OTB-2013 paper (Fig. 2 legends), e.g. occlusion 0.413, LR 0.372
    rows = {ln.split()[0]: ln.split() for ln in out.splitlines()[2:]}
    assert rows["OCC"][-2] == "0.413" and rows["LR"][-2] == "0.372" and rows["IV"][-2] == "0.428"
    rc = main(["score", str(otb / "results" / "Struck"), "--annotations", str(otb / "annotations"),
               "--subset", "Tiger1,David", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and set(data["sequences"]) == {"Tiger1", "David"}
