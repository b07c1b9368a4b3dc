"""One whole trial: compiled loop vs the Python loop, on the paper's Table I and II setups, and
time-indexed PPP and the beam on the Table II map (``scenarios/examples/time_indexed.toml``),
PPP on the particle density against PPP on the diffusion (``scenarios/particles``; on the
issue's 100 x 100 map with 2000 particles, time-indexed), and the
time-indexed particle PPP by the number of particles (``scenarios/particles/count.toml``)."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from common import header
from hmapsearch.config.assemble import build_setup
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare
from hmapsearch.sim import run_trial, trial_seed

TIME_INDEXED = Path(__file__).resolve().parents[1] / "scenarios" / "examples" / "time_indexed.toml"
PARTICLES = Path(__file__).resolve().parents[1] / "scenarios" / "particles" / "table2.toml"
COUNT = PARTICLES.with_name("count.toml")
COUNTS = (250, 500, 1000, 2000, 4000, 8000)


def time_trials(setup, engine: str, n: int) -> tuple[float, float]:
    """Median seconds per trial and steps simulated per second, over ``n`` trials."""
    run_trial(setup, trial_seed(0, 0), engine=engine)  # warm-up (compile or load the cache)
    times, steps = [], 0
    for i in range(n):
        t0 = time.perf_counter()
        r = run_trial(setup, trial_seed(0, i), engine=engine)
        times.append(time.perf_counter() - t0)
        steps += r.steps
    return statistics.median(times), steps / sum(times)


def main() -> None:
    header("One trial (after warm-up), median over trials of the scenario's seed")
    print(f"{'scenario':<22} {'engine':<9} {'ms/trial':>9} {'steps/s':>10}")
    for table, variant in (("table1", "ppp/1"), ("table2", "ppp/1"), ("table2", "ppp/3"),
                           ("table2", "exhaustive-road/1")):
        setup = build_setup(prepare(paper_scenario(table), variant=variant))
        for engine, n in (("compiled", 40), ("python", 5)):
            med, rate = time_trials(setup, engine, n)
            print(f"{table + ' ' + variant:<22} {engine:<9} {med * 1e3:>9.1f} {rate:>10,.0f}")
    # the planners that read the predicted density (it is computed once per step for them)
    for variant in ("ppp/1", "ppp-ti/1", "ppp-ti-density/1", "beam/1"):
        setup = build_setup(prepare(TIME_INDEXED, variant=variant))
        med, rate = time_trials(setup, "compiled", 40)
        print(f"{'ti ' + variant:<22} {'compiled':<9} {med * 1e3:>9.1f} {rate:>10,.0f}")
    # the particle density (2000 particles, the figure for the target; the default is
    # lower) against the diffusion, PPP on both (target <= 3x)
    meds = {}
    for variant in ("heading/ppp-diffusion/1", "heading/ppp-particles/1"):
        setup = build_setup(prepare(PARTICLES, variant=variant).override(
            {"density.particles": 2000}))
        meds[variant], rate = time_trials(setup, "compiled", 40)
        print(f"{'pt ' + variant:<22} {'compiled':<9} {meds[variant] * 1e3:>9.1f} "
              f"{rate:>10,.0f}")
    ratio = meds["heading/ppp-particles/1"] / meds["heading/ppp-diffusion/1"]
    print(f"particles / diffusion (table2, PPP, 1 converging): {ratio:.2f} x (target <= 3 x)")
    # the cost target: a 400-step trial with 2000 particles on a 100 x 100 map, the
    # time-indexed particle PPP against the diffusion PPP (per simulated step: trials end at
    # a detection, so a 400-step trial costs 400 x the time per step)
    header("2000 particles on a 100 x 100 map (table2 roads, 1 converging, compiled, 20 "
           "trials): us per simulated step and a 400-step trial")
    per = {}
    for variant in ("road/ppp-diffusion/1", "road/ppp-ti-particles/1",
                    "heading/ppp-diffusion/1", "heading/ppp-ti-particles/1"):
        setup = build_setup(prepare(PARTICLES, variant=variant).override(
            {"density.particles": 2000, "map.n": 100}))
        _, rate = time_trials(setup, "compiled", 20)
        per[variant] = 1e6 / rate
        print(f"{variant:<28} {per[variant]:>8.1f} us/step {per[variant] * 0.4:>8.1f} ms / 400 "
              "steps")
    for reading in ("road", "heading"):
        ratio = per[f"{reading}/ppp-ti-particles/1"] / per[f"{reading}/ppp-diffusion/1"]
        print(f"time-indexed particles / diffusion PPP ({reading}): {ratio:.2f} x "
              "(target <= 3 x)")
    # the cost of the particle count (the figures that chose density.particles' default)
    # (trials end when the target is found: the time per simulated step is the steadier figure)
    header("Time-indexed particle PPP by the number of particles N (table2, 1 converging, "
           "compiled; 20 trials): median ms per trial, us per simulated step")
    readings = ("road", "heading")
    print(f"{'N':>6}" + "".join(f"{r + ' ms/trial':>19}{r + ' us/step':>18}" for r in readings))
    for n in COUNTS:
        cells = ""
        for reading in readings:
            setup = build_setup(prepare(COUNT, variant=f"table2/{reading}/{n}"))
            med, rate = time_trials(setup, "compiled", 20)
            cells += f"{med * 1e3:>19.1f}{1e6 / rate:>18.1f}"
        print(f"{n:>6}{cells}")


if __name__ == "__main__":
    main()
