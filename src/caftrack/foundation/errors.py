"""Exceptions for bad input.

Every error a user can cause (a bad box, an unreadable frame, a wrong weights file, a
malformed ground-truth line) raises a subclass of :class:`CaftrackError` whose message is a
single line naming the problem. The CLI prints that line and exits non-zero, with no
traceback.
"""


class CaftrackError(Exception):
    """Base class: a problem with the user's input, reported as one line."""


class BoxError(CaftrackError, ValueError):
    """A bounding box that is not finite, has w or h <= 0, or lies outside the frame."""


class FrameError(CaftrackError):
    """A frame source that is empty, unreadable, corrupt, or changes size mid-sequence."""


class WeightsError(CaftrackError):
    """A weights file that is not safetensors or holds tensors of the wrong name or shape."""


class AnnotationError(CaftrackError, ValueError):
    """A malformed ground-truth or results file, or one that does not match its frames."""


class DatasetError(CaftrackError):
    """A dataset folder with missing images or sequences."""


class FrameRangeError(AnnotationError, DatasetError):
    """A ground-truth file whose number of boxes does not fit its target's frame range in the
    benchmark (e.g. 70 lines for Football1's frames 1-74). It is a wrong annotation and an
    incomplete dataset at once, so an ``except`` of either class catches it."""


class ConfigError(CaftrackError, ValueError):
    """A tracker parameter out of its range, or an unknown parameter or tracker variant."""


class OutputError(CaftrackError):
    """An output path (results, log, video, run folder, weights) that cannot be written."""


class TrainingError(CaftrackError, ValueError):
    """Training input that cannot train a network (wrong dtype, range, shape, NaN, a damaged
    archive member), a hyper-parameter out of its range, or a loss that stopped being finite."""
