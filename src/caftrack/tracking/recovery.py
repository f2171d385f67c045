"""Recovery after loss (caf-plus, settings ``recovery``): look beyond the last estimate's neighbourhood.

The paper's particle filter only searches near its last estimate (III.C), and so do caf-plus's
window classifiers: once the target has gone behind something, out of view or off with a
distractor, nothing brings the tracker back. :class:`Recovery` watches the tracker's confidence
(the max fused confidence of Eq. (8), times the ``fusion.signal`` classifier's confidence when one
is set: caf-plus's Siamese one; Eq. (8) alone stays high on background when the other classifiers
have learned it): when it has stayed below ``threshold`` for ``frames`` frames in a row the target is
*lost*, and on every frame while it is lost the classifiers that can search the whole frame
(:meth:`caftrack.classifiers.base.Classifier.redetect`: the Siamese one) do. If the best find
scores at least ``min_score`` (the finding classifier's confidence there) and at least ``gain``
times that classifier's confidence at the current prediction (its ``presence``: a far place must
look clearly more like the target than the near one, or a look-alike would pull the box off; when
``gain`` x presence exceeds 1 no find could pass, and the whole-frame search is skipped), the
prediction moves there before the classifiers look (:meth:`caftrack.tracking.motion.MotionModel.relocate`)
and ``fraction`` of the particles are drawn around it; the fusion then decides, as on any frame.

With ``local_first`` (caf-plus since 0.4) a classifier's own track is asked first
(:meth:`caftrack.classifiers.base.Classifier.track_find`: the Siamese one's is NanoTrack itself,
run beside the fusion, whose cosine window keeps the neighbourhood of its own last position: local
before global, as DaSiamRPN's long-term mode). Its find is taken when it scores at least
``local_score`` (caf-plus: 0, whenever lost; unset: the whole-frame rules above), and a whole-frame
find then replaces it only if it scores at least ``gain`` times the track's score as well.

With ``last_seen`` the same classifiers also search the place where the target was last seen
(the last estimate at or above ``threshold``) at the size it had there
(:meth:`caftrack.classifiers.base.Classifier.search_at`), under the whole-frame find's rules: an
occluded target tends to come back where it went behind the occluder, and on a large frame the
whole-frame search's crops are enlarged beyond a small target's scale.

While lost, the update policy learns nothing when ``update.pause_when_lost`` is set (caf-plus),
so that the models are not taught the occluder or the background.
"""

from __future__ import annotations

from typing import Sequence

import torch

from ..classifiers.base import Classifier, FrameView, Proposal
from ..patches.warping import state_to_box
from .config import RecoveryConfig


class Recovery:
    """The lost / found state of one target (module docstring)."""

    def __init__(self, settings: RecoveryConfig, start: torch.Tensor | None = None):
        self.settings = settings
        self.low = 0  # frames in a row with the fused confidence below the threshold
        #: the last estimate whose confidence was at or above the threshold (``last_seen``): the
        #: first frame's state (``start``, the given box) until a later frame is confident
        self.seen: torch.Tensor | None = None if start is None else start.clone()

    @property
    def lost(self) -> bool:
        return self.low >= self.settings.frames

    def search(self, view: FrameView, classifiers: Sequence[Classifier], previous: torch.Tensor) -> Proposal | None:
        """While lost (and enabled): the own track's find or the best of the whole-frame find and
        (``last_seen``) the find where the target was last seen, under the rules of the module
        docstring, else None."""
        s = self.settings
        if not (s.enabled and self.lost) or (self.low - s.frames) % s.every:
            return None
        size = state_to_box(previous)[2:]
        finds = []
        for c in classifiers:
            bar = max(s.min_score, s.gain * c.presence)
            local = c.track_find(view) if s.local_first else None
            if local is not None and local.score is not None \
                    and local.score >= (bar if s.local_score is None else s.local_score):
                finds.append(local)
                # a far find must look clearly more like the target than the own track's place too
                bar = max(bar, s.gain * local.score)
            if bar > 1.0:  # a find's score is a confidence in [0, 1]: none could pass, so no search
                continue
            candidates = [c.redetect(view, size, s.max_crops)]
            if s.last_seen and self.seen is not None:
                candidates.append(c.search_at(view, (float(self.seen[0]), float(self.seen[1])),
                                              state_to_box(self.seen)[2:]))
            finds += [p for p in candidates if p is not None and p.score is not None and p.score >= bar]
        return max(finds, key=lambda p: float(p.score or 0.0)) if finds else None

    def observe(self, confidence: float, estimate: torch.Tensor | None = None) -> None:
        """The frame's confidence (the signal of loss) and its estimate (kept, with ``last_seen``,
        as the place last seen while the confidence is at or above the threshold)."""
        if confidence < self.settings.threshold:
            self.low += 1
        else:
            self.low = 0
            if estimate is not None and self.settings.last_seen:
                self.seen = estimate.clone()
