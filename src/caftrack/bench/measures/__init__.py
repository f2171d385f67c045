"""Each benchmark's official measure, beside OTB's AUC / P@20 (:mod:`caftrack.bench.scoring`), as
pure functions of boxes and annotations (no tracker needed), one module per rule:

* :mod:`.uav123`: OTB's success / precision with the ``NaN`` frames left out (got10k's ``ExperimentUAV123``);
* :mod:`.lasot`: success AUC, precision @20 px and normalised precision, absent frames counted as
  failures (the LaSOT toolkit's ``calc_seq_err_robust.m`` / ``eval_tracker.m``);
* :mod:`.got10k`: AO, SR@0.5, SR@0.75 over the frames with ``cover > 0`` (got10k's ``ExperimentGOT10k``);
* :mod:`.vot`: VOT2020+ unsupervised average overlap, and accuracy / robustness / EAO of the
  first-frame anchor (vot-toolkit 0.9's ``multistart`` analyses);
* :mod:`.absence`: precision / recall of a tracker's "absent" answers;
* :mod:`.longterm`: VOT long-term tracking precision, recall and F (Lukezic et al. 2020).

:mod:`caftrack.bench.benchmark_scores` applies them to a run.
"""
