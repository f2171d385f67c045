"""caftrack driven by the field's own toolkits.

* :mod:`caftrack.integrations.vot`: a TraX server for the VOT toolkit (``vot test``,
  ``vot evaluate``), serving any registry tracker (``caftrack vot --tracker NAME``);
* :mod:`caftrack.integrations.got10k`: a ``got10k.trackers.Tracker`` around any registry
  tracker, and a got10k dataset object over OTB sequence folders at hand.

Both sit on :class:`caftrack.foundation.interface.Tracker` and get their trackers from
:func:`caftrack.registry.make_tracker` only. Their third-party packages come with the
``toolkits`` extra (``pip install 'caftrack[toolkits]'``) and are imported only when used.
"""
