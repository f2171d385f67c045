"""``caftrack track``: run a tracker (``caf-plus``, the one the README recommends for tracking
something, by default; any registry name with ``--tracker``, e.g. the paper's ``caf``) over a
folder of images, an OTB sequence, a video, a camera (``caftrack track 0``) or a stream URL.

The loop itself is :func:`caftrack.io.run_loop.run_tracker` (shared with ``examples/demo.py``);
cameras and streams are :mod:`caftrack.io.camera`; ``--select`` and ``--show`` open the window of
:mod:`caftrack.io.live_view` (docs/live-tracking.md).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import click

from .. import presets
from ..registry import RECOMMENDED

#: what ``caftrack track`` (and ``examples/demo.py``) runs without ``--tracker``: the tracker the
#: README recommends for tracking something; the paper's is ``--tracker caf``
DEFAULT_TRACKER = RECOMMENDED
#: ``--fusion``: the paper's rule (Eq. 1-5) or one of its ablations, the presets ``caf-<mode>``
FUSIONS = ("adaptive", "average", "gray", "gradient")


def fusion_settings(mode: str) -> dict:
    """The settings of ``--fusion mode``: none for the paper's rule, else preset ``caf-<mode>``'s."""
    return {} if mode == "adaptive" else presets.settings(f"caf-{mode}")


@click.command("track")
@click.argument("source", type=str)
@click.option(
    "--box", "box_text", metavar="X,Y,W,H", default=None,
    help="Initial box in the first frame, 0-BASED pixels (the library's convention: the "
    "top-left pixel of the image is 0,0), separated by commas. Default: the first "
    "ground-truth box of an OTB sequence folder (converted from its 1-based file).",
)
@click.option("--select", is_flag=True,
              help="Draw the first box with the mouse on the first frame (drag, then Enter or Space; c or Esc "
                   "cancels), instead of --box or the ground truth. Needs a display.")
@click.option("--show", is_flag=True,
              help="Show the track in a window while it runs: the box, the fusion weights, the present flag and, "
                   "for a camera or stream, the frames dropped. q, Esc or closing the window ends the run "
                   "(everything tracked is written). Needs a display.")
@click.option(
    "--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Results file: one box per frame in OTB format (comma separated, 1-BASED, as the OTB "
    "toolkit expects). Not written if omitted.",
)
@click.option("--video", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Annotated video (.mp4 or .avi): tracked box, ground truth, frame number, fusion weights.")
@click.option("--log", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Per-frame CSV log (frame number, 0-based box x0,y0,w,h, confidence, updated, seconds, "
                   "one fusion weight per classifier).")
@click.option("--tracker", "tracker_name", default=DEFAULT_TRACKER, show_default=True,
              help="Registry name: caf-plus (the default: the most robust tracker here), caf (the paper's "
              "tracker: --tracker caf), caf-average, caf-gray, caf-gradient, opencv-csrt, opencv-nano, ... or a "
              "variant such as 'caf-plus[particles.num_particles=300]'.")
@click.option("--seed", type=int, default=None, help="Random seed (particles, negative samples). Default 0.")
@click.option("--fusion", type=click.Choice(FUSIONS), default=None,
              help="adaptive = the paper's Eq. (5) (default); average = fixed 0.5/0.5; gray / gradient = one "
                   "network only (the paper's tracker: with --tracker caf).")
@click.option("--weights", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Network weights (.safetensors). Default: the weights shipped with caftrack.")
@click.option("--particles", type=click.IntRange(min=2), default=None,
              help="Number of particles (paper: 1000; caf needs at least 15, Eq. 2's top 10% being 2 or more).")
@click.option("--frames", "max_frames", type=click.IntRange(min=1), default=None,
              help="Track only the first N frames.")
def track(source, box_text, select, show, out, video, log, tracker_name, seed, fusion, weights, particles,
          max_frames):
    """Track one target through SOURCE and write its boxes, with caf-plus unless --tracker says
    otherwise (--tracker caf: the paper's CAF).

    SOURCE is a folder of images (.jpg/.jpeg/.png/.bmp, natural order), an OTB sequence folder
    (img/ + groundtruth_rect.txt; the first ground-truth box is the default --box and the mean
    IoU is reported), a video file, a camera index (0; a folder named 0 is ./0) or a stream URL
    (rtsp://, rtmp://, http(s)://). A camera or a stream is live: frames the tracker has no time
    for are dropped, and the count is reported; Ctrl-C ends it. Boxes on the command line are
    0-based; the --out file is 1-based (OTB). A frame that cannot be read or changes size stops
    the run: the boxes tracked so far are written, then the command exits with status 2.
    """
    from ..foundation.boxes import parse_box
    from ..foundation.errors import BoxError, ConfigError
    from ..foundation.seeds import check_seed
    from ..io.frames import open_source
    from ..registry import parse

    spec = parse(tracker_name)
    if seed is not None:
        seed = check_seed(seed, "--seed")
    if spec.family != "caf" and (fusion or weights or particles):
        raise ConfigError(f"--fusion, --weights and --particles apply to CAF trackers, not {spec.name}")
    fused = spec.entry.settings.get("classifiers", ("gray", "gradient"))
    if fusion in ("gray", "gradient") and len(fused) != 2:
        raise ConfigError(f"--fusion {fusion} (one network only) is a setting of the paper's tracker; {spec.name} "
                          f"fuses {len(fused)} classifiers: add --tracker caf")
    if select and box_text is not None:
        raise ConfigError("--select draws the first box: give --box or --select, not both")
    box = None
    if box_text is not None:
        try:
            box = parse_box(box_text)
        except BoxError as exc:
            raise BoxError(f"--box: {exc}") from None
    src = open_source(source)
    try:
        _track(src, source, box, select, show, out, video, log, spec, seed, fusion, weights, particles, max_frames)
    finally:
        close = getattr(src, "close", None)
        if close is not None:  # a camera or stream: stop its grabber, release the device
            close()


def _track(src, source, box, select, show, out, video, log, spec, seed, fusion, weights, particles, max_frames):
    """``track`` once its source is open (``track``'s docstring)."""
    from ..foundation.errors import BoxError
    from ..io import live_view
    from ..io.camera import stop_on_interrupt
    from ..io.run_loop import run_tracker

    for warning in src.warnings:
        click.echo(f"warning: {warning}", err=True)
    if box is None and src.init_box is None and not select:
        raise BoxError(f"--box x,y,w,h or --select is required: {source} is not an OTB sequence folder with "
                       f"ground truth")

    overrides = {}
    if seed is not None:
        overrides["seed"] = seed
    if fusion is not None:
        overrides.update(fusion_settings(fusion))
    if weights is not None:
        overrides["autoencoder.weights"] = str(weights)
    if particles is not None:
        overrides["particles.num_particles"] = particles
    tracker = make_tracker(spec.name, **overrides)

    window = None
    try:
        if select or show:
            window = live_view.open_window(f"caftrack: {src.name}", "--show" if show else "--select")
        if select:
            assert window is not None
            box = window.select_box(first_frame(src))
            if box is None:
                raise BoxError("--select: no box drawn (cancelled, or the box was empty)")
            click.echo(f"selected box (0-based): {','.join(f'{v:g}' for v in box)}", err=True)
            if not show:
                window.close()
                window = None
        view = live_view.TrackView(window) if window is not None else None
        live = bool(getattr(src, "live", False))
        if live:
            click.echo(f"caftrack: tracking {getattr(src, 'display', src.name)} live at up to {src.fps:g} frames/s"
                       f"{', q in the window or' if show else ','} Ctrl-C ends it", err=True)
        with stop_on_interrupt(src) if live else contextlib.nullcontext():
            result = run_tracker(
                tracker, src, box, max_frames=max_frames, results_path=out, log_path=log, video_path=video,
                view=view,
            )
    finally:
        if window is not None:
            window.close()
    click.echo(result.summary())
    for kind, path in result.outputs.items():
        click.echo(f"  {kind}: {path}")
    if result.error is not None:
        raise result.error


def first_frame(src):
    """The frame ``src`` starts with (the one ``--select`` draws on): a camera's newest frame, kept
    as its first; a file's or folder's first frame."""
    from ..foundation.errors import FrameError

    pin = getattr(src, "first_frame", None)
    if pin is not None:
        return pin()
    frames = iter(src)
    try:
        return next(frames)
    except StopIteration:
        raise FrameError(f"source {src.name} yielded no frames") from None
    finally:
        close = getattr(frames, "close", None)
        if close is not None:
            close()


def make_tracker(name: str = DEFAULT_TRACKER, **overrides):
    """The tracker ``track`` runs: registry ``name`` with CAFConfig ``overrides`` (CAF) or only a
    ``seed`` (OpenCV).

    A module-level function so that tests can substitute a stand-in.
    """
    from .. import registry

    spec = registry.parse(name)
    seed = int(overrides.pop("seed", 0))
    if spec.family != "caf":
        return registry.make_tracker(spec.name, seed=seed)
    from ..tracking.tracker import CAFTracker

    tracker = CAFTracker(spec.config(seed).replace(**overrides))
    tracker.name = spec.name if not overrides else tracker.name
    return tracker
