"""fusion.sure_skip: on a frame where the signal classifier (the Siamese network) is sure of the
target, the classifiers named there do not run (no look, score or learning) and Eq. (1)-(5) fuse
the others; elsewhere (and whenever the target is lost) every classifier runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from caftrack import CAFConfig
from caftrack.bench.datasets import load_folder_sequence
from caftrack.foundation.errors import ConfigError
from caftrack.registry import make_tracker

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
#: 0.95: the network is sure of the clip's car on 19 of its first 24 frames after the first (0.9: all 24)
SKIP = "caf-plus[fusion.sure_above=0.95,fusion.sure_skip=(gray,gradient,dcf)]"


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return seq, [seq.read_frame(i) for i in range(25)]


def test_its_rules_are_checked():
    with pytest.raises(ConfigError, match="needs fusion.signal"):
        CAFConfig().replace(fusion__sure_skip=("gray",))
    with pytest.raises(ConfigError, match="cannot name the signal classifier 'siamese'"):
        CAFConfig.plus(fusion__sure_skip=("siamese",))
    with pytest.raises(ConfigError, match="names 'sift', not a classifier"):
        CAFConfig.plus(fusion__sure_skip=("sift",))
    with pytest.raises(ConfigError, match=r"fusion.sure_above must be in \[0, 1\]"):
        CAFConfig.plus(fusion__sure_skip=("gray",), fusion__sure_above=1.5)


def test_sure_frames_leave_the_named_classifiers_out(clip):
    seq, frames = clip
    tracker = make_tracker(SKIP, threads=1)
    calls: list[tuple[int, str]] = []
    tracker.init(frames[0], seq.init_box)
    for c in tracker._classifiers:
        for method in ("look", "score", "learn"):
            original = getattr(c, method)

            def spy(view, *args, _original=original, _name=c.name, _method=method):
                calls.append((view.number, f"{_name}.{_method}"))
                return _original(view, *args)

            setattr(c, method, spy)
    results = [tracker.update(f) for f in frames[1:]]
    sure = [n for n, r in enumerate(results, start=2) if r.info["sure"]]
    assert 0 < len(sure) < len(results), "the network is sure of the clip's car on some frames, not all"
    for n, r in enumerate(results, start=2):
        ran = {name.split(".")[0] for number, name in calls if number == n}
        weights = np.array([r.info[f"weight_{c}"] for c in tracker.classifier_names])
        assert weights.sum() == pytest.approx(1.0)
        if r.info["sure"]:
            assert ran == {"color", "siamese"}, (n, ran)
            assert (weights[:3] == 0).all()
        else:
            assert {"gray", "gradient", "dcf", "color", "siamese"} <= ran, (n, ran)
    # deterministic, and the preset without it never skips
    again = make_tracker(SKIP, threads=1)
    assert [r.box for r, _ in again.track(frames, seq.init_box)][1:] == [r.box for r in results]
    plain = [r for r, _ in make_tracker("caf-plus", threads=1).track(frames[:6], seq.init_box)][1:]
    assert not any(r.info["sure"] for r in plain)


def test_nothing_is_skipped_while_the_target_is_lost(clip):
    seq, frames = clip
    tracker = make_tracker("caf-plus[fusion.sure_above=0.0,fusion.sure_skip=(gray,gradient,dcf)]", threads=1)
    tracker.init(frames[0], seq.init_box)
    assert tracker.update(frames[1]).info["sure"]  # above 0: always sure ...
    tracker._recovery.low = tracker.config.recovery.frames  # ... unless lost
    assert not tracker.update(frames[2]).info["sure"]
