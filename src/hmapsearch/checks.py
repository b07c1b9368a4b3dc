"""Checks shipped with the package, for propagators and planners users write themselves.

In the manner of Gymnasium's ``check_env``: call them in your own tests.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


class CheckError(AssertionError):
    """A shipped check found a broken contract; the message says which."""


def check_propagator(fn: Callable[[np.ndarray, int], np.ndarray], *,
                     shape: tuple[int, int] = (24, 20), steps: int = 200,
                     rng: np.random.Generator | int | None = 0, atol: float = 1e-12) -> None:
    """Check a propagator ``fn(p, steps) -> new p`` with reflecting walls.

    Checks: the total mass is conserved within ``atol``; no value is negative; two calls give
    identical results; the input array is not modified; the result has the input's shape.

    Raises:
        CheckError: naming the contract that failed.
    """
    rng = np.random.default_rng(rng)
    p = rng.random(shape)
    p[rng.random(shape) < 0.5] = 0.0
    p /= p.sum()
    before = p.copy()
    a = np.asarray(fn(p, steps))
    if not np.array_equal(p, before):
        raise CheckError("propagator modified its input array")
    if a.shape != p.shape:
        raise CheckError(f"propagator changed the shape from {p.shape} to {a.shape}")
    if not np.isfinite(a).all():
        raise CheckError("propagator produced NaN or infinite values")
    if abs(a.sum() - 1.0) > atol:
        raise CheckError(f"mass not conserved: sum is {a.sum()!r} after {steps} steps")
    if a.min() < 0:
        raise CheckError(f"negative density: min is {a.min()!r}")
    b = np.asarray(fn(p, steps))
    if not np.array_equal(a, b):
        raise CheckError("propagator is not deterministic: two calls differ")
