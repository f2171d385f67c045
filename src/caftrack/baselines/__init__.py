"""Baseline trackers compared with CAF (paper Tables 1-2, Figs. 4-5): OpenCV's implementations."""

from .opencv import KINDS, OpenCVTracker

__all__ = ["OpenCVTracker", "KINDS"]
