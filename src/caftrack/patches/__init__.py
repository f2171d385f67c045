"""The particle state and its patches (paper III.A, III.C): the six-parameter affine state of
IVT / DLT and the batched warping that cuts a particle's 32x32 patch out of a frame
(:mod:`~caftrack.patches.warping`). Below the classifiers and the tracking loop, which both use it."""
