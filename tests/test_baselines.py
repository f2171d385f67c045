"""OpenCV baselines (paper Tables 1-2 columns TLD, MIL, OAB, CSK + extra references) behind the
caftrack Tracker interface, on a synthetic textured square moving 2 px right, 1 px down per frame.

Bar: mean IoU >= 0.5 over 12 frames, i.e. on average inside the OTB "success" overlap of 0.5
(the threshold the OTB-2013 paper uses to call a frame tracked); the first frame counts as 1.
The correlation filters (KCF, CSK, MOSSE) and Median Flow/TLD/OAB/CSRT reach 0.9-1.0 on this
sequence, MIL (randomised sampling, not seedable through OpenCV's API) 0.7-0.8.
"""

import numpy as np
import pytest

from caftrack.baselines import KINDS, OpenCVTracker
from caftrack.foundation.boxes import iou
from caftrack.foundation.errors import CaftrackError

from synthetic import frames


@pytest.mark.parametrize("gray", [False, True], ids=["bgr", "gray"])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_follows_moving_square(kind, gray):
    seq = list(frames(n=12, seed=1, step=(2.0, 1.0), gray=gray))
    tracker = OpenCVTracker(kind)
    assert tracker.name == f"opencv-{kind}"
    results = list(tracker.track([f for f, _ in seq], seq[0][1]))
    assert len(results) == len(seq)
    ious = [iou(r.box, gt) for (r, _), (_, gt) in zip(results, seq)]
    assert ious[0] == 1.0
    assert np.mean(ious) >= 0.5, (kind, np.round(ious, 2))
    for r, secs in results[1:]:
        assert isinstance(r.info["lost"], bool) and secs >= 0
        assert len(r.box) == 4 and all(isinstance(v, float) for v in r.box)


def test_kcf_has_no_one_frame_lag():
    """OpenCV's KCF lags one frame unless primed on frame 1 (see PRIME_ON_FIRST_FRAME)."""
    seq = list(frames(n=8, seed=1, step=(2.0, 1.0)))
    results = list(OpenCVTracker("kcf").track([f for f, _ in seq], seq[0][1]))
    assert [r.box for r, _ in results] == [gt for _, gt in seq]


def test_lost_keeps_last_box():
    seq = list(frames(n=3, seed=1, step=(2.0, 1.0)))
    t = OpenCVTracker("mosse")
    t.init(seq[0][0], seq[0][1])
    first = t.update(seq[1][0])
    assert not first.info["lost"]
    noise = np.random.default_rng(0).integers(0, 256, seq[0][0].shape, dtype=np.uint8)
    lost = t.update(noise)  # an unrelated frame: the MOSSE peak-to-sidelobe test fails
    assert lost.info["lost"] is True and lost.box == first.box and lost.confidence == 0.0


def test_unknown_kind():
    with pytest.raises(CaftrackError, match="valid: tld"):
        OpenCVTracker("nope")
