"""Offline training of CAF's two auto-encoders (paper III.A, IV.A).

* :mod:`~caftrack.training.train`: the recipe (:class:`TrainConfig`, :func:`train_autoencoders`),
  checkpoints and the model card;
* :mod:`~caftrack.training.data`: the image collection (zip, folder or array), hold-out split and
  augmented views.

The networks themselves and their weights files are the auto-encoder classifier's
(:mod:`caftrack.classifiers.autoencoder`).
"""

from .train import TrainConfig, train_autoencoders

__all__ = ["TrainConfig", "train_autoencoders"]
