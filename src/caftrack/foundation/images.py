"""The one image check and decoder behind every reader: tracked frames, benchmark sequences
and training images, and which files count as images.

This module sits below the tracker core, ``io`` and ``bench`` (it imports only
:mod:`caftrack.foundation.errors`), so that the training code and the frame sources share it.

OpenCV decodes a truncated JPEG without an error: libjpeg prints "Premature end of JPEG file"
on stderr and fills the missing rows with gray, and a cut PNG can decode the same way. So
before decoding, :func:`check_image_bytes` checks the file's structure:

* an empty (0-byte) file is refused;
* a JPEG (``FF D8`` at the start) must end with its end-of-image marker ``FF D9`` (zero
  padding after it is allowed);
* a PNG must hold its closing ``IEND`` chunk (with the chunk's CRC after it);
* a BMP must be as long as its header's file size (and hold the pixel offset it names).

Then ``cv2.imdecode`` decodes the bytes; anything it cannot decode is refused too. A JPEG whose
entropy-coded data libjpeg finds corrupt (a file cut in the middle with an end marker after the cut
decodes, with "Corrupt JPEG data" on stderr and gray rows) is refused as well: the decoder's
warnings are read from file descriptor 2 while it runs. A file larger than :data:`MAX_IMAGE_BYTES`
is refused before it is read. Every refusal is a :class:`~caftrack.foundation.errors.FrameError`
whose message names the file and the problem.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from .errors import FrameError
from .native_stderr import captured_stderr

#: the largest image file read (a 100-megapixel RGB PNG is about 300 MB): a larger file named
#: ``.jpg`` is refused before its bytes are read
MAX_IMAGE_BYTES = 512 * 2**20
#: what libjpeg prints for data it decodes with gaps filled in
_JPEG_WARNINGS = (b"Corrupt JPEG data", b"Premature end of JPEG", b"Invalid JPEG", b"Bogus")

#: image file suffixes the folder readers pick up (compared lower-case)
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")

_JPEG = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"
_PNG = b"\x89PNG\r\n\x1a\n"
_BMP = b"BM"


def check_image_bytes(data: bytes, name: str) -> None:
    """Raise :class:`FrameError` if ``data`` is empty or a truncated JPEG / PNG / BMP.

    ``name`` (a path, or ``archive.zip:member``) goes into the message. Formats other than these
    three are left to the decoder.
    """
    if len(data) == 0:
        raise FrameError(f"image {name} is empty (0 bytes)")
    if data[:2] == _JPEG:
        if not data.rstrip(b"\x00").endswith(_JPEG_EOI):
            raise FrameError(f"image {name} is a truncated JPEG (no end-of-image marker at its end; "
                             f"{len(data)} bytes)")
    elif data[:8] == _PNG:
        at = data.rfind(b"IEND")
        if at < 12 or at + 8 > len(data):
            raise FrameError(f"image {name} is a truncated PNG (no IEND chunk at its end; {len(data)} bytes)")
    elif data[:2] == _BMP and len(data) >= 14:
        size = int.from_bytes(data[2:6], "little")
        offset = int.from_bytes(data[10:14], "little")
        if (size and len(data) < size) or len(data) < offset:
            raise FrameError(f"image {name} is a truncated BMP ({len(data)} of {max(size, offset)} bytes)")


def decode_image(data: bytes, name: str, flags: int = cv2.IMREAD_UNCHANGED) -> np.ndarray:
    """Check (:func:`check_image_bytes`) and decode ``data`` with ``cv2.imdecode(data, flags)``.

    Returns the array OpenCV returns (``cv2.imread`` of the same file with the same flags gives
    the same pixels). Raises :class:`FrameError` naming ``name`` when the bytes are empty,
    truncated or not an image.
    """
    check_image_bytes(data, name)
    warned = b""
    try:
        if data[:2] == _JPEG:
            img, warned = _decode_watching_stderr(data, flags)
        else:
            img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:
        img = None
    if img is None or img.size == 0:
        raise FrameError(f"image {name} cannot be decoded (corrupt or not an image)")
    if any(w in warned for w in _JPEG_WARNINGS):
        first = warned.decode("utf-8", "replace").strip().splitlines()[0]
        raise FrameError(f"image {name} is a corrupt JPEG (the decoder says: {first})")
    return img


def _decode_watching_stderr(data: bytes, flags: int) -> tuple[np.ndarray | None, bytes]:
    """``cv2.imdecode`` and what the decoder wrote on fd 2 meanwhile (:mod:`.native_stderr`)."""
    with captured_stderr() as out:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    return img, out[0]


def read_image_file(path: str | Path, flags: int = cv2.IMREAD_UNCHANGED) -> np.ndarray:
    """Read and :func:`decode_image` the file ``path``; a missing or unreadable file is a
    :class:`FrameError` too."""
    p = Path(path)
    if not p.is_file():
        raise FrameError(f"image {p} does not exist or is not a file")
    try:
        size = p.stat().st_size
        if size > MAX_IMAGE_BYTES:
            raise FrameError(f"image {p} is {size / 2**20:,.0f} MiB: larger than any frame caftrack reads "
                             f"(at most {MAX_IMAGE_BYTES // 2**20} MiB)")
        data = p.read_bytes()
    except OSError as exc:
        raise FrameError(f"image {p} cannot be read ({exc.strerror or exc})") from None
    return decode_image(data, str(p), flags)


def natural_key(name: str) -> list:
    """Sort key: ``img2.jpg`` before ``img10.jpg`` (numbers compared as numbers, text lower-case)."""
    return [int(t) if t.isdecimal() else t.lower() for t in re.split(r"(\d+)", name)]


def is_image_name(name: str) -> bool:
    """Whether a file called ``name`` counts as an image: an :data:`IMAGE_SUFFIXES` suffix (any
    case), and not hidden (a dot-file such as ``.hidden.jpg`` or macOS's ``._0001.jpg`` is not a frame)."""
    return not name.startswith(".") and Path(name).suffix.lower() in IMAGE_SUFFIXES


def image_files(folder: str | Path) -> list[Path]:
    """The image files (:func:`is_image_name`) directly in ``folder``, in natural order."""
    files = [f for f in Path(folder).iterdir() if is_image_name(f.name) and f.is_file()]
    return sorted(files, key=lambda f: natural_key(f.name))
