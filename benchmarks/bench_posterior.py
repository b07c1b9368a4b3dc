"""How honest the particle posterior is: the share of trials whose true cell has zero mass,
the 50 % / 90 % coverage and the log score, with the trial's own looks (time-indexed particle
PPP, one converging UAV, Table II) and without looks, for today's filter and the filter that
keeps every hypothesis (``density.regulariser = "cell"``, ``reseed_from = "looks"``, more
particles, the planner predicting from a summary).

    python benchmarks/bench_posterior.py [--trials N] [--seed S] [--steps 25,50,...]
        [--set key=value ...]   (a setting of your own in place of the two shipped ones)
    python benchmarks/bench_posterior.py --cost   (us per simulated step of each, compiled)

Scored by :func:`hmapsearch.forecast.forecast` (trial i meets the target of ``mc``'s trial i).
Not run by ``make bench`` (minutes per setting); nothing here is asserted.
"""

from __future__ import annotations

import argparse
import json
import time

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.forecast import forecast

SCENARIO = "particles/table2"
VARIANTS = {"road": "road/ppp-ti-particles/1", "heading": "heading/ppp-ti-particles/1"}
TODAY: dict[str, object] = {}
HONEST: dict[str, object] = {"density.particles": 20_000, "density.regulariser": "cell",
                             "density.reseed_from": "looks", "density.predict_particles": 1000}
TUNING_SEED = 3141  # not a seed of results/ (2004)


def measure(variant: str, sets: dict[str, object], *, seed: int, trials: int,
            steps: tuple[int, ...]) -> dict[str, object]:
    sc = load_scenario(resolve(SCENARIO)).override({"run.seed": seed}).resolve(variant)
    looks = forecast(build_setup(sc.override(sets)), seed=seed, trials=trials, steps=steps)
    alone_sets = {**sets, "density.predict_particles": 0}  # the whole cloud, not the summary
    alone = forecast(build_setup(sc.override(alone_sets)), seed=seed, trials=trials,
                     steps=steps, looks=False)
    rows = []
    for a, b in zip(alone.rows, looks.rows, strict=True):
        rows.append({"step": a.step, "alone_zero": a.alone.zero_share,
                     "alone_cov90": a.alone.coverage[0.9], "looks_n": b.looks.n,
                     "looks_zero": b.looks.zero_share, "looks_cov50": b.looks.coverage[0.5],
                     "looks_cov90": b.looks.coverage[0.9], "looks_log": b.looks.log_score,
                     "uniform_log": b.looks_uniform.log_score})
    return {"variant": variant, "sets": sets, "seconds": alone.seconds + looks.seconds,
            "rows": rows}


def show(m: dict[str, object]) -> None:
    print(f"\n{m['variant']}  {m['sets'] or 'defaults'}  ({m['seconds']:.0f} s)")
    print(" step | alone p=0  cov90 | looks n   p=0   cov50 cov90   log   (uniform)")
    for r in m["rows"]:
        print(f" {r['step']:4d} | {100 * r['alone_zero']:6.1f} %  {r['alone_cov90']:5.2f} | "
              f"{r['looks_n']:5d} {100 * r['looks_zero']:5.1f} %  {r['looks_cov50']:5.2f} "
              f"{r['looks_cov90']:5.2f} {r['looks_log']:7.2f} ({r['uniform_log']:.2f})")


def cost(settings: list[dict[str, object]], trials: int = 20) -> None:
    """Microseconds per simulated step (compiled trials), against diffusion PPP."""
    from bench_sim import PARTICLES, time_trials
    from hmapsearch.runs.runner import prepare

    print("\nus per simulated step (compiled, 20 trials), and against diffusion PPP /1")
    for reading in sorted(VARIANTS):
        base = build_setup(prepare(PARTICLES, variant=f"{reading}/ppp-diffusion/1"))
        ref = 1e6 / time_trials(base, "compiled", trials)[1]
        print(f"{reading}/ppp-diffusion/1{'':<18} {ref:8.1f} us/step")
        for sets in settings:
            sc = prepare(PARTICLES, variant=VARIANTS[reading]).override(sets)
            us = 1e6 / time_trials(build_setup(sc), "compiled", trials)[1]
            print(f"{VARIANTS[reading]:<26} {us:8.1f} us/step {us / ref:6.2f} x   "
                  f"{sets or 'defaults'}")


def _value(text: str) -> object:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=TUNING_SEED)
    ap.add_argument("--steps", default="25,50,100,200,300,400")
    ap.add_argument("--reading", choices=sorted(VARIANTS), action="append")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--cost", action="store_true", help="time per step instead of scores")
    args = ap.parse_args(argv)
    steps = tuple(int(s) for s in args.steps.split(","))
    own = dict(kv.split("=", 1) for kv in args.set)
    settings = [{k: _value(v) for k, v in own.items()}] if own else [TODAY, HONEST]
    t0 = time.perf_counter()
    if args.cost:
        cost(settings)
        return
    for reading in args.reading or sorted(VARIANTS):
        for sets in settings:
            show(measure(VARIANTS[reading], sets, seed=args.seed, trials=args.trials,
                         steps=steps))
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
