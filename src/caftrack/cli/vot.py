"""``caftrack vot [--tracker NAME]``: serve a registry tracker to the VOT toolkit over TraX
(stdin/stdout); ``caf-plus``, the recommended preset, unless ``--tracker`` or
``$CAFTRACK_TRACKER`` names another. See :mod:`caftrack.integrations.vot` for the
``trackers.ini`` entry."""

from __future__ import annotations

import os
from pathlib import Path

import click

from ..integrations.vot import DEFAULT_TRACKER, ENV_TRACKER


@click.command("vot")
@click.option("--tracker", default=None,
              help="Registry name or variant (caf-plus, caf, opencv-csrt, 'caf[particles.num_particles=600]'); "
                   f"default ${ENV_TRACKER}, else {DEFAULT_TRACKER} (the recommended preset; the paper's CAF is "
                   "--tracker caf).")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Tracker seed (every initialize starts a fresh tracker with it).")
@click.option("--threads", default=None, type=click.IntRange(min=1),
              help="Torch threads for CAF trackers (>= 1; default: torch's).")
@click.option("--log", "log_path", default=None, type=click.Path(path_type=Path),
              help="Append one CSV row per reply (frame, 0-based box, confidence, fusion weights, seconds).")
def vot(tracker, seed, threads, log_path):
    """Serve a tracker over the TraX protocol on stdin/stdout (VOT toolkit 'trax' protocol).

    Every initialize starts a fresh tracker, also several on one connection (the toolkit's
    supervised and multi-start experiments).
    """
    from ..integrations.vot import serve

    name = tracker or os.environ.get(ENV_TRACKER) or DEFAULT_TRACKER
    return serve(name, seed=seed, threads=threads, log=log_path)
