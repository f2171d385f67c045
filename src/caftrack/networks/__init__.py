"""Networks and feature extractors that both the classifiers and the baselines run, in one place:

* :mod:`~caftrack.networks.nanotrack`: NanoTrack v2's two ONNX networks with ``cv2.TrackerNano``'s
  crops and decoding (the ``siamese`` classifier and the ``nanotrack`` baseline);
* :mod:`~caftrack.networks.hog`: fHOG features (the correlation filter and the DSST scale filter).
"""
