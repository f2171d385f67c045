"""Precision and recall of a tracker's "target absent" answers (issue 31, item 3).

A frame's answer is "absent" where the tracker reports ``present = False``
(:class:`caftrack.foundation.interface.TrackResult`); the truth is the dataset's absence
(:attr:`caftrack.bench.datasets.sequence.Sequence.absent`: UAV123's NaN rows, LaSOT's full occlusion
or out of view, GOT-10k's ``absence.label``, VOT's empty regions). "Absent" is the positive class:

* precision = frames answered absent that are absent / frames answered absent (NaN when none);
* recall = frames answered absent that are absent / frames that are absent (NaN when none);

counted over the frames after the first (frame 1 is the given box) of all sequences together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AbsenceScore:
    """Counts and the two rates of "absent" answers."""

    true_absent: int  # answered absent, is absent
    answered_absent: int
    actually_absent: int

    @property
    def precision(self) -> float:
        return self.true_absent / self.answered_absent if self.answered_absent else float("nan")

    @property
    def recall(self) -> float:
        return self.true_absent / self.actually_absent if self.actually_absent else float("nan")


def absence_score(present_runs, absent_runs) -> AbsenceScore:
    """The score of per-sequence ``present`` flags (bool arrays, frame 1 first) against per-sequence
    ground-truth ``absent`` flags of the same lengths; frame 1 of each is left out."""
    said = np.concatenate([~np.asarray(p, bool).reshape(-1)[1:] for p in present_runs] or [np.zeros(0, bool)])
    truth = np.concatenate([np.asarray(a, bool).reshape(-1)[1:] for a in absent_runs] or [np.zeros(0, bool)])
    if said.shape != truth.shape:
        raise ValueError(f"{len(said)} present flags for {len(truth)} absent flags")
    return AbsenceScore(int((said & truth).sum()), int(said.sum()), int(truth.sum()))
