"""The foundation every other part of caftrack stands on, and that imports nothing above it.

* :mod:`~caftrack.foundation.errors`: the error hierarchy (:class:`CaftrackError` and its one-line subclasses);
* :mod:`~caftrack.foundation.boxes`: the one box convention (0-based float ``(x, y, w, h)``), OTB conversions, IoU;
* :mod:`~caftrack.foundation.seeds`: seed checks;
* :mod:`~caftrack.foundation.images`: the one image check and decoder, image suffixes and natural order;
* :mod:`~caftrack.foundation.atomic`: atomic and streamed (``.partial``) file writes;
* :mod:`~caftrack.foundation.interface`: the :class:`Tracker` interface every tracker implements.
* :mod:`~caftrack.foundation.openmp_spin`: a shorter busy-wait for PyTorch's OpenMP threads (speed only).
"""
