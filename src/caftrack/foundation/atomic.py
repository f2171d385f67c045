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

The guarantees of every output caftrack writes (results, logs, records, manifests, reports; the
annotated video's partial file follows the same rules in :mod:`caftrack.io.video`):

* a target that exists and is not a regular file (a device such as ``/dev/null``, a FIFO, a
  socket, a folder) is refused before anything is written (:func:`check_target`): a commit would
  replace it with a regular file;
* a partial file is opened without following a symbolic link (``O_NOFOLLOW``; a link planted at its
  place is removed first, the link and not what it points to), so nothing outside the target's
  folder is ever written;
* a partial file is locked while its run writes it (``flock``): a second run on the same target
  fails at once, before it truncates the first one's lines, and the first run's commit moves what
  it wrote;
* the target is replaced only by :func:`os.replace` of a complete file (atomic): it is the old file
  or the new one, never a mix.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Mapping, TextIO

from .errors import OutputError

try:  # POSIX; elsewhere partial files are not locked
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]


@contextmanager
def atomic_path(path: str | os.PathLike, *, mkdir: bool = False) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success it replaces ``path``.

    Write the file at the yielded path inside the ``with`` block. When the block ends normally
    the file is made ``0o644`` and moved onto ``path`` with ``os.replace``; when it raises
    (any exception, ``KeyboardInterrupt`` too) the temporary file is removed and the exception
    goes on. ``mkdir=True`` creates the missing parent folders first.
    """
    path = Path(path)
    check_target(path)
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


def _mode(path: Path, failed: str, follow: bool) -> int | None:
    """``path``'s file mode (of what a link points to with ``follow``, else of the link), None when
    nothing is there; any other failure is an :class:`OutputError` beginning with ``failed``."""
    try:
        return (os.stat(path) if follow else os.lstat(path)).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise OutputError(f"{failed}: {exc.strerror or exc}") from None


def check_target(path: str | os.PathLike, what: str = "output") -> None:
    """Refuse a target that is not a regular file where one already exists (a character device
    such as ``/dev/null``, a FIFO, a socket: :func:`os.replace` would put a regular file in its
    place) or that is a folder: an :class:`OutputError` naming it. A missing target, or a
    symbolic link to a regular file, passes (the link itself is what a commit replaces)."""
    path = Path(path)
    mode = _mode(path, f"{what} {path} cannot be written", follow=True)
    if mode is None:  # not there (yet): creating it says what is wrong
        return
    if stat.S_ISDIR(mode):
        raise OutputError(f"{what} {path} cannot be written: it is a folder")
    if not stat.S_ISREG(mode):
        kind = ("a character device" if stat.S_ISCHR(mode) else "a block device" if stat.S_ISBLK(mode)
                else "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "not a regular file")
        raise OutputError(f"{what} {path} is {kind}: caftrack writes its outputs as regular files and never "
                          "replaces a special file; give a file path")


def clear_link(path: Path, what: str) -> None:
    """A symbolic link (or any non-regular file) left where a partial file goes is removed (the
    link itself, never what it points to), so that the partial file is created fresh in the
    folder; a folder there is refused."""
    mode = _mode(path, f"{what}: {path} cannot be checked", follow=False)
    if mode is None:
        return
    if stat.S_ISDIR(mode):
        raise OutputError(f"{what}: {path} is a folder where its partial file goes: move it away")
    if not stat.S_ISREG(mode):
        try:
            os.unlink(path)
        except OSError as exc:
            raise OutputError(f"{what}: {path} is not a regular file and cannot be removed: "
                              f"{exc.strerror or exc}") from None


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


def _close_quietly(fh: TextIO) -> None:
    """Close ``fh``; a buffer that cannot be written (a full disk) is dropped: the lines flushed
    before are in the file, and the caller has said so or will."""
    try:
        fh.close()
    except OSError:
        try:
            os.close(fh.fileno())
        except (OSError, ValueError):
            pass


def _open_locked(partial: Path, what: str, target: Path) -> TextIO:
    """``partial`` opened for writing, never through a symbolic link (``O_NOFOLLOW``), locked
    (``flock``, exclusive, held until it is closed: a second run writing the same target is refused
    before it truncates anything), then emptied."""
    flags = os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(partial, flags, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f"{what} {target}: a symbolic link appeared at {partial}; caftrack never writes "
                              "through one") from None
        raise
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OutputError(f"{what} {target}: {partial} is not a regular file")
        try:
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise OutputError(f"{what} {target} is being written by another run (its partial file {partial} is "
                              "locked): wait for it, or give another path") from None
        os.ftruncate(fd, 0)
        return os.fdopen(fd, "w", encoding="utf-8", newline="\n")
    except BaseException:
        os.close(fd)
        raise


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
        check_target(self.path, what)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            clear_link(self.partial, f"{what} {self.path}")
            self._fh = _open_locked(self.partial, what, self.path)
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
            raise OutputError(f"{self.what} {self.path}: writing {self.partial} failed ({_reason(exc)}); the "
                              f"{self.lines} lines written before are in it") from None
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
            fh.flush()  # every line on disk first: a full disk fails here, with the target untouched
            os.fsync(fh.fileno())
            os.fchmod(fh.fileno(), 0o644)
            check_target(self.path, self.what)  # a special file put there since the run began
        except OutputError:
            _close_quietly(fh)
            raise OutputError(f"{self.what} {self.path} is no longer a regular file; its {self.lines} lines are "
                              f"kept in {self.partial}") from None
        except OSError as exc:
            _close_quietly(fh)
            raise OutputError(f"{self.what} {self.path} cannot be written ({_reason(exc)}); the lines written "
                              f"before are in {self.partial}") from None
        try:
            os.replace(self.partial, self.path)  # under the lock: no other run writes this partial file
        except OSError as exc:
            _close_quietly(fh)
            if not self.partial.exists():  # never point at a file that is not there
                raise OutputError(f"{self.what} {self.path} cannot be written ({_reason(exc)}): its partial file "
                                  f"{self.partial} is gone") from None
            raise OutputError(f"{self.what} {self.path} cannot be written ({_reason(exc)}); its {self.lines} "
                              f"lines are kept in {self.partial}") from None
        _close_quietly(fh)  # flushed above: nothing is left to write
        return self.path

    def close(self) -> None:
        """Close the partial file and leave it where it is (neither committed nor removed)."""
        if self._fh is not None and not self._fh.closed:
            _close_quietly(self._fh)

    def abort(self) -> None:
        """Close and remove the partial file; the target is untouched."""
        if self._fh is not None and not self._fh.closed:
            _close_quietly(self._fh)
        try:
            os.unlink(self.partial)
        except OSError:
            pass
