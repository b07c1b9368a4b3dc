"""The mixture density's cost (issue target: a mixture trial at most 3x a diffusion PPP
trial): Table II map, one converging UAV, time-indexed PPP on the default mixture
(``scenarios/particles/mixture.toml``) against PPP on the diffusion and time-indexed PPP on
the 1000-particle cloud, both target readings, the compiled engine. CPU seconds (this
process's, which other work on a shared machine does not inflate), the same trials for every
variant (trials end at a detection: the time per simulated step is the steadier figure, the
time per trial the one the target names). A last row per reading: the mixture of the default
before (two 1000-particle clouds, the planners reading them whole), for the cost of the 4000-
particle clouds. Then where a mixture step's time goes: the whole mixture's ``advance`` and
``predict`` (the planner's horizon), each component's own, and the particle kernel at both of
its paths (binomial passes below 1.5 cells², box passes above), on a state advanced 100 steps
without looks (a mixture step costs at least its components' steps)."""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from common import header
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.density.defaults import DEFAULT_COMPONENTS
from hmapsearch.density.kde import blur
from hmapsearch.density.mixture import NODE_STATES
from hmapsearch.density.model import advance, predict, start_density
from hmapsearch.sim import run_trial, trial_seed

SCENARIO = "particles/mixture"
TRIALS = 40
METHODS = ("ppp-diffusion/1", "ppp-ti-particles/1", "ppp-ti-mixture/1")
#: The default components before: 1000-particle clouds, the planners reading them whole.
CLOUDS_1000 = [dict(c, particles=1000, predict_particles=0) if dict(c)["model"] == "particles"
               else dict(c) for c in DEFAULT_COMPONENTS]


def cpu_per_trial(setup, n: int) -> tuple[float, float]:
    """Mean CPU seconds per trial and per simulated step over trials ``0 .. n - 1`` of seed
    0 (after one warm-up trial: kernels loaded or compiled)."""
    run_trial(setup, trial_seed(0, 0), engine="compiled")
    steps = 0
    c0 = time.process_time()
    for i in range(n):
        steps += run_trial(setup, trial_seed(0, i), engine="compiled").steps
    cpu = time.process_time() - c0
    return cpu / n, cpu / steps


@njit
def _advance_n(dp, ds, rng, n):
    looks = np.zeros((1, 2), dtype=np.int64)
    msm = np.zeros(ds.buf[0].shape)
    for _ in range(n):
        advance(dp, ds, looks, 0, msm, rng)


@njit
def _predict_n(dp, ds, out, rng, n):
    for _ in range(n):
        predict(dp, ds, out.shape[0], out, rng)


@njit
def _blur_n(p, h, var, n):
    q = np.empty_like(p)
    for _ in range(n):
        q[:] = p
        blur(q, h, var)


def _cpu_us(fn, *args) -> float:
    """CPU microseconds per call of a compiled loop (its last argument the number of calls,
    after a loop of one)."""
    n = args[-1]
    fn(*args[:-1], 1)
    c0 = time.process_time()
    fn(*args)
    return (time.process_time() - c0) / n * 1e6


def parts(reading: str, n: int = 200) -> None:
    """The mixture step's parts for one reading (see the module docstring)."""
    sc = load_scenario(resolve(SCENARIO))
    setup = build_setup(sc.resolve(f"{reading}/ppp-ti-mixture/1"))
    dp, model = setup.density_params(), setup.model
    horizon = setup.params_for(setup.planner_factory()).planner.npred
    rng = np.random.default_rng(0)
    ds = start_density(dp, np.ascontiguousarray(setup.p0), rng)
    _advance_n(dp, ds, rng, 100)
    out = np.zeros((horizon, *ds.buf.shape[1:]))
    rows = [("mixture", dp, ds)]
    node_p, node_s = dp, ds
    for label in model.labels():
        if isinstance(node_s, NODE_STATES):
            rows.append((label, node_p.a, node_s.a))
            node_p, node_s = node_p.b, node_s.b
        else:
            rows.append((label, node_p, node_s))
    for label, p, s in rows:
        adv = _cpu_us(_advance_n, p, s, rng, n)
        pre = _cpu_us(_predict_n, p, s, out, rng, n)
        print(f"{reading + ': ' + label:<36} {adv:>9.1f} {pre:>10.1f} {adv + pre:>8.1f}")
    grid = ds.buf[ds.cur[0]].copy()
    for var in (1.0, 3.0):
        us = _cpu_us(_blur_n, grid, dp.h, var, n)
        print(f"{reading + f': kernel, variance {var}':<36} {us:>9.1f}")


def main() -> None:
    header(f"Mixture density: CPU per trial and per simulated step ({SCENARIO}, compiled, "
           f"{TRIALS} trials, seed 0), against diffusion PPP")
    sc = load_scenario(resolve(SCENARIO))
    print(f"{'variant':<28} {'ms/trial':>9} {'us/step':>9} {'x trial':>8} {'x step':>7}")
    for reading in ("road", "heading"):
        base = None
        for method in (*METHODS, "clouds-1000"):
            name = f"{reading}/{method}"
            if method == "clouds-1000":
                resolved = sc.resolve(f"{reading}/ppp-ti-mixture/1").override(
                    {"density.components": CLOUDS_1000})
                name = f"{reading}/mixture, 1000 whole"
            else:
                resolved = sc.resolve(name)
            per_trial, per_step = cpu_per_trial(build_setup(resolved), TRIALS)
            base = base or (per_trial, per_step)
            print(f"{name:<28} {per_trial * 1e3:>9.1f} {per_step * 1e6:>9.1f} "
                  f"{per_trial / base[0]:>8.2f} {per_step / base[1]:>7.2f}")
    print("x: against the reading's diffusion PPP (target for the mixture trial: <= 3 x)")
    header("Where a mixture step goes: CPU us per call, 200 calls, after 100 steps without "
           "looks (predict: the planner's horizon)")
    print(f"{'part':<36} {'advance':>9} {'predict':>10} {'sum':>8}")
    for reading in ("road", "heading"):
        parts(reading)
    print("a mixture step reads each particle component through the kernel once after advance "
          "and once per predicted step")


if __name__ == "__main__":
    main()
