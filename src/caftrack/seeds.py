"""The one range of random seeds every command and tracker accepts.

A seed is an integer in ``[0, SEED_MAX]``. ``SEED_MAX`` is the largest value every consumer
takes: OpenCV's ``cv2.setRNGSeed`` (the OpenCV baselines) stores a C ``int``; torch and NumPy
take larger values, but one range for every tracker keeps ``--seed`` meaning the same thing.
"""

from __future__ import annotations

from .errors import ConfigError

#: the largest seed (OpenCV's RNG seed is a C int)
SEED_MAX = 2**31 - 1


def check_seed(seed, what: str = "seed") -> int:
    """``seed`` as an ``int`` in ``[0, SEED_MAX]``, else :class:`ConfigError` naming ``what``."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        try:
            if isinstance(seed, bool) or float(seed) != int(seed):
                raise ValueError
            seed = int(seed)
        except (TypeError, ValueError, OverflowError):
            raise ConfigError(f"{what} must be a whole number in 0..{SEED_MAX}, got {seed!r}") from None
    if not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{what} must be in 0..{SEED_MAX}, got {seed}")
    return int(seed)
