"""Robustness as a number (issue 28 item 4): targets below 0.40 AUC, the worst three, and the failed
ones another tracker holds above 0.55, on hand-made per-target AUCs; and in caftrack report."""

from __future__ import annotations

from caftrack.bench.robustness import robustness


def test_counts_failures_worst_three_and_those_others_hold():
    auc = {"A": 0.72, "B": 0.39, "C": 0.05, "D": 0.40, "E": 0.61}
    csrt = {"B": 0.68, "C": 0.30}
    nano = {"C": 0.549, "E": 0.9}
    r = robustness(auc, [csrt, nano])
    assert r.n == 5 and r.failed == ("C", "B")  # 0.40 itself is not below 0.40
    assert r.worst == (("C", 0.05), ("B", 0.39), ("D", 0.40))
    assert r.held_by_others == ("B",)  # C: 0.30 and 0.549 are below 0.55
    assert r.cell() == "2 of 5 below 0.40; worst: C 0.05, B 0.39, D 0.40"
    sub = robustness(auc, [csrt], names=["A", "E"])
    assert sub.failed == () and sub.worst == (("E", 0.61), ("A", 0.72)) and sub.n == 2
    assert robustness({}, []).cell() == "0 of 0 below 0.40; worst: -"


def test_the_report_has_a_robustness_table(tmp_path):
    import numpy as np

    from caftrack.bench.report import robustness_rows
    from caftrack.bench.scoring import score_sequence

    class Score:  # the two fields robustness_rows reads of a report's column
        def __init__(self, name, per):
            self.name = name
            self.score = type("S", (), {"sequences": per})()

    gt = np.array([[10.0, 10.0, 20.0, 20.0]] * 5)
    good = score_sequence("S", gt, gt)
    bad = score_sequence("S", gt + np.array([200.0, 0, 0, 0]), gt)
    assert good.auc > 0.9 and bad.auc < 0.40  # the toolkit's 21 thresholds: lost on every frame is 4/21
    cols = [Score("t1", {"S1": good, "S2": bad}), Score("t2", {"S1": bad, "S2": good})]
    rows = robustness_rows(cols, ["S1", "S2"])
    assert rows[0][:3] == ["t1", "1 of 2", "S2"] and rows[0][3] == f"S2 {bad.auc:.2f}, S1 {good.auc:.2f}"
    assert rows[0][4] == "S2"  # t2 holds it
    assert rows[1][2] == "S1"
