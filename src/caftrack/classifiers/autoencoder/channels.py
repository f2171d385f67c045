"""The two input channels of CAF (Section III.A): the gray image and its gradient magnitude.

Each channel has its own auto-encoder and classifier, and the weights file holds one network per
channel under the channel's name (``gray.encoder.0.weight``). :class:`Channel` is the one place
these names are spelled; it is a ``str`` enum, so ``Channel.GRAY == "gray"`` and a member formats
as its value (``f"{Channel.GRAY}" == "gray"``), which keeps file names, tensor names and JSON
exactly what they were with plain strings.

This module imports nothing from caftrack, so the tracker core, the training code and the
readers can all use it.
"""

from __future__ import annotations

from enum import Enum


class Channel(str, Enum):
    """An auto-encoder input channel."""

    GRAY = "gray"
    GRADIENT = "gradient"

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


#: the channels in the paper's order (gray first): the order of the networks and their weights
CHANNELS: tuple[Channel, ...] = (Channel.GRAY, Channel.GRADIENT)
