r"""Explicit FTCS propagation of the target density (paper eqs. 4-7).

.. math::
    p_{i,j}^{k+1} = p_{i,j}^k + \Delta t \Big( \tfrac{\sigma_x^2}{2\Delta x^2}
    (p_{i,j-1} - 2p_{i,j} + p_{i,j+1}) + \tfrac{\sigma_y^2}{2\Delta y^2}
    (p_{i-1,j} - 2p_{i,j} + p_{i+1,j}) \Big)

followed, when a hospitability map is given, by the measurement of eq. 7,
``p⁺ = p⁻ ⊙ H / Σ(p⁻ ⊙ H)``, once per step. The scheme is stable only while
``Δt·(σx²/Δx² + σy²/Δy²) <= 1``; a larger ``dt`` is split into the fewest equal sub-steps that
satisfy the bound (with a warning, once), or refused with ``strict=True``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numba
import numpy as np

from hmapsearch.common.guards import SUBSTEPS_ENV, check_work, substep_limit
from hmapsearch.density import kernels
from hmapsearch.errors import HmapsearchError, StabilityError, ZeroMassError
from hmapsearch.hmap import HospitabilityMap, as_array

BOUNDARIES = ("reflect", "absorb")
HMAP_MODES = ("multiply", "barrier")
#: A single density of at least this many cells is stepped with row blocks over the threads
#: (bit-identical to one thread); smaller ones run on one thread, where threading costs more.
PARALLEL_MIN_CELLS = 256 * 256
#: Cell updates of one compiled call of a long propagation (about 0.1 s): between the calls
#: Python sees Ctrl-C and SIGTERM, which a compiled loop does not.
CHUNK_CELL_UPDATES = 2**27


class SubstepWarning(UserWarning):
    """A time step above the stability bound was split into sub-steps."""


@dataclass(frozen=True, kw_only=True, slots=True)
class StepPlan:
    """How one step of ``dt`` is carried out: ``nsub`` sub-steps with coefficients ``cx, cy``."""

    nsub: int
    cx: float
    cy: float
    courant: float


def _pair(value: float | tuple[float, float] | list[float], name: str) -> tuple[float, float]:
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        a = b = float(value)
    else:
        try:
            a, b = (float(v) for v in value)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise HmapsearchError(
                f"{name} must be a number or a pair of numbers, got {value!r}"
            ) from None
    for v in (a, b):
        if not math.isfinite(v) or v <= 0:
            raise HmapsearchError(f"{name} must be finite and > 0, got {value!r}")
    return a, b


def courant_number(dt: float, sigma: float | tuple[float, float],
                   spacing: tuple[float, float] = (1.0, 1.0)) -> float:
    """``Δt·(σx²/Δx² + σy²/Δy²)``: the FTCS scheme is stable while this is ``<= 1``."""
    sx, sy = _pair(sigma, "sigma")
    dx, dy = _pair(spacing, "spacing")
    return float(dt) * (sx * sx / (dx * dx) + sy * sy / (dy * dy))


def plan_step(dt: float, sigma: float | tuple[float, float],
              spacing: tuple[float, float] = (1.0, 1.0), *, strict: bool = False,
              warn: bool = True, max_substeps: int | None = None) -> StepPlan:
    """Split a step of ``dt`` into the fewest equal stable sub-steps.

    Args:
        max_substeps: Refuse a step that needs more sub-steps than this (default
            :func:`hmapsearch.common.guards.substep_limit`, 10 000 unless
            ``HMAPSEARCH_MAX_SUBSTEPS`` says otherwise): it would run for hours.

    Raises:
        StabilityError: ``strict`` and ``dt`` is above the stability bound.
        HmapsearchError: ``dt``, ``sigma`` or ``spacing`` not finite and positive; a step
            that needs more than ``max_substeps`` sub-steps, or so many that the count
            overflows.
    """
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (
        math.isfinite(dt) and dt > 0
    ):
        raise HmapsearchError(f"dt must be a finite number > 0, got {dt!r}")
    sx, sy = _pair(sigma, "sigma")
    dx, dy = _pair(spacing, "spacing")
    courant = courant_number(dt, (sx, sy), (dx, dy))
    if not math.isfinite(courant):
        raise HmapsearchError(f"dt={dt!r} with sigma={(sx, sy)!r}, spacing={(dx, dy)!r}: "
                              "dt·(σx²/Δx² + σy²/Δy²) overflows; lower dt or sigma")
    nsub = 1
    if courant > 1.0:
        bound = 1.0 / (sx * sx / (dx * dx) + sy * sy / (dy * dy))
        if strict:
            raise StabilityError(
                f"dt={dt!r} is unstable for sigma={(sx, sy)!r}, spacing={(dx, dy)!r}: "
                f"dt·(σx²/Δx² + σy²/Δy²) = {courant:.6g} > 1; use dt <= {bound:.6g}"
            )
        nsub = math.ceil(courant - 1e-12)
        limit = substep_limit() if max_substeps is None else max_substeps
        if nsub > limit:
            raise HmapsearchError(
                f"dt={dt!r} with sigma={(sx, sy)!r}, spacing={(dx, dy)!r} needs {nsub} FTCS "
                f"sub-steps per step, more than the limit of {limit}: lower dt or sigma (dt <= "
                f"{bound * limit:.6g} keeps within it), or raise the limit with "
                f"{SUBSTEPS_ENV}")
        if warn:
            warnings.warn(
                f"dt={dt!r} exceeds the FTCS stability bound {bound:.6g}; "
                f"each step runs as {nsub} equal sub-steps",
                SubstepWarning,
                stacklevel=3,
            )
    sub = float(dt) / nsub
    return StepPlan(nsub=nsub, cx=sub * sx * sx / (2 * dx * dx), cy=sub * sy * sy / (2 * dy * dy),
                    courant=courant)


def _check_density(p: object, name: str = "p", ndim: int = 2) -> np.ndarray:
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != ndim:
        raise HmapsearchError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if min(arr.shape[-2:]) < 2:
        raise HmapsearchError(f"{name} must have at least 2 cells on each axis, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise HmapsearchError(f"{name} must be finite: it holds NaN or infinite values")
    if (arr < 0).any():
        raise HmapsearchError(f"{name} must be >= 0: min is {arr.min()!r}")
    return arr


def _check_steps(steps: object) -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
        raise HmapsearchError(f"steps must be an integer >= 0, got {steps!r}")
    return int(steps)


def _check_mode(mode: str) -> bool:
    if mode not in HMAP_MODES:
        raise HmapsearchError(f"hmap_mode must be one of {HMAP_MODES}, got {mode!r}")
    return mode == "barrier"


def barrier_weights(h: np.ndarray) -> np.ndarray:
    """``w = H / max H``: the probability that a move into a cell is taken (barrier mode)."""
    return np.ascontiguousarray(h / h.max())


def _check_boundary(boundary: str) -> bool:
    if boundary not in BOUNDARIES:
        raise HmapsearchError(f"boundary must be one of {BOUNDARIES}, got {boundary!r}")
    return boundary == "absorb"


def propagate(p: np.ndarray, *, steps: int, dt: float, sigma: float | tuple[float, float],
              spacing: tuple[float, float] = (1.0, 1.0),
              hmap: HospitabilityMap | np.ndarray | None = None,
              boundary: str = "reflect", strict: bool = False,
              hmap_mode: str = "multiply", max_substeps: int | None = None) -> np.ndarray:
    """Advance a density ``steps`` time steps of ``dt`` (eq. 6, then eq. 7 once per step).

    A long run is refused before it starts when it would take more than
    :func:`hmapsearch.common.guards.work_limit` cell updates (``HMAPSEARCH_MAX_CELL_UPDATES``), and
    runs in pieces, so that Ctrl-C and SIGTERM stop it within a fraction of a second.

    Args:
        p: ``(ny, nx)`` density, finite and ``>= 0``. Never modified.
        steps: Number of time steps.
        dt: Time step.
        sigma: ``σ`` or ``(σx, σy)``: diffusion along columns (``x1``) and rows (``x2``).
        spacing: Cell size ``(Δx, Δy)``.
        hmap: Hospitability map ``H`` (a plain array or :class:`HospitabilityMap`). When given,
            each step ends with ``p ← p ⊙ H / Σ(p ⊙ H)``.
        boundary: ``"reflect"`` (zero flux, mass conserved) or ``"absorb"``.
        strict: Raise :class:`StabilityError` instead of splitting an unstable ``dt``.
        hmap_mode: ``"multiply"``, the paper's eq. 7 after every step; or ``"barrier"``, a
            mass-conserving walk in which a move into a cell is taken with probability
            ``H / max H`` (see :func:`kernels.barrier_step`). On roads one cell wide, eq. 7
            keeps the density near the junction (mass diffusing off the road is removed, less
            so where roads meet); the barrier walk spreads it along the roads.
        max_substeps: Refuse a step that needs more sub-steps than this (default
            :func:`hmapsearch.common.guards.substep_limit`; see :func:`plan_step`).

    Returns:
        A new array holding the density after ``steps`` steps.

    Raises:
        HmapsearchError: bad input; ZeroMassError when a product ``p ⊙ H`` has no mass.
    """
    arr = _check_density(p)
    steps = _check_steps(steps)
    absorbing = _check_boundary(boundary)
    barrier = _check_mode(hmap_mode)
    step = plan_step(dt, sigma, spacing, strict=strict, max_substeps=max_substeps)
    use_h = hmap is not None
    h = as_array(hmap, arr.shape) if use_h else np.ones((1, 1))
    check_work(steps * step.nsub * arr.size,
               f"propagate(steps={steps}) of dt={dt!r} with sigma={sigma!r}: {steps} step(s) of "
               f"{step.nsub} sub-step(s) on {arr.shape[1]} x {arr.shape[0]} cells",
               "take fewer steps, a smaller dt or sigma, or a coarser grid")
    if steps == 0:
        return arr.copy()
    if barrier and use_h:
        return _barrier_chunks(np.ascontiguousarray(arr), barrier_weights(h), steps * step.nsub,
                               step, absorbing)
    parallel = arr.size >= PARALLEL_MIN_CELLS and numba.get_num_threads() > 1
    a, b = np.array(arr, dtype=np.float64, order="C"), np.empty_like(arr)
    h = np.ascontiguousarray(h)
    scale, total, nsub = 1.0, steps * step.nsub, step.nsub
    for s0 in range(0, total, _chunk(arr.size)):  # in pieces: Ctrl-C and SIGTERM get through
        s1 = min(s0 + _chunk(arr.size), total)
        bad, scale = kernels.propagate_substeps(a, b, h, s0, s1, nsub, step.cx, step.cy, scale,
                                                absorbing, use_h, parallel)
        if bad >= 0:
            raise ZeroMassError(
                f"the density has no mass on hospitable cells at step {bad + 1}: "
                "Σ(p ⊙ H) = 0, so it cannot be normalised (eq. 7)"
            )
        if (s1 - s0) % 2:
            a, b = b, a
    if use_h and scale != 1.0:
        with np.errstate(under="ignore"):  # cells far out of the spread: 0, as one piece gave
            a *= scale
    return a


def _chunk(cells: int) -> int:
    """Sub-steps of one compiled call on ``cells`` cells: about :data:`CHUNK_CELL_UPDATES`."""
    return max(1, CHUNK_CELL_UPDATES // max(cells, 1))


def _barrier_chunks(p: np.ndarray, w: np.ndarray, total: int, step: StepPlan,
                    absorbing: bool) -> np.ndarray:
    """``total`` barrier sub-steps of ``p``, in pieces (a step of the walk is a pure function of
    the density, so the pieces give the same bits)."""
    a, b, work = p, np.empty_like(p), np.empty_like(p)
    for s0 in range(0, total, _chunk(p.size)):
        n = min(_chunk(p.size), total - s0)
        kernels.barrier_into(a, w, b, work, n, step.cx, step.cy, absorbing)
        a, b = b, (a if a is not p else np.empty_like(p))
    return a


def propagate_batch(P: np.ndarray, *, steps: int, dt: float, sigma: float | tuple[float, float],
                    spacing: tuple[float, float] = (1.0, 1.0),
                    hmap: HospitabilityMap | np.ndarray | None = None,
                    boundary: str = "reflect", strict: bool = False,
                    hmap_mode: str = "multiply") -> np.ndarray:
    """Advance many densities of one shape at once, spread over the cores.

    Each thread advances whole densities (a density and its scratch copy stay in cache), which
    is faster than stepping one 3-D array. Same arguments as :func:`propagate`, except:

    Args:
        P: ``(B, ny, nx)`` densities.
        hmap: one ``(ny, nx)`` map shared by all, or ``(B, ny, nx)``, one per density.

    Returns:
        A new ``(B, ny, nx)`` array.
    """
    arr = _check_density(P, "P", ndim=3)
    steps = _check_steps(steps)
    absorbing = _check_boundary(boundary)
    barrier = _check_mode(hmap_mode) and hmap is not None
    step = plan_step(dt, sigma, spacing, strict=strict)
    nb, ny, nx = arr.shape
    use_h = hmap is not None
    shared = True
    if not use_h:
        h = np.ones((1, 1, 1))
    elif isinstance(hmap, HospitabilityMap) or np.ndim(hmap) == 2:
        h = as_array(hmap, (ny, nx))[None]
    else:
        h3 = np.asarray(hmap, dtype=np.float64)
        if h3.shape != arr.shape:
            raise HmapsearchError(f"hmap has shape {h3.shape}, expected {(ny, nx)} or {arr.shape}")
        h = np.stack([as_array(h3[b], (ny, nx)) for b in range(nb)])
        shared = False
    if barrier:
        h = np.ascontiguousarray(h / h.max(axis=(1, 2), keepdims=True))
    check_work(steps * step.nsub * arr.size,
               f"propagate_batch(steps={steps}) of dt={dt!r} with sigma={sigma!r}: {steps} "
               f"step(s) of {step.nsub} sub-step(s) on {nb} densities of {nx} x {ny} cells",
               "take fewer steps, a smaller dt or sigma, or fewer densities")
    if steps == 0 or nb == 0:
        return arr.copy()
    status, out = _batch_chunks(arr, np.ascontiguousarray(h), steps * step.nsub, step,
                                absorbing, use_h, shared, barrier)
    bad = np.flatnonzero(status >= 0)
    if bad.size:
        b = int(bad[0])
        raise ZeroMassError(
            f"density {b} has no mass on hospitable cells at step {int(status[b]) + 1}: "
            "Σ(p ⊙ H) = 0, so it cannot be normalised (eq. 7)"
        )
    return out


def _batch_chunks(arr: np.ndarray, h: np.ndarray, total: int, step: StepPlan, absorbing: bool,
                  use_h: bool, shared: bool, barrier: bool) -> tuple[np.ndarray, np.ndarray]:
    """``total`` sub-steps of every density of ``arr`` in pieces (Ctrl-C and SIGTERM get
    through between them), the normalisations carried over: ``(status, densities)``."""
    nb = arr.shape[0]
    a, b = np.array(arr, dtype=np.float64, order="C"), np.empty_like(arr)
    scales, status = np.ones(nb), np.full(nb, -1, dtype=np.int64)
    size = arr[0].size
    for s0 in range(0, total, _chunk(size)):
        s1 = min(s0 + _chunk(size), total)
        kernels.propagate_batch_substeps(a, b, h, s0, s1, step.nsub, step.cx, step.cy, scales,
                                         status, absorbing, use_h, shared, barrier)
        if barrier or (s1 - s0) % 2:
            a, b = b, a
    if use_h and not barrier:
        for i in np.flatnonzero(scales != 1.0):
            a[i] *= scales[i]
    return status, a
