"""The one range of random seeds every command and tracker accepts.

A seed is an integer in ``[0, SEED_MAX]``. ``SEED_MAX`` is the largest value every consumer
takes: OpenCV's ``cv2.setRNGSeed`` (the OpenCV baselines) stores a C ``int``; torch and NumPy
take larger values, but one range for every tracker keeps ``--seed`` meaning the same thing.
"""

from __future__ import annotations

import operator

from .errors import ConfigError

#: the largest seed (OpenCV's RNG seed is a C int)
SEED_MAX = 2**31 - 1


def check_seed(seed, what: str = "seed") -> int:
    """``seed`` as an ``int`` in ``[0, SEED_MAX]``, else :class:`ConfigError` naming ``what``."""
    try:
        if isinstance(seed, bool):
            raise TypeError
        seed = operator.index(seed)  # int, numpy integers; not floats, strings or bools
    except TypeError:
        raise ConfigError(f"{what} must be a whole number in 0..{SEED_MAX}, got {seed!r}") from None
    if not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{what} must be in 0..{SEED_MAX}, got {seed}")
    return int(seed)
