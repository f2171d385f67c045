"""The paper's two classifiers (III.A-B): an offline-trained 1024-500-100-500-1024 auto-encoder's
encoder plus a sigmoid unit, one on gray 32x32 patches, one on their gradient magnitude.

:mod:`.classifier` (the classifier of the fusion and its network), :mod:`.network` (the
auto-encoder), :mod:`.features` (III.A pre-processing, shared with offline training),
:mod:`.channels`, :mod:`.samples` (DLT's positives and negatives), :mod:`.weights` (safetensors
files, the shipped weights), :mod:`.sgd`.
"""
