"""Readers of the small per-sequence annotation files the benchmark layouts share: per-frame flag
files (LaSOT's ``full_occlusion.txt``, one comma-separated line of 0/1; GOT-10k's ``*.label``, one
number a line), ``key: value`` / ``key=value`` metadata (GOT-10k's ``meta_info.ini``, VOT's
``sequence``) and numbered image folders. Every bad file raises a one-line error naming it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ...foundation.errors import AnnotationError, DatasetError
from ...foundation.images import image_files, natural_key

_SPLIT = re.compile(r"[,\s]+")


def read_flags(path: Path, n_frames: int, what: str) -> np.ndarray:
    """The ``n_frames`` numbers of a flag file (commas, spaces or newlines between them) as a float
    array; a missing file is a :class:`DatasetError`, a non-number or a wrong count an
    :class:`AnnotationError`, each naming ``path``."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise DatasetError(f"{what}: {path} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AnnotationError(f"{what}: {path} cannot be read ({exc.__class__.__name__})") from None
    parts = [p for p in _SPLIT.split(text.strip()) if p]
    try:
        vals = np.array([float(p) for p in parts], dtype=float)
    except ValueError:
        bad = next(p for p in parts if not _is_number(p))
        raise AnnotationError(f"{what}: {path}: {bad!r} is not a number") from None
    if len(vals) != n_frames:
        raise AnnotationError(f"{what}: {path} has {len(vals)} values for {n_frames} frames")
    return vals


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_key_values(path: Path, what: str) -> dict[str, str]:
    """``key: value`` or ``key=value`` lines of a metadata file (lines without either, such as
    ``meta_info.ini``'s ``[METAINFO]`` header, are skipped); ``{}`` when the file is absent."""
    if not path.is_file():
        return {}
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise AnnotationError(f"{what}: {path} cannot be read ({exc.__class__.__name__})") from None
    out: dict[str, str] = {}
    for line in lines:
        m = re.match(r"\s*([^:=\s][^:=]*?)\s*[:=]\s*(.*?)\s*$", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def image_files_in(folder: Path) -> list[Path]:
    """The images of ``folder`` (:func:`caftrack.foundation.images.image_files`: jpg/jpeg/png/bmp, no
    hidden ``._name`` files, natural order); none for a missing folder."""
    return image_files(folder) if folder.is_dir() else []


def sub_folders(root: Path) -> list[Path]:
    """The visible sub-folders of ``root``, sorted naturally."""
    return sorted((d for d in root.iterdir() if d.is_dir() and not d.name.startswith(".")),
                  key=lambda d: natural_key(d.name))
