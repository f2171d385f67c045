"""Atomic file writes: a temporary file in the target's folder, then ``os.replace``.

A reader never sees a half-written file: the target is either the old file or the complete
new one. The temporary file is named ``.<name>.<random>.tmp`` next to ``<name>`` (hidden, and
matched by the benchmark runner's leftover clean-up ``.<Seq>.*``); it gets mode ``0o644`` before
it replaces the target, and it is removed if anything fails (the target is then untouched).

:class:`PartialFile` is the streaming form, for outputs written as a run goes (boxes, per-frame
logs): lines go to ``.<name>.partial`` next to the target, flushed after each write, so that a
killed run leaves what it had written there; :meth:`PartialFile.commit` moves it onto the target.
Opening one is also the check that the target can be written: it fails at once, before any
work, with an :class:`~caftrack.foundation.errors.OutputError` naming the path.

:func:`check_distinct` is the check, before any output of a run is opened, that no two outputs
(and no output and input) are one file, however spelt: through a symbolic link, ``./``, ``..``
or a hard link.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Mapping, TextIO

from .errors import OutputError


@contextmanager
def atomic_path(path: str | os.PathLike, *, mkdir: bool = False) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success it replaces ``path``.

    Write the file at the yielded path inside the ``with`` block. When the block ends normally
    the file is made ``0o644`` and moved onto ``path`` with ``os.replace``; when it raises
    (any exception, ``KeyboardInterrupt`` too) the temporary file is removed and the exception
    goes on. ``mkdir=True`` creates the missing parent folders first.
    """
    path = Path(path)
    if mkdir:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike, text: str, *, mkdir: bool = False) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends as given) to ``path`` atomically; returns ``path``."""
    path = Path(path)
    with atomic_path(path, mkdir=mkdir) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
    return path


def _file_key(path: Path) -> tuple:
    """What identifies the file ``path`` names: its device and inode when it exists, else the
    real path (symbolic links and ``..`` resolved) it would be created at."""
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", os.path.normcase(os.path.realpath(path)))


def check_distinct(outputs: Mapping[str, str | os.PathLike | None],
                   inputs: Mapping[str, str | os.PathLike | None] | None = None) -> None:
    """Raise :class:`OutputError` when two of ``outputs`` (``{what: path}``, ``None`` = not asked
    for), or an output and one of ``inputs``, are the same file, however the paths are spelt.
    Call it before opening anything: then nothing has been written yet."""
    seen: dict[tuple, tuple[str, str, bool]] = {}
    items = [(w, p, True) for w, p in outputs.items() if p is not None]
    items = [(w, p, False) for w, p in (inputs or {}).items() if p is not None] + items
    for what, path, is_output in items:
        key = _file_key(Path(path))
        if key in seen:
            other, other_path, other_is_output = seen[key]
            if not other_is_output:
                spelt = "" if str(other_path) == str(path) else f" ({other_path})"
                raise OutputError(f"the {what} {path} is the {other}{spelt}: an output must not overwrite what is read")
            where = str(path) if str(other_path) == str(path) else f"{other_path} and {path}"
            raise OutputError(f"the {other} and the {what} are one file ({where}): give each output its own path")
        seen[key] = (what, str(path), is_output)


def _reason(exc: OSError) -> str:
    return exc.strerror or exc.__class__.__name__


class PartialFile:
    """A text file written line by line into ``.<name>.partial`` beside ``path``, then moved onto
    ``path`` by :meth:`commit` (atomically, ``os.replace``) or removed by :meth:`abort`.

    ``what`` names the output in messages (``"results file"``, ``"log"``). Creating it makes the
    missing parent folders and opens the partial file, so an unwritable path fails here with an
    :class:`OutputError`, before any work is done. Each :meth:`write` is flushed to the
    operating system, so a killed process leaves everything written so far in :attr:`partial`.
    An existing target is left alone until :meth:`commit` replaces it.
    """

    def __init__(self, path: str | os.PathLike, what: str = "output", header: str | None = None) -> None:
        self.path = Path(path)
        self.what = what
        self.partial = self.path.with_name(f".{self.path.name}.partial")
        self.lines = 0
        self._fh: TextIO | None = None
        if self.path.is_dir():
            raise OutputError(f"{what} {self.path} cannot be written: it is a folder")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.partial, "w", encoding="utf-8", newline="\n")
        except (FileExistsError, NotADirectoryError) as exc:
            where = exc.filename or self.path.parent
            raise OutputError(f"{what} {self.path} cannot be written: {where} is not a folder") from None
        except OSError as exc:
            raise OutputError(f"{what} {self.path} cannot be written: {_reason(exc)}") from None
        if header is not None:
            self.write(header)
            self.lines = 0

    def _file(self) -> TextIO:
        if self._fh is None:  # pragma: no cover - __init__ raised before opening it
            raise OutputError(f"{self.what} {self.path}: the partial file was never opened")
        return self._fh

    def write(self, text: str) -> None:
        """Append ``text`` (whole lines, ending in ``\\n``) and flush it."""
        fh = self._file()
        try:
            fh.write(text)
            fh.flush()
        except OSError as exc:
            raise OutputError(f"{self.what} {self.path}: writing {self.partial.name} failed: {_reason(exc)}") from None
        self.lines += text.count("\n")

    @property
    def closed(self) -> bool:
        return self._fh is None or self._fh.closed

    def commit(self) -> Path:
        """Close, ``fsync`` and move the partial file onto :attr:`path`; returns the path.

        If the move fails, the partial file stays where it is (nothing written is lost) and an
        :class:`OutputError` says where the lines are.
        """
        fh = self._file()
        try:
            fh.flush()
            os.fsync(fh.fileno())
            fh.close()
            os.chmod(self.partial, 0o644)
            os.replace(self.partial, self.path)
        except OSError as exc:
            if not fh.closed:
                fh.close()
            if not self.partial.exists():  # never point at a file that is not there
                raise OutputError(f"{self.what} {self.path} cannot be written ({_reason(exc)}): its partial file "
                                  f"{self.partial} is gone") from None
            raise OutputError(f"{self.what} {self.path} cannot be written ({_reason(exc)}); its {self.lines} "
                              f"lines are kept in {self.partial}") from None
        return self.path

    def close(self) -> None:
        """Close the partial file and leave it where it is (neither committed nor removed)."""
        if self._fh is not None and not self._fh.closed:
            self._fh.close()

    def abort(self) -> None:
        """Close and remove the partial file; the target is untouched."""
        if self._fh is not None and not self._fh.closed:
            self._fh.close()
        try:
            os.unlink(self.partial)
        except OSError:
            pass
