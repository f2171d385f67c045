"""Oracles over several trackers' results: what a perfect choice between them would score.

An arbitration between trackers (issue 28: per-frame trust in each classifier) can be judged against
two upper bounds, both computed from the trackers' scored results and the ground truth, which no
tracker has:

* the **per-sequence oracle** takes, on each sequence, the tracker with the highest score there
  (:func:`sequence_oracle`): what choosing one tracker per video could reach;
* the **per-frame oracle** takes, on each frame, the box with the highest overlap with the truth
  (:func:`frame_oracle`; of equal overlaps, the nearer centre) and scores those boxes by the OTB
  rules (:func:`~caftrack.bench.scoring.score_frames`). It is an upper bound on any rule that
  switches between the trackers' boxes frame by frame, and an optimistic one: a switching tracker's
  later boxes would not be the ones the trackers gave alone, since each frame's choice feeds the next.

Both read results after the toolkit's repair (rule 1 of :mod:`caftrack.bench.scoring`), so frame 1
is the ground truth for every tracker.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..foundation.errors import AnnotationError
from .scoring import SequenceScore, score_frames


def frame_oracle(scores: Sequence[SequenceScore]) -> SequenceScore:
    """The per-frame oracle of one sequence over ``scores`` (one :class:`SequenceScore` per tracker,
    the same frames): on each frame the overlap and centre error of the tracker whose box overlaps the
    truth most (of equal overlaps, the one with the smaller centre error; then the first), scored by
    rule 4. Invalid ground-truth frames (overlap -1 for every tracker) stay invalid."""
    if not scores:
        raise AnnotationError("frame_oracle: no scores to choose from")
    lengths = {len(s.ious) for s in scores}
    if len(lengths) != 1:
        raise AnnotationError(f"sequence {scores[0].name}: the trackers' results have different frame counts "
                              f"({', '.join(str(len(s.ious)) for s in scores)})")
    ious = np.stack([s.ious for s in scores])
    errors = np.stack([s.errors for s in scores])
    best = np.lexsort((errors, -ious), axis=0)[0]  # a stable sort: of equal keys, the first tracker
    frames = np.arange(ious.shape[1])
    return score_frames(scores[0].name, ious[best, frames], errors[best, frames])


def sequence_oracle(values: Mapping[str, float]) -> tuple[str, float]:
    """The per-sequence oracle on one sequence: the tracker with the highest of ``values`` (tracker
    -> its score there; the first of equals) and that score."""
    if not values:
        raise AnnotationError("sequence_oracle: no scores to choose from")
    name = max(values, key=lambda k: values[k])
    return name, float(values[name])


__all__ = ["frame_oracle", "sequence_oracle"]
