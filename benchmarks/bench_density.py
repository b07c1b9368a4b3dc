"""Density step with the hospitability update: fused Numba kernel vs the NumPy reference."""

from __future__ import annotations

import numba
import numpy as np

from common import header, median_time
from hmapsearch.density import kernels, propagate_batch
from hmapsearch.density.ftcs import PARALLEL_MIN_CELLS
from hmapsearch.density.reference import PreallocatedNumpyStep, ftcs_step_numpy


@numba.njit
def _stream_serial(p, h, out):
    """The step's own access pattern with no arithmetic to speak of: read two arrays, write one."""
    for i in range(p.shape[0]):
        for j in range(p.shape[1]):
            out[i, j] = p[i, j] * h[i, j]


@numba.njit(parallel=True)
def _stream_parallel(p, h, out):
    """:func:`_stream_serial` on all threads, rows split as the row-parallel step splits them."""
    for i in numba.prange(p.shape[0]):
        for j in range(p.shape[1]):
            out[i, j] = p[i, j] * h[i, j]


def stream_floor(p: np.ndarray, h: np.ndarray, out: np.ndarray, parallel: bool,
                 number: int) -> float:
    """Seconds of one pass of the step's access pattern (read ``p`` and ``H``, write ``out``)
    on the step's own arrays and threads: the memory floor of the step at that size."""
    fn = _stream_parallel if parallel else _stream_serial
    return median_time(lambda: fn(p, h, out), number=number)


def bench_step(n: int) -> dict[str, float]:
    rng = np.random.default_rng(1)
    p = rng.random((n, n))
    p /= p.sum()
    h = (rng.random((n, n)) > 0.5).astype(float) + 0.0
    out = np.empty_like(p)
    cx = cy = 0.2
    inner = max(1, 4_000_000 // (n * n))

    def numba_step():
        kernels.ftcs_step(p, h, out, cx, cy, 1.0, False, True)

    def numba_parallel():
        kernels.ftcs_step_parallel(p, h, out, cx, cy, 1.0, False, True)

    pre = PreallocatedNumpyStep(p.shape)

    def numpy_step():
        pre(p, h, cx, cy)

    def numpy_pad():
        q = ftcs_step_numpy(p, cx, cy) * h
        q /= q.sum()

    t_serial = median_time(numba_step, number=inner)
    t_par = median_time(numba_parallel, number=inner)
    parallel = n * n >= PARALLEL_MIN_CELLS and t_par < t_serial
    t_nb = t_par if parallel else t_serial
    t_np = median_time(numpy_step, number=max(1, inner // 10))
    t_pad = median_time(numpy_pad, number=max(1, inner // 10))
    floor = stream_floor(p, h, out, parallel, inner)
    bw = n * n * 24 / floor  # read p, read H, write out: 24 B per cell in float64
    return {"n": n, "serial_ms": t_serial * 1e3, "par_ms": t_par * 1e3, "pad_ms": t_pad * 1e3,
            "numba_ms": t_nb * 1e3, "numpy_ms": t_np * 1e3,
            "gcells": n * n / t_nb / 1e9, "np_gcells": n * n / t_np / 1e9,
            "ratio": t_np / t_nb, "bw_gbs": bw / 1e9, "floor_ms": floor * 1e3,
            "of_floor": floor / t_nb}


def bench_batch(batch: int = 64, n: int = 100, steps: int = 300) -> float:
    rng = np.random.default_rng(2)
    P = rng.random((batch, n, n))
    P /= P.sum(axis=(1, 2), keepdims=True)
    h = rng.random((n, n)) + 0.1
    t = median_time(lambda: propagate_batch(P, steps=steps, dt=0.4, sigma=1.0, hmap=h),
                    repeat=5)
    return batch * steps / t


def main() -> None:
    header(f"Density step + hospitability update (float64, median of 7, "
           f"{numba.get_num_threads()} threads)")
    rows = [bench_step(n) for n in (128, 512, 1024)]
    print(f"{'n':>5} {'serial ms':>9} {'2-thr ms':>9} {'np.pad ref ms':>13}")
    for r in rows:
        print(f"{r['n']:>5} {r['serial_ms']:>9.4f} {r['par_ms']:>9.4f} {r['pad_ms']:>13.3f}")
    print("propagate() uses the row-parallel kernel from "
          f"{PARALLEL_MIN_CELLS} cells; below, the serial one. Compared with preallocated NumPy:")
    print(f"{'n':>5} {'numba ms':>9} {'Gcell/s':>8} {'numpy ms':>9} {'Gcell/s':>8} "
          f"{'speed-up':>8} {'floor GB/s':>10} {'floor ms':>9} {'of floor':>8}")
    for r in rows:
        print(f"{r['n']:>5} {r['numba_ms']:>9.4f} {r['gcells']:>8.2f} {r['numpy_ms']:>9.3f} "
              f"{r['np_gcells']:>8.2f} {r['ratio']:>7.1f}x {r['bw_gbs']:>10.1f} "
              f"{r['floor_ms']:>9.4f} {r['of_floor']:>7.0%}")
    print("floor = one pass of the step's access pattern (read p and H, write p: 24 B/cell) on "
          "the same arrays and threads as the step")
    header("Batched propagation: 64 densities of 100 x 100, 300 steps, all cores")
    rate = bench_batch()
    print(f"{rate:,.0f} trial-steps/s ({rate * 1e4 / 1e9:.2f} Gcell/s)")


if __name__ == "__main__":
    main()
