"""The classifiers of CAF's fusion (paper III.B), each behind one interface (:mod:`.base`).

* :mod:`.base`: the :class:`~.base.Classifier` interface (``start``, ``look``, ``score``, ``learn``,
  ``learn_together``, ``redetect``; its ``sections`` of settings), ``register_classifier``,
  :class:`~.base.FrameView`, :class:`~.base.Proposal`, :class:`~.base.Refiner`;
* :mod:`.autoencoder`: the paper's two classifiers, ``gray`` and ``gradient`` (encoder of the
  offline-trained auto-encoder + a sigmoid unit), with their features, samples and weights files;
* :mod:`.correlation_filter` (with :mod:`caftrack.networks.hog`): caf-plus's ``dcf``;
* :mod:`.color_model`: caf-plus's ``color``;
* :mod:`.siamese` (with :mod:`caftrack.networks.nanotrack`, NanoTrack v2's networks): caf-plus's ``siamese``;
* :mod:`.scale_filter`: the DSST scale filter, a refiner of the estimate;
* :mod:`.search_window`, :mod:`.running_average`: what several of them share.

A classifier's name maps to its class in :data:`caftrack.classifiers.base.CLASSIFIERS`; :mod:`.catalog`
registers the built-in ones, each with its settings section.
"""
