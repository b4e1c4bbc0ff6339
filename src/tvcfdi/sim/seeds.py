"""The seeds of the simulator's random streams: what a valid seed is.

A light module (no numpy, no numba), so that the command line and the campaign definitions
check a seed before they import the simulator.
"""

from __future__ import annotations

import operator

__all__ = ["SEED_LIMIT", "seed_rule"]

#: Seeds are integers ``0 <= seed < SEED_LIMIT``: the closed loop seeds each run's random
#: streams from ``(seed, run)`` as signed 64-bit integers (``tvcfdi.sim.kernels.rng_seed``).
SEED_LIMIT = 2**63


def seed_rule(seed: object) -> str | None:
    """Why ``seed`` is not a valid seed (None when it is): an integer in ``[0, 2**63)``.

    Examples
    --------
    >>> seed_rule(5_000_000_000) is None, seed_rule(-1)[:30]
    (True, 'must be an integer from 0 to 2')
    """
    if isinstance(seed, bool):
        return "must be an integer"
    try:
        value = operator.index(seed)   # Python and numpy integers; not floats or strings
    except TypeError:
        return "must be an integer"
    if not 0 <= value < SEED_LIMIT:
        return (f"must be an integer from 0 to 2**63 - 1 = {SEED_LIMIT - 1} (the random "
                f"streams are seeded from a signed 64-bit integer)")
    return None
