"""The built-in classifiers and refiners, each registered with one call (its settings section
sits beside its class, in :attr:`~caftrack.classifiers.base.Classifier.sections`).

Importing this module registers them; :class:`caftrack.tracking.config.CAFConfig` imports it, so
every config knows their sections. Adding one of your own is the same single call, in your module
(:func:`~caftrack.classifiers.base.register_classifier`; tests/test_classifier_interface.py).
"""

from __future__ import annotations

from .autoencoder.classifier import AutoencoderClassifier
from .base import CLASSIFIERS, REFINERS, register_classifier, register_refiner, reserve_loop_sections, section_classes
from .color_model import ColorClassifier
from .correlation_filter import CorrelationFilterClassifier
from .scale_filter import ScaleEstimator
from .siamese import SiameseClassifier

# the paper's two auto-encoder classifiers (III.B): one class, one channel each
register_classifier("gray", AutoencoderClassifier)
register_classifier("gradient", AutoencoderClassifier)
# caf-plus's correlation filter, colour model and learned Siamese network (NanoTrack v2)
register_classifier("dcf", CorrelationFilterClassifier)
register_classifier("color", ColorClassifier)
register_classifier("siamese", SiameseClassifier)
# caf-plus's DSST scale filter, a refiner of the estimate (off unless scale.enabled)
register_refiner("scale", ScaleEstimator)

__all__ = ["CLASSIFIERS", "REFINERS", "register_classifier", "register_refiner", "reserve_loop_sections",
           "section_classes"]
