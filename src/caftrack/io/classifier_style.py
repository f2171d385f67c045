"""How each fused classifier is drawn: its legend label, its line colour in the fusion-weight plot
(:mod:`caftrack.io.fusion_plot`, the paper's Fig. 7 colours first) and its bar colour (BGR) in the
annotated video (:mod:`caftrack.io.video`). A classifier not listed gets a colour of
:data:`PALETTE` by its place in the tracker's list."""

from __future__ import annotations

from typing import NamedTuple


class Style(NamedTuple):
    label: str  # legend of the plot
    short: str  # label in the video
    line: str  # matplotlib colour
    bar: tuple[int, int, int]  # BGR


STYLES: dict[str, Style] = {
    "gray": Style("gray-image model", "gray", "black", (200, 200, 200)),  # paper: black line
    "gradient": Style("gradient-image model", "grad", "blue", (255, 80, 0)),  # paper: blue line
    "dcf": Style("correlation filter", "dcf", "red", (60, 60, 255)),
    "color": Style("colour model", "color", "green", (0, 200, 0)),
    "siamese": Style("Siamese network", "siam", "darkorange", (0, 140, 255)),
}

#: (matplotlib colour, BGR) for classifiers without a style of their own
PALETTE: tuple[tuple[str, tuple[int, int, int]], ...] = (
    ("purple", (200, 0, 160)), ("brown", (40, 80, 150)), ("olive", (0, 130, 130)), ("cyan", (220, 220, 0)),
)


def style(name: str, index: int = 0) -> Style:
    """The style of classifier ``name``, the ``index``-th of its tracker."""
    if name in STYLES:
        return STYLES[name]
    line, bar = PALETTE[index % len(PALETTE)]
    return Style(name, name[:6], line, bar)
