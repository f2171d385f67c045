"""Issue 8's small crashes in the library: each is now a CaftrackError subclass with one line."""

from __future__ import annotations

import numpy as np
import pytest

from caftrack import CAFConfig, CAFTracker
from caftrack.baselines.opencv import OpenCVTracker
from caftrack.foundation.boxes import as_box
from caftrack.foundation.errors import BoxError, CaftrackError, ConfigError, FrameError
from caftrack.foundation.seeds import SEED_MAX, check_seed

BOX = (10.0, 10.0, 20.0, 20.0)
FRAME = np.full((60, 80, 3), 90, np.uint8)


@pytest.fixture(scope="module")
def trackers():
    return [CAFTracker(particles__num_particles=20), OpenCVTracker("kcf")]


def test_track_with_no_frames(trackers):
    for t in trackers:
        with pytest.raises(FrameError, match="no frames"):
            list(t.track([], BOX))


@pytest.mark.parametrize("bad, needle", [
    (np.zeros((0, 0, 3), np.uint8), "frame 1 is empty"),
    (np.zeros((0, 0), np.uint8), "frame 1 is empty"),
    (np.zeros((60, 80), np.float32), "dtype float32"),
    (np.zeros((60, 80, 4), np.uint8), "shape"),
    ([[1, 2], [3, 4]], "not a numpy array"),
])
def test_bad_first_frame(trackers, bad, needle):
    for t in trackers:
        with pytest.raises(FrameError, match=needle):
            list(t.track([bad], BOX))


def test_empty_frame_in_the_middle(trackers):
    for t in trackers:
        it = t.track([FRAME, FRAME, np.zeros((0, 0, 3), np.uint8)], BOX)
        next(it), next(it)
        with pytest.raises(FrameError, match="frame 3 is empty"):
            next(it)


def test_string_or_non_numeric_box(trackers):
    for t in trackers:
        for box in ("10,10,20,20", b"10,10,20,20", (10, 10, None, 20), (10, "a", 20, 20)):
            with pytest.raises(BoxError, match="a box is 4 numbers"):
                t.init(FRAME, box)
    with pytest.raises(BoxError):
        list(trackers[0].track([FRAME], "10,10,20,20"))
    assert as_box(np.array([1, 2, 3, 4])) == (1.0, 2.0, 3.0, 4.0)


def test_seed_range():
    assert check_seed(0) == 0 and check_seed(SEED_MAX) == SEED_MAX and check_seed(np.int64(5)) == 5
    for bad in (-1, SEED_MAX + 1, 99999999999999999999, 1.5, "7", True):
        with pytest.raises(ConfigError, match="seed"):
            check_seed(bad)


@pytest.mark.parametrize("changes", [
    {"particles.num_particles": 1}, {"fusion.rule": "median"}, {"fusion.top_fraction": 2.0},
    {"particles.likelihood_sigma": 0.0}, {"particles.num_particles": "many"}, {"no_such_field": 1},
    {"classifiers": ("gray", "gray")}, {"fusion": "average"},
])
def test_bad_config_values_are_config_errors(changes):
    with pytest.raises(ConfigError) as ei:
        CAFConfig().replace(**changes)
    assert isinstance(ei.value, CaftrackError) and "\n" not in str(ei.value)
