"""``hmapsearch forecast``: the cost of scoring a variant's densities, 1000 trials x 4 steps
(Table II map, time-indexed particle PPP, PPP on the diffusion and time-indexed PPP on the
default mixture, one converging UAV): wall and CPU seconds in one process, then the wall
seconds on one worker process per core (``hmapsearch forecast``'s default; the same scores)."""

from __future__ import annotations

import time

from common import header
from hmapsearch.common.guards import cores
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.forecast import forecast

TRIALS = 1000
STEPS = (25, 50, 100, 200)
#: (scenario, variant): the particle cloud, the diffusion and the default mixture.
VARIANTS = (("particles/table2", "road/ppp-ti-particles/1"),
            ("particles/table2", "road/ppp-diffusion/1"),
            ("particles/mixture", "road/ppp-ti-mixture/1"))


def main() -> None:
    header(f"Forecast scores: {TRIALS} trials x {len(STEPS)} steps ({', '.join(map(str, STEPS))})"
           ", Table II map, one run (target: under a minute)")
    ncores = cores()
    print(f"{'variant':<26} {'wall s':>8} {'CPU s':>8} {'ms per trial':>13} "
          f"{f'wall s, {ncores} workers':>18}")
    for scenario, name in VARIANTS:
        setup = build_setup(load_scenario(resolve(scenario)).resolve(name))
        forecast(setup, seed=0, trials=2, steps=STEPS)  # warm-up: kernels loaded
        w0, c0 = time.perf_counter(), time.process_time()
        forecast(setup, seed=0, trials=TRIALS, steps=STEPS)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        w1 = time.perf_counter()
        forecast(setup, seed=0, trials=TRIALS, steps=STEPS, workers=ncores)
        par = time.perf_counter() - w1
        print(f"{name:<26} {wall:>8.1f} {cpu:>8.1f} {1e3 * cpu / TRIALS:>13.1f} {par:>18.1f}")


if __name__ == "__main__":
    main()
