"""Shared pytest fixtures. Keep this file small and generic: fixtures that several test
modules need. Tests that need the shared data ask for ``shared_dir`` and are skipped when it
is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: the shared data folder: ``../shared`` next to the repository root, or $CAFTRACK_SHARED
SHARED_DIR = Path(os.environ.get("CAFTRACK_SHARED") or Path(__file__).resolve().parents[1].parent / "shared")


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The shared data folder (``data/otb/...`` inside); skips the test when it is absent."""
    if not SHARED_DIR.is_dir():
        pytest.skip(f"shared data folder {SHARED_DIR} not found (set CAFTRACK_SHARED to its path)")
    return SHARED_DIR


@pytest.fixture
def stub(monkeypatch):
    """``caftrack track``'s trackers replaced by ``live_fakes.LiveStub`` (its record and hook reset):
    the live-source and window tests."""
    import caftrack.cli.track as track_mod

    from live_fakes import LiveStub

    LiveStub.made = []
    LiveStub.hook = None
    monkeypatch.setattr(track_mod, "make_tracker", LiveStub)
    yield LiveStub
    LiveStub.hook = None
