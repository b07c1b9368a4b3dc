"""The mixture density's cost (issue target: a mixture trial at most 3x a diffusion PPP
trial): Table II map, one converging UAV, time-indexed PPP on the default mixture
(``scenarios/particles/mixture.toml``) against PPP on the diffusion and time-indexed PPP on
the 1000-particle cloud, both target readings, the compiled engine. CPU seconds (this
process's, which other work on a shared machine does not inflate), the same trials for every
variant (trials end at a detection: the time per simulated step is the steadier figure, the
time per trial the one the target names). A last row per reading: the default mixture with the
planners reading a 250-particle summary of each cloud (the default before), for the cost of
that choice."""

from __future__ import annotations

import time

from common import header
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.density.defaults import DEFAULT_COMPONENTS
from hmapsearch.sim import run_trial, trial_seed

SCENARIO = "particles/mixture"
TRIALS = 40
METHODS = ("ppp-diffusion/1", "ppp-ti-particles/1", "ppp-ti-mixture/1")
#: The default components with the planners reading 250 particles of each cloud.
SUMMARY_250 = [dict(c, predict_particles=250) if dict(c)["model"] == "particles" else dict(c)
               for c in DEFAULT_COMPONENTS]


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


def main() -> None:
    header(f"Mixture density: CPU per trial and per simulated step ({SCENARIO}, compiled, "
           f"{TRIALS} trials, seed 0), against diffusion PPP")
    sc = load_scenario(resolve(SCENARIO))
    print(f"{'variant':<28} {'ms/trial':>9} {'us/step':>9} {'x trial':>8} {'x step':>7}")
    for reading in ("road", "heading"):
        base = None
        for method in (*METHODS, "read-250"):
            name = f"{reading}/{method}"
            if method == "read-250":
                resolved = sc.resolve(f"{reading}/ppp-ti-mixture/1").override(
                    {"density.components": SUMMARY_250})
                name = f"{reading}/mixture, read 250"
            else:
                resolved = sc.resolve(name)
            per_trial, per_step = cpu_per_trial(build_setup(resolved), TRIALS)
            base = base or (per_trial, per_step)
            print(f"{name:<28} {per_trial * 1e3:>9.1f} {per_step * 1e6:>9.1f} "
                  f"{per_trial / base[0]:>8.2f} {per_step / base[1]:>7.2f}")
    print("x: against the reading's diffusion PPP (target for the mixture trial: <= 3 x)")


if __name__ == "__main__":
    main()
