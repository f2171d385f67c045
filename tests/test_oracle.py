"""The oracles of :mod:`caftrack.bench.oracle` against values worked out by hand (OTB rules: frame 1
is repaired to the truth, success counts IoU > t over the 21 thresholds 0:0.05:1, precision counts
centre errors <= 20 px)."""

from __future__ import annotations

import numpy as np
import pytest

from caftrack.bench.oracle import frame_oracle, sequence_oracle
from caftrack.bench.scoring import score_sequence
from caftrack.foundation.errors import AnnotationError

GT = (10.0, 10.0, 20.0, 20.0)  # 0-based x, y, w, h: pixels 10..29 on both axes


def shifted(dx: float) -> tuple:
    return (GT[0] + dx, GT[1], GT[2], GT[3])


FAR = (100.0, 100.0, 20.0, 20.0)  # no overlap, centre error sqrt(2) * 90 = 127 px
# frame 3: A 4 px off (inclusive pixels 14..33: 16 x 20 shared, IoU 320 / 480 = 2/3, error 4);
# frame 4: both miss (IoU 0); B's box is 20 px off (error 20, inside 20 px), A's is far
A = [GT, GT, FAR, shifted(4), FAR]
B = [FAR, FAR, GT, shifted(25), shifted(20)]


def score(boxes):
    return score_sequence("Syn", np.asarray(boxes), np.asarray([GT] * 5))


def test_each_tracker_alone_by_hand():
    a, b = score(A), score(B)
    # A: IoU 1, 1, 0, 2/3, 0: 3 of 5 frames above t for the 14 thresholds 0..0.65, 2 of 5 for 0.70..0.95, 0 at 1
    assert a.auc == pytest.approx((14 * 3 / 5 + 6 * 2 / 5) / 21)
    assert a.precision20 == pytest.approx(3 / 5)
    # B: frame 1 repaired to the truth: IoU 1, 0, 1, 0, 0
    assert b.auc == pytest.approx(20 * 2 / 5 / 21)
    assert b.precision20 == pytest.approx(3 / 5)  # errors 0, 127, 0, 25, 20


def test_the_per_frame_oracle_takes_the_best_overlap_and_of_two_misses_the_nearer_centre():
    o = frame_oracle([score(A), score(B)])
    assert o.ious.tolist() == pytest.approx([1, 1, 1, 2 / 3, 0])
    assert o.errors.tolist() == pytest.approx([0, 0, 0, 4, 20])  # frame 4: B's 20 px, not A's 127
    assert o.auc == pytest.approx((14 * 4 / 5 + 6 * 3 / 5) / 21)
    assert o.precision20 == pytest.approx(1.0)
    # the order of the trackers does not matter
    assert frame_oracle([score(B), score(A)]).auc == pytest.approx(o.auc)
    # the oracle of one tracker is that tracker
    assert frame_oracle([score(A)]).auc == pytest.approx(score(A).auc)


def test_the_per_sequence_oracle_is_the_best_score():
    assert sequence_oracle({"a": 0.4, "b": 0.7, "c": 0.7}) == ("b", 0.7)


def test_different_frame_counts_or_nothing_to_choose_from_are_errors():
    short = score_sequence("Syn", np.asarray(A[:4]), np.asarray([GT] * 4))
    with pytest.raises(AnnotationError, match="different frame counts"):
        frame_oracle([score(A), short])
    with pytest.raises(AnnotationError):
        frame_oracle([])
    with pytest.raises(AnnotationError):
        sequence_oracle({})
