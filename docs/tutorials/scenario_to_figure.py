"""From a scenario to a figure

A scenario, one trial step by step, a small Monte Carlo comparison of two planners, and the
figures of the paper for that trial. Every number on this page is what the code printed when
the site was built.
"""

# %%
# A scenario, as a TOML file would give it: the paper's two crossing roads (Fig. 1a) on a
# small map, two converging UAVs, and two variants that differ in the planner.
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import scenario_from_dict

scenario = scenario_from_dict({
    "name": "tutorial",
    "map": {"kind": "cross", "n": 32, "width": 1},
    "vehicles": {"converging": 2},
    "density": {"hmap_mode": "barrier"},
    "run": {"max_steps": 120, "seed": 11},
    "variants": [{"name": "ppp", "planner": "ppp"},
                 {"name": "exhaustive", "planner": "exhaustive-road"}],
})
sc = scenario.resolve("ppp")
setup = build_setup(sc)
print(f"{setup.grid.nx} x {setup.grid.ny} cells, {setup.n_vehicles} vehicles, modes {setup.modes}")

# %%
# One trial, recorded: the density, the paths and the target's path.
from hmapsearch.sim import run_trial, trial_seed

r = run_trial(setup, trial_seed(sc.run.seed, 0), record=True)
print(f"found: {r.found}, T = {r.T} on the {sc.run.clock!r} clock, {r.steps} steps simulated")

# %%
# The same trial step by step: stop at step 10 (before the detection) and look at the state.
from hmapsearch.sim import Trial

t = Trial(setup, trial_seed(sc.run.seed, 0))
t.run_until(10)
print(f"step {t.k}: vehicles at {t.positions.tolist()}, density sums to {t.density.sum():.6f}")

# %%
# Monte Carlo: PPP against the exhaustive road search, the same targets trial by trial.
from hmapsearch.experiments.experiment import format_table, run_experiment

res = run_experiment(scenario, trials=20, workers=1, progress=False)
print(format_table(res))

# %%
# The figures of the paper for the recorded trial: the map (Fig. 1) and the paths (Fig. 4).
from hmapsearch.viz import plot

plot.fig1_hmaps([setup.hmap_obj], "map.png", titles=("two roads crossing",))
found_at = r.k_detect if r.found else None
plot.fig4_paths(setup.hmap_obj, r.paths, setup.modes, "paths.png",
                last_known=setup.last_known, target_path=r.target_path, found_at=found_at)
