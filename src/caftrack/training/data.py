"""Training images for the auto-encoders: reading a collection and sampling augmented views.

Paper III.A trains on 0.3 million 32x32 images drawn from the 80 Million Tiny Images set,
which its authors withdrew in 2020. CIFAR-10 (a curated subset of it, 60,000 images) is the
substitute; to reach the paper's count we sample 300,000 views (docs/deviations.md):

* the first pass over the collection holds every image once, unchanged;
* every further view is a random image with a random horizontal flip and a random square
  crop whose side is a uniform fraction in ``[crop_min, 1]`` of 32 px at a random position,
  resized back to 32x32 (bilinear) - i.e. small crops and rescales.

All randomness comes from one seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from pathlib import Path

import cv2
import numpy as np

from ..foundation.errors import FrameError, TrainingError
from ..foundation.images import IMAGE_SUFFIXES, decode_image, is_image_name


def _decode(data: bytes, name: str) -> np.ndarray:
    try:
        img = decode_image(data, name, cv2.IMREAD_COLOR)  # the readers' one check + decoder
    except FrameError as exc:
        raise TrainingError(f"training {exc}") from None
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if gray.shape != (32, 32):
        gray = cv2.resize(gray, (32, 32), interpolation=cv2.INTER_AREA)
    return gray


def _from_zip(path: Path, prefix: str | None) -> list[tuple[str, np.ndarray]]:
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError):
        raise TrainingError(f"{path} is not a readable zip file") from None
    with zf:
        names = sorted(n for n in zf.namelist()
                       if n.lower().endswith(IMAGE_SUFFIXES) and (prefix is None or n.startswith(prefix)))
        out = []
        for n in names:
            try:
                data = zf.read(n)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError, RuntimeError) as exc:
                first = (str(exc).splitlines() or [type(exc).__name__])[0]
                raise TrainingError(f"{path}: member {n} is damaged ({first})") from None
            out.append((n, _decode(data, f"{path}:{n}")))
        return out


def _from_folder(path: Path, prefix: str | None) -> list[tuple[str, np.ndarray]]:
    files = sorted(p for p in path.rglob("*") if is_image_name(p.name) and p.is_file())
    out = []
    for p in files:
        rel = p.relative_to(path).as_posix()
        if prefix is None or rel.startswith(prefix):
            try:
                data = p.read_bytes()
            except OSError as exc:
                raise TrainingError(f"training image {p} cannot be read ({exc.strerror or exc})") from None
            out.append((rel, _decode(data, str(p))))
    return out


def _first_index(mask: np.ndarray) -> int:
    return int(np.argwhere(mask.reshape(len(mask), -1).any(axis=1))[0, 0])


def _from_npy(path: Path) -> np.ndarray:
    """An ``(N, 32, 32)``, ``(N, 32, 32, 1)`` or ``(N, 32, 32, 3)`` (RGB) array as uint8 gray.

    ``uint8`` is taken as is; other integer types must lie in 0..255; floats must be finite and
    lie in [0, 1] (scaled by 255: what image libraries produce) or, when some value exceeds 1,
    in [0, 255]. Values are scaled and rounded *before* the colour conversion.
    """
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise TrainingError(f"{path} is not a readable .npy array ({first})") from None
    shape_ok = arr.ndim == 3 and arr.shape[1:] == (32, 32) or arr.ndim == 4 and arr.shape[1:3] == (32, 32) \
        and arr.shape[3] in (1, 3)
    if not shape_ok:
        raise TrainingError(f"{path} holds an array of shape {arr.shape}; expected (N, 32, 32) gray or "
                            f"(N, 32, 32, 3) RGB")
    kind = arr.dtype.kind
    if kind not in "uif":
        raise TrainingError(f"{path} holds {arr.dtype} values; expected uint8, integers in 0..255 or floats "
                            f"in [0, 1] or [0, 255]")
    if len(arr) and arr.dtype != np.uint8:
        if kind == "f":
            bad = ~np.isfinite(arr)
            if bad.any():
                raise TrainingError(f"{path} holds {int(bad.sum())} NaN or infinite value(s) (first in image "
                                    f"{_first_index(bad)})")
        lo, hi = float(arr.min()), float(arr.max())
        if kind == "f" and lo >= 0 and hi <= 1:
            a = arr.astype(np.float64) * 255.0  # floats in [0, 1]: scaled, not cast
        elif lo >= 0 and hi <= 255:
            a = arr.astype(np.float64)
        else:
            expect = "[0, 1] or [0, 255]" if kind == "f" else "0..255"
            raise TrainingError(f"{path} holds {arr.dtype} values in [{lo:g}, {hi:g}]; expected {expect}")
        arr = np.clip(np.rint(a), 0, 255).astype(np.uint8)
    if arr.ndim == 4 and arr.shape[3] == 1:
        arr = arr[..., 0]
    elif arr.ndim == 4:  # (N, 32, 32, 3), taken as RGB (numpy/CIFAR convention)
        arr = np.stack([cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2GRAY) for a in arr]) if len(arr) \
            else np.zeros((0, 32, 32), np.uint8)
    return np.ascontiguousarray(arr)


def load_gray_images(source: str | Path, prefix: str | None = None) -> np.ndarray:
    """Read a zip, a folder of images, or a ``.npy`` array as ``(N, 32, 32)`` uint8 gray images.

    ``prefix`` keeps only zip members / relative paths starting with it (e.g. ``"train/"`` for
    CIFAR-10's training split). Images are sorted by name, so the order is reproducible. Every
    image goes through the readers' one check (:mod:`caftrack.foundation.images`: an empty or truncated
    file is refused); a damaged zip member, a ``.npy`` of the wrong dtype, range or shape or
    with NaN, and a collection whose images are all one flat gray level raise
    :class:`~caftrack.foundation.errors.TrainingError` naming the problem.
    """
    path = Path(source)
    if not path.exists():
        raise TrainingError(f"training images {path} do not exist")
    if path.is_dir():
        items = _from_folder(path, prefix)
        arr = np.stack([a for _, a in items]) if items else np.zeros((0, 32, 32), np.uint8)
    elif path.suffix.lower() == ".zip":
        items = _from_zip(path, prefix)
        arr = np.stack([a for _, a in items]) if items else np.zeros((0, 32, 32), np.uint8)
    elif path.suffix.lower() == ".npy":
        arr = _from_npy(path)
    else:
        raise TrainingError(f"training images {path}: expected a .zip, a .npy or a folder of images")
    if len(arr) == 0:
        raise TrainingError(f"training images {path} hold no images" + (f" under {prefix!r}" if prefix else ""))
    if arr.min() == arr.max():
        raise TrainingError(f"training images {path}: all {len(arr)} images are one flat gray level "
                            f"({int(arr.min())}); nothing to learn")
    return arr


def source_digest(source: str | Path) -> str:
    """SHA-256 of a file, or of a folder's sorted (relative path, file digest) list."""
    path = Path(source)
    h = hashlib.sha256()
    if path.is_dir():
        for p in sorted(q for q in path.rglob("*") if q.is_file()):
            h.update(p.relative_to(path).as_posix().encode())
            h.update(hashlib.sha256(p.read_bytes()).digest())
    else:
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def array_digest(arr: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).tobytes()).hexdigest()


def sample_views(images: np.ndarray, count: int, rng: np.random.Generator, crop_min: float = 0.75) -> np.ndarray:
    """``count`` 32x32 views of ``images``: one unchanged copy each first, then augmented views."""
    n = len(images)
    out = np.empty((count, 32, 32), np.uint8)
    first = min(count, n)
    out[:first] = images[rng.permutation(n)[:first]]
    for i in range(first, count):
        img = images[rng.integers(n)]
        if rng.random() < 0.5:
            img = img[:, ::-1]
        side = int(round(32 * rng.uniform(crop_min, 1.0)))
        x0 = int(rng.integers(0, 32 - side + 1))
        y0 = int(rng.integers(0, 32 - side + 1))
        crop = np.ascontiguousarray(img[y0:y0 + side, x0:x0 + side])
        out[i] = crop if side == 32 else cv2.resize(crop, (32, 32), interpolation=cv2.INTER_LINEAR)
    return out


def split_holdout(images: np.ndarray, holdout: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Set aside ``holdout`` random images (never trained on) to measure reconstruction error."""
    if holdout <= 0:
        return images, images[:0]
    if holdout >= len(images):
        raise TrainingError(f"--holdout {holdout} leaves no training images out of {len(images)}")
    perm = rng.permutation(len(images))
    return images[np.sort(perm[holdout:])], images[np.sort(perm[:holdout])]
