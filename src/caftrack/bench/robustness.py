"""Robustness as a number, beside the means (issue 28): how many targets a tracker ends below a
success AUC of 0.40 (it lost them for most of the video), which three are its worst, and which of
the ones it fails another tracker holds (above 0.55).

A mean AUC hides a failure: 0.70 over 24 targets can be 24 targets near 0.70 or 20 near 0.80 and four
lost. The per-target AUCs here are each target's OPE success AUC (:mod:`caftrack.bench.scoring`),
averaged over the seeds when there are several.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

#: a target below this success AUC counts as failed
FAIL_BELOW = 0.40
#: another tracker "holds" a target at or above this AUC
HELD_FROM = 0.55


@dataclass(frozen=True)
class Robustness:
    """One tracker on one set of targets."""

    n: int  # targets in the set
    failed: tuple[str, ...]  # below FAIL_BELOW, worst first
    worst: tuple[tuple[str, float], ...]  # the (up to) three lowest AUCs, worst first
    held_by_others: tuple[str, ...]  # failed targets another tracker holds at >= HELD_FROM

    def cell(self) -> str:
        """``2 of 23 below 0.40; worst: Soccer 0.21, Skiing 0.35, Bird1 0.44`` (a table cell)."""
        worst = ", ".join(f"{name} {auc:.2f}" for name, auc in self.worst) or "-"
        return f"{len(self.failed)} of {self.n} below {FAIL_BELOW:.2f}; worst: {worst}"


def robustness(auc: Mapping[str, float], others: Sequence[Mapping[str, float]] = (),
               names: Sequence[str] | None = None, fail_below: float = FAIL_BELOW,
               held_from: float = HELD_FROM, worst: int = 3) -> Robustness:
    """The robustness of one tracker's per-target ``auc`` over ``names`` (default: all of them),
    against the ``others``' per-target AUCs. Ties in the worst list go by name."""
    names = list(auc) if names is None else list(names)
    ranked = sorted(((auc[n], n) for n in names))
    failed = tuple(n for a, n in ranked if a < fail_below)
    held = tuple(n for n in failed if any(o.get(n, float("-inf")) >= held_from for o in others))
    return Robustness(len(names), failed, tuple((n, a) for a, n in ranked[:worst]), held)


__all__ = ["FAIL_BELOW", "HELD_FROM", "Robustness", "robustness"]
