"""The CAF tracking loop (paper Algorithm 1) and what it runs besides the classifiers.

* :mod:`~caftrack.tracking.tracker`: :class:`CAFTracker`, Algorithm 1;
* :mod:`~caftrack.tracking.config`: :class:`CAFConfig` and the loop's sections (each classifier's sit beside it;
  the presets are the data files of :mod:`caftrack.presets`);
* :mod:`~caftrack.tracking.recovery`: recovery after loss;
* :mod:`~caftrack.tracking.particle_filter`: transition, Eq. (9), (11), resampling;
* :mod:`~caftrack.tracking.motion`: where the particles go (the paper's random walk, caf-plus's model, seeds);
* :mod:`~caftrack.tracking.fusion`: adaptive fusion Eq. (1)-(5) and Eq. (8);
* :mod:`~caftrack.tracking.malloc_tuning`: glibc thresholds that keep per-frame arrays off mmap (speed only).
"""
