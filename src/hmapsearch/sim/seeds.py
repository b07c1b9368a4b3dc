"""Seeds: one child of one SeedSequence per trial, split into a target and a sensor stream."""

from __future__ import annotations

import numpy as np

from hmapsearch.errors import HmapsearchError


def trial_seed(root: int, index: int) -> np.random.SeedSequence:
    """The seed of trial ``index`` under root seed ``root``: one child of one SeedSequence.

    It depends on nothing else, so trial 17 is the same on one core or forty, and the same
    for every variant of a scenario (the variants are compared on the same targets).
    """
    return np.random.SeedSequence(root, spawn_key=(index,))


def generators(seed) -> tuple[np.random.Generator, np.random.Generator]:
    """Two independent streams: the true target's, and the sensors' and planners'."""
    if isinstance(seed, np.random.SeedSequence):
        # the children by key, not by spawn(): spawn() counts, so a reused seed would drift
        a, b = (np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, k),
                                       pool_size=seed.pool_size) for k in (0, 1))
        return np.random.default_rng(a), np.random.default_rng(b)
    if not (seed is None or isinstance(seed, np.random.Generator) or (
            isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0)):
        raise HmapsearchError(f"seed must be an integer >= 0, a SeedSequence or a Generator "
                              f"(or None), got {seed!r}")
    g = np.random.default_rng(seed)
    a, b = g.spawn(2)
    return a, b
