"""``hmapsearch reproduce forecast``: the forecast scores of the default mixture, today's
1000-particle cloud and the diffusion on the Table II map, both target readings, on a report
seed that no setting was chosen on, with the issue's checks ("holds" / "does not hold").

The variants are those of the shipped ``particles/mixture`` (time-indexed PPP on the mixture
and on the particles, PPP on the diffusion, one converging UAV). The defaults of the mixture
were chosen on the tuning seed :data:`TUNING_SEEDS` (see
:data:`hmapsearch.density.defaults.DEFAULT_COMPONENTS`); the study runs on :data:`REPORT_SEED`.
Writes ``forecast.json`` (every row of every variant, :func:`hmapsearch.forecast.report.as_dict`),
``reproduce.md`` (the tables and the checks: README block ``forecast``) and ``reproduce.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from hmapsearch.forecast.collect import forecast
from hmapsearch.forecast.report import as_dict, weights_text

SCENARIO = "particles/mixture"
#: The seed of the published tables (no setting was chosen on it).
REPORT_SEED = 5119
#: The seeds the mixture's defaults were chosen on (by their scores).
TUNING_SEEDS = (3141, 2718)
STEPS = (25, 50, 100, 200)
READINGS = ("road", "heading")
#: (variant method, label): the mixture first.
MODELS = (("ppp-ti-mixture/1", "mixture"), ("ppp-ti-particles/1", "particles (1000)"),
          ("ppp-diffusion/1", "diffusion"))
#: The issue's bounds: p_true = 0 share, 90 % and 50 % coverage, log score slack at 25 / 50.
ZERO_MAX, COV90, COV50, SLACK, SHARP_STEPS = 0.01, (0.80, 0.99), (0.35, 0.70), 0.05, (25, 50)


def _rows(d: dict, looks: bool) -> dict[int, tuple[dict, dict]]:
    """step -> (the model's row, the uniform's row), with or without looks."""
    out: dict[int, list] = {}
    for r in d["rows"]:
        if r["looks"] == looks:
            out.setdefault(r["step"], [None, None])[r["density"] == "uniform"] = r
    return {k: (v[0], v[1]) for k, v in out.items()}


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _cov(r: dict, q: str) -> float | None:
    return r["coverage"][q]


def _pct(r: dict) -> float | None:
    """The row's ``p_true = 0`` share in percent."""
    return None if r["zero_share"] is None else 100 * r["zero_share"]


def _within(x: float | None, lo: float, hi: float) -> bool:
    return x is not None and lo <= x <= hi


def _ge(a: float | None, b: float | None) -> bool:
    return a is not None and b is not None and a >= b


def checks(reading: str, got: dict[str, dict]) -> list[tuple[str, bool, str]]:
    """The issue's checks on the mixture with looks: ``(claim, holds, figures)``."""
    mix, cloud, diff = (_rows(got[m], True) for m, _ in MODELS)
    out = []

    def add(claim: str, per_step: dict[int, tuple[bool, str]]) -> None:
        ok = all(v[0] for v in per_step.values())
        out.append((claim, ok, "; ".join(f"{k}: {v[1]}" for k, v in per_step.items())))

    add(f"p_true = 0 share <= {ZERO_MAX:.0%}",
        {k: (_within(r["zero_share"], 0.0, ZERO_MAX), f"{_fmt(_pct(r), '.1f')} %")
         for k, (r, _) in mix.items()})
    add(f"90 % coverage in [{COV90[0]:.2f}, {COV90[1]:.2f}]",
        {k: (_within(_cov(r, "0.9"), *COV90), _fmt(_cov(r, "0.9"), ".2f"))
         for k, (r, _) in mix.items()})
    add(f"50 % coverage in [{COV50[0]:.2f}, {COV50[1]:.2f}]",
        {k: (_within(_cov(r, "0.5"), *COV50), _fmt(_cov(r, "0.5"), ".2f"))
         for k, (r, _) in mix.items()})
    add("log score >= the uniform's",
        {k: (_ge(r["log_score"], u["log_score"]),
             f"{_fmt(r['log_score'], '.2f')} vs {_fmt(u['log_score'], '.2f')}")
         for k, (r, u) in mix.items()})
    add("log score >= the diffusion's",
        {k: (_ge(r["log_score"], diff[k][0]["log_score"]),
             f"{_fmt(r['log_score'], '.2f')} vs {_fmt(diff[k][0]['log_score'], '.2f')}")
         for k, (r, _) in mix.items()})
    add(f"log score at most {SLACK} below the 1000-particle cloud's at steps "
        f"{', '.join(map(str, SHARP_STEPS))}",
        {k: (_ge(r["log_score"], None if cloud[k][0]["log_score"] is None
                 else cloud[k][0]["log_score"] - SLACK),
             f"{_fmt(r['log_score'], '.2f')} vs {_fmt(cloud[k][0]['log_score'], '.2f')}")
         for k, (r, _) in mix.items() if k in SHARP_STEPS})
    return out


def markdown(reading: str, got: dict[str, dict], trials: int, seed: int) -> str:
    """One reading's table (every model with and without looks, the uniform of the mixture's
    trials) and its checks."""
    target = {"road": "a road driver", "heading": "a random-heading walker"}[reading]
    lines = [f"#### Table II, {target} (`{reading}/...`): {trials} trials, seed {seed}", "",
             "| step | looks | density | trials | cov50 | cov90 | log score ± se | p_t = 0 | "
             "area90 |", "|---:|:---|:---|---:|---:|---:|---:|---:|---:|"]
    for looks in (True, False):
        per = {label: _rows(got[m], looks) for m, label in MODELS}
        for k in STEPS:
            rows = [(label, per[label][k][0]) for _, label in MODELS]
            rows.append(("uniform", per[MODELS[0][1]][k][1]))
            for label, r in rows:
                lines.append(
                    f"| {k} | {'yes' if looks else 'no'} | {label} | {r['trials']} | "
                    f"{_fmt(_cov(r, '0.5'), '.2f')} | {_fmt(_cov(r, '0.9'), '.2f')} | "
                    f"{_fmt(r['log_score'], '.2f')} ± {_fmt(r['log_score_se'], '.2f')} | "
                    f"{_fmt(_pct(r), '.1f')} % | "
                    f"{_fmt(r['area90'], '.1f')} |")
    lines += ["", f"Checks (the mixture with looks, `{reading}/ppp-ti-mixture/1`):", ""]
    for claim, ok, figs in checks(reading, got):
        lines.append(f"- {claim}: **{'holds' if ok else 'does not hold'}** ({figs})")
    mix = got[MODELS[0][0]]
    if mix.get("components"):
        lines += ["", "The mixture's component weights with looks (mean over the trials still "
                  "running): " + "; ".join(
                      f"step {k}: {weights_text(mix['components'], w)}"
                      for k, w in zip(mix["steps"], mix["weights"], strict=True)) + "."]
    return "\n".join(lines)


def weights_check(got: dict[str, dict[str, dict]]) -> str | None:
    """The mixture's model weights against the simulated targets (``None`` without both
    readings): the two readings' trials pooled as one population, half road drivers and half
    random-heading walkers, like the mixture's prior between its two particle components. At
    each step the share of road drivers among the trials still running, against the road
    component's share of the two particle components' weight, averaged over those trials."""
    if not set(READINGS) <= set(got):
        return None
    mixes = [got[r][MODELS[0][0]] for r in ("road", "heading")]
    comps = mixes[0].get("components") or []
    if not all(m.get("weights") for m in mixes) or comps[:2] != ["road particles",
                                                                  "random-heading particles"]:
        return None
    parts = []
    for i, k in enumerate(mixes[0]["steps"]):
        n = [_rows(m, True)[k][0]["trials"] for m in mixes]
        if not sum(n):
            continue
        w = [m["weights"][i] for m in mixes]
        road = sum(ni * wi[0] for ni, wi in zip(n, w, strict=True))
        walk = sum(ni * wi[1] for ni, wi in zip(n, w, strict=True))
        share = n[0] / sum(n)
        se = (share * (1 - share) / sum(n)) ** 0.5
        parts.append(f"step {k}: {road / (road + walk):.3f} against {share:.3f} ± {se:.3f} "
                     f"({sum(n)} trials)")
    return ("The model weights against the simulated targets (the two readings' trials pooled: "
            "half road drivers, half random-heading walkers, as the mixture's prior between "
            "its two particle components): the road particles' share of the two particle "
            "components' weight, averaged over the trials still running, against the share "
            "of road drivers among those trials (± its standard error): "
            + "; ".join(parts) + ".")


def run(*, trials: int, seed: int = REPORT_SEED, steps=STEPS, workers: int = 1
        ) -> dict[str, dict[str, dict]]:
    """``{reading: {method: as_dict(...)}}`` for every reading and model, each forecast's
    trials on ``workers`` processes."""
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.catalog import resolve
    from hmapsearch.config.scenario import load_scenario

    base = load_scenario(resolve(SCENARIO)).override({"run.seed": seed})
    out: dict[str, dict[str, dict]] = {}
    for reading in READINGS:
        out[reading] = {}
        for method, _ in MODELS:
            sc = base.resolve(f"{reading}/{method}")
            fc = forecast(build_setup(sc), seed=seed, trials=trials, steps=steps,
                          workers=workers)
            out[reading][method] = as_dict(sc, fc)
    return out


def reproduce_forecast(*, trials: int, out: Path, seed: int = REPORT_SEED, workers: int = 1
                       ) -> tuple[str, list[Path]]:
    """Run the study (``workers`` processes) and write its files into ``out``; the Markdown
    and the files."""
    from hmapsearch.common.outputs import write_text

    got = run(trials=trials, seed=seed, workers=workers)
    tuned = " and ".join(map(str, TUNING_SEEDS))
    seeds = "seeds" if len(TUNING_SEEDS) > 1 else "seed"
    md = "\n\n".join(
        [f"Forecast scores (`hmapsearch reproduce forecast --trials {trials} --seed {seed}`; "
         f"report seed {seed}, the mixture's defaults chosen on {seeds} {tuned}). Step k: the "
         "density before step k's looks against the true target's cell; \"looks = yes\": the "
         "trial's own density, over the trials still running at k; \"no\": the model "
         "advanced alone, every trial; uniform: on H > 0, the mixture's trials."]
        + [markdown(r, got[r], trials, seed) for r in READINGS]
        + [x for x in (weights_check(got),) if x]) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    meta = {"block": "forecast", "scenario": SCENARIO, "trials": trials, "seed": seed,
            "tuning_seeds": list(TUNING_SEEDS), "steps": list(STEPS),
            "tables": {f"forecast/{r}": [m for m, _ in MODELS] for r in READINGS},
            "checks": {r: [{"claim": c, "holds": ok, "figures": f} for c, ok, f in
                           checks(r, got[r])] for r in READINGS}}
    files = [write_text(out / "forecast.json", json.dumps(got, indent=1, sort_keys=True) + "\n"),
             write_text(out / "reproduce.md", md),
             write_text(out / "reproduce.json", json.dumps(meta, indent=1) + "\n")]
    return md, files
