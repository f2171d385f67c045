"""``caftrack vot --tracker NAME``: serve a registry tracker to the VOT toolkit over TraX
(stdin/stdout). See :mod:`caftrack.integrations.vot` for the ``trackers.ini`` entry."""

from __future__ import annotations

import os
from pathlib import Path

import click


@click.command("vot")
@click.option("--tracker", default=None,
              help="Registry name or variant (caf, caf-plus, opencv-csrt, 'caf[num_particles=600]'); default "
                   "$CAFTRACK_TRACKER, else caf.")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Tracker seed (every initialize starts a fresh tracker with it).")
@click.option("--threads", default=None, type=int, help="Torch threads for CAF trackers.")
@click.option("--log", "log_path", default=None, type=click.Path(path_type=Path),
              help="Append one CSV row per reply (frame, 0-based box, confidence, fusion weights, seconds).")
def vot(tracker, seed, threads, log_path):
    """Serve TRACKER over the TraX protocol on stdin/stdout (VOT toolkit 'trax' protocol)."""
    from ..integrations.vot import ENV_TRACKER, serve

    name = tracker or os.environ.get(ENV_TRACKER) or "caf"
    return serve(name, seed=seed, threads=threads, log=log_path)
