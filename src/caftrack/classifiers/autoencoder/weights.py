"""Reading and writing the two auto-encoders as ``.safetensors`` (never pickle).

One file holds both networks of III.A under the prefixes ``gray.`` and ``gradient.``
(e.g. ``gray.encoder.0.weight``). :func:`load_autoencoders` checks every tensor's name and
shape and raises :class:`~caftrack.foundation.errors.WeightsError` with one line naming the problem.
The default weights ship inside the package (``caftrack/data/weights``) with a JSON model
card saying exactly how they were made.

Files are written by :func:`save_tensors`, whose bytes depend only on the tensors and the
metadata: safetensors stores the metadata as a JSON object in the order of a Rust hash map,
which changes from process to process, so the header is rewritten with the metadata keys
sorted. The same training run therefore gives the same file, checksum included.

Importing this module does not import torch (the benchmark runner reads
:func:`shipped_weights_path` to fingerprint CAF jobs).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from ...foundation.atomic import atomic_path
from ...foundation.errors import WeightsError
from .channels import CHANNELS

SHIPPED_NAME = "caf-dae.safetensors"


def shipped_weights_path() -> Path:
    """Path of the default weights inside the installed package."""
    return Path(str(resources.files("caftrack") / "data" / "weights" / SHIPPED_NAME))


def shipped_model_card() -> dict:
    """The JSON model card of the shipped weights."""
    return json.loads(shipped_weights_path().with_suffix(".json").read_text())


def canonical_bytes(data: bytes) -> bytes:
    """``data`` (a whole safetensors file) with its header's ``__metadata__`` keys sorted.

    The header is re-serialised compactly (as safetensors writes it) and padded with spaces to
    a multiple of 8 bytes; the tensor bytes after it are unchanged.
    """
    n = int.from_bytes(data[:8], "little")
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", None)
    ordered = ({"__metadata__": dict(sorted(meta.items()))} if meta else {}) | header
    text = json.dumps(ordered, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    text += b" " * (-len(text) % 8)
    return len(text).to_bytes(8, "little") + text + data[8 + n:]


def save_tensors(path: str | Path, tensors: dict, metadata: dict[str, str] | None = None, *,
                 mkdir: bool = False) -> Path:
    """Write ``tensors`` (name -> contiguous torch tensor) and ``metadata`` to ``path``
    atomically, with the same bytes for the same input (:func:`canonical_bytes`)."""
    from safetensors.torch import save

    path = Path(path)
    data = canonical_bytes(save(tensors, metadata=metadata))
    with atomic_path(path, mkdir=mkdir) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return path


def state_tensors(models: dict, dtype=None) -> dict:
    """``{"<channel>.<parameter>": tensor}`` of ``{channel: DeepAutoEncoder}`` in ``dtype``
    (default float32)."""
    import torch

    dtype = dtype or torch.float32
    out = {}
    for channel, model in models.items():
        for k, v in model.state_dict().items():
            out[f"{channel}.{k}"] = v.detach().to(dtype).contiguous()
    return out


def save_autoencoders(path: str | Path, models: dict, dtype=None, metadata: dict[str, str] | None = None) -> Path:
    """Write ``{"gray": dae, "gradient": dae}`` to ``path`` atomically (byte-reproducible)."""
    return save_tensors(path, state_tensors(models, dtype), metadata, mkdir=True)


def read_tensors(path: str | Path) -> dict:
    """All tensors of a safetensors file, or WeightsError if it is missing or not safetensors."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if path.is_dir():
        raise WeightsError(f"weights file {path} is a folder, not a .safetensors file")
    if not path.is_file():
        raise WeightsError(f"weights file {path} does not exist")
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise WeightsError(f"weights file {path} is not a valid safetensors file ({first})") from None


def load_autoencoders(path: str | Path | None = None, channels: tuple[str, ...] = CHANNELS) -> dict:
    """Load the auto-encoders of ``channels`` from ``path`` (default: the shipped weights), as float32."""
    import torch

    from .network import DeepAutoEncoder

    path = Path(path) if path is not None else shipped_weights_path()
    tensors = read_tensors(path)
    held = sorted({k.split(".", 1)[0] for k in tensors})
    models = {}
    for channel in channels:
        if not any(k.startswith(f"{channel}.") for k in tensors):
            raise WeightsError(f"weights file {path} has no {channel} network (it holds: {', '.join(held) or 'none'}); "
                               f"a tracker that runs the {channel} classifier needs one")
        model = DeepAutoEncoder()
        expected = model.state_dict()
        state = {}
        for k, ref in expected.items():
            key = f"{channel}.{k}"
            if key not in tensors:
                raise WeightsError(f"weights file {path} has no tensor {key!r}")
            t = tensors[key]
            if tuple(t.shape) != tuple(ref.shape):
                raise WeightsError(
                    f"weights file {path}: tensor {key!r} has shape {tuple(t.shape)}, expected {tuple(ref.shape)}")
            if not t.is_floating_point():  # a cast to integers keeps shapes and loses every weight
                raise WeightsError(f"weights file {path}: tensor {key!r} is {str(t.dtype).replace('torch.', '')}, "
                                   "not floating point (float16, bfloat16, float32 or float64)")
            if not torch.isfinite(t).all():
                raise WeightsError(f"weights file {path}: tensor {key!r} holds NaN or infinite values")
            state[k] = t.to(torch.float32)
        model.load_state_dict(state)
        model.eval()
        models[channel] = model
    return models


class Autoencoders:
    """The networks of ``channels`` from the weights file ``path`` (None: the shipped weights),
    read and checked once (:func:`load_autoencoders`); :meth:`network` gives one."""

    def __init__(self, path: str | Path | None = None, channels: tuple[str, ...] = CHANNELS):
        self.path = Path(path) if path is not None else shipped_weights_path()
        self._models = load_autoencoders(self.path, tuple(channels))

    def network(self, channel: str):
        """The float32 :class:`~caftrack.classifiers.autoencoder.network.DeepAutoEncoder` of ``channel``."""
        return self._models[channel]
