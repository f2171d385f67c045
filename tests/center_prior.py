"""A classifier written only against the interface (caftrack.classifiers.base), for
tests/test_classifier_interface.py: a Gaussian prior on the particles' distance to the motion
model's prediction, with the target's first size as its std. It learns nothing."""

from __future__ import annotations

import torch

from caftrack.classifiers.base import Classifier


class CenterPrior(Classifier):
    def start(self, view, box):
        self.size = float(box[2] * box[3]) ** 0.5

    def score(self, view, states):
        d2 = ((states[:, :2] - view.prediction[:2]) ** 2).sum(1)
        return torch.exp(-d2 / (2 * self.size**2)).float()

    def learn(self, view, estimate, step):
        return False
