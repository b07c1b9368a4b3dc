"""Plain NumPy reference of the FTCS step and the measurement update, kept for tests."""

from __future__ import annotations

import numpy as np

from hmapsearch.errors import ZeroMassError


def ftcs_step_numpy(p: np.ndarray, cx: float, cy: float, absorbing: bool = False) -> np.ndarray:
    """One FTCS step by array slicing; ghost cells mirror the edge (reflect) or are 0 (absorb)."""
    q = np.pad(p, 1, mode="constant" if absorbing else "edge")
    c = q[1:-1, 1:-1]
    lap_x = q[1:-1, :-2] - 2 * c + q[1:-1, 2:]
    lap_y = q[:-2, 1:-1] - 2 * c + q[2:, 1:-1]
    return c + cx * lap_x + cy * lap_y


def measure_numpy(p: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Eq. 7: ``p ⊙ H / Σ(p ⊙ H)``."""
    q = p * h
    s = q.sum()
    if not s > 0:
        raise ZeroMassError("Σ(p ⊙ H) = 0: the density cannot be normalised (eq. 7)")
    return q / s


def propagate_numpy(p: np.ndarray, *, steps: int, nsub: int, cx: float, cy: float,
                    h: np.ndarray | None = None, absorbing: bool = False) -> np.ndarray:
    """Reference of :func:`hmapsearch.density.propagate` for a given sub-step plan."""
    q = np.array(p, dtype=np.float64)
    for _ in range(steps):
        for _ in range(nsub):
            q = ftcs_step_numpy(q, cx, cy, absorbing)
        if h is not None:
            q = measure_numpy(q, h)
    return q


class PreallocatedNumpyStep:
    """The FTCS step + eq. 7 by NumPy slicing into preallocated buffers (reflecting walls).

    The fastest plain-NumPy form we know; the benchmarks measure the Numba kernel against it.
    """

    def __init__(self, shape: tuple[int, int]) -> None:
        self.pad = np.empty((shape[0] + 2, shape[1] + 2))
        self.out = np.empty(shape)
        self.tmp = np.empty(shape)

    def __call__(self, p: np.ndarray, h: np.ndarray, cx: float, cy: float) -> np.ndarray:
        q, out, tmp = self.pad, self.out, self.tmp
        q[1:-1, 1:-1] = p
        q[0, 1:-1] = p[0]
        q[-1, 1:-1] = p[-1]
        q[1:-1, 0] = p[:, 0]
        q[1:-1, -1] = p[:, -1]
        np.multiply(p, 1.0 - 2 * cx - 2 * cy, out=out)
        np.add(q[1:-1, :-2], q[1:-1, 2:], out=tmp)
        tmp *= cx
        out += tmp
        np.add(q[:-2, 1:-1], q[2:, 1:-1], out=tmp)
        tmp *= cy
        out += tmp
        out *= h
        out *= 1.0 / out.sum()
        return out


def barrier_step_numpy(p: np.ndarray, w: np.ndarray, cx: float, cy: float,
                       absorbing: bool = False) -> np.ndarray:
    """Reference of :func:`hmapsearch.density.kernels.barrier_step` by array slicing."""
    wall = 1.0 if absorbing else 0.0
    wp = np.pad(w, 1, mode="constant", constant_values=wall)
    pp = np.pad(p, 1, mode="constant", constant_values=0.0)
    out_rate = cx * (wp[1:-1, :-2] + wp[1:-1, 2:]) + cy * (wp[:-2, 1:-1] + wp[2:, 1:-1])
    inflow = cx * (pp[1:-1, :-2] + pp[1:-1, 2:]) + cy * (pp[:-2, 1:-1] + pp[2:, 1:-1])
    return p * (1.0 - out_rate) + w * inflow
