"""``hmapsearch forecast``: a variant's forecast scores as a table, JSON, and a reliability plot.

The table has four rows per step: the variant's density model advanced alone and the
uniform density on ``H > 0`` over every trial, then the trial's own density (with its
looks) and the uniform density over the trials still running at that step.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hmapsearch.common.guards import cores
from hmapsearch.errors import HmapsearchError
from hmapsearch.forecast.collect import Forecast, forecast, last_step
from hmapsearch.forecast.scoring import FLOOR, RELIABILITY, SHARP, Scores

#: The file types the reliability plot is written as (by the name's suffix).
FORMATS = (".png", ".pdf")
#: The steps scored by default.
DEFAULT_STEPS = "25,50,100,200"


def parse_steps(text: str) -> tuple[int, ...]:
    """``"25,50,100"`` as positive integers, sorted, each once (at most 12: a plot column each).

    Raises:
        HmapsearchError: naming ``--steps`` and the value.
    """
    from hmapsearch.runs.cloud_figure import parse_steps as parse

    return parse(text)


def check_plot(path: str | Path | None) -> Path | None:
    """The ``--plot`` file, checked before any trial runs: a ``.png`` or ``.pdf`` file that
    can be written."""
    from hmapsearch.common.outputs import check_output_file

    if path is None:
        return None
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise HmapsearchError(f"--plot {str(path)!r}: the plot is written as PNG or PDF; name a "
                              f"file ending in {' or '.join(FORMATS)}")
    check_output_file(path, "--plot")
    return path


def from_command(scenario: str | Path, *, variant: str | None, trials: int,
                 steps: str | None = None, seed: int | None = None, workers: int | None = None
                 ) -> tuple[object, Forecast]:
    """``hmapsearch forecast``: the scenario by file or shipped name, its variant resolved,
    its trials on ``workers`` processes (``None`` or 0: one per core); returns the resolved
    scenario and the scores. ``steps`` ``None``: those of :data:`DEFAULT_STEPS` within the
    trials' steps (the last step when none is)."""
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.catalog import resolve
    from hmapsearch.config.scenario import load_scenario

    if trials < 1:
        raise HmapsearchError(f"--trials: expected an integer >= 1, got {trials}")
    parsed = parse_steps(DEFAULT_STEPS if steps is None else steps)
    sc = load_scenario(resolve(scenario))
    if seed is not None:
        sc = sc.override({"run.seed": seed})
    sc = sc.resolve(variant)
    setup = build_setup(sc)
    if steps is None:
        last = last_step(setup)
        parsed = tuple(s for s in parsed if s <= last) or (last,)
    return sc, forecast(setup, seed=sc.run.seed, trials=trials, steps=parsed,
                        workers=cores(workers))


def _num(v: float, fmt: str) -> str:
    return "-" if math.isnan(v) else format(v, fmt)


def _line(step: int, looks: str, name: str, s: Scores) -> str:
    cov = "  ".join(f"{_num(v, '5.2f'):>5}" for v in s.coverage.values())
    log = ("-" if s.n == 0 else f"{s.log_score:7.2f} ± {s.log_score_se:.2f}")
    zero = _num(100 * s.zero_share, "5.1f")
    return (f"{step:>5}  {looks:<5}  {name:<10} {s.n:>6}  {cov}  {log:>14}  {zero:>6}  "
            f"{_num(s.area, '8.1f'):>8}")


def format_table(sc, fc: Forecast) -> str:
    """The scores as a text table, a header naming the scenario, variant and seed."""
    first = fc.rows[0].alone
    levels = "  ".join(f"{f'cov{round(100 * q)}':>5}" for q in first.coverage)
    head = (f"{'step':>5}  {'looks':<5}  {'density':<10} {'trials':>6}  {levels}  "
            f"{'log score ± se':>14}  {'p_t=0%':>6}  {f'area{round(100 * SHARP)}':>8}")
    name = f"{sc.name}{f' [{sc.variant_name}]' if sc.variant_name else ''}"
    lines = [f"{name}: {fc.trials} trials, seed {fc.seed}, {fc.n_hospitable} cells with H > 0, "
             f"log score floor {FLOOR:g}", head]
    for r in fc.rows:
        lines += [_line(r.step, "no", fc.model, r.alone),
                  _line(r.step, "no", "uniform", r.alone_uniform),
                  _line(r.step, "yes", fc.model, r.looks),
                  _line(r.step, "yes", "uniform", r.looks_uniform)]
    if fc.components:
        lines.append(f"{fc.model} weights with looks (mean over the trials still running): "
                     + "; ".join(f"{r.step}: {weights_text(fc.components, w)}"
                                 for r, w in zip(fc.rows, fc.weights, strict=True)))
    lines.append(f"{fc.trials * len(fc.rows)} trial-steps scored in {fc.seconds:.1f} s")
    return "\n".join(lines)


def weights_text(labels, weights) -> str:
    """``road particles 0.37, ...`` (``-`` where no trial was still running)."""
    if weights is None:
        return "-"
    return ", ".join(f"{label} {w:.2f}" for label, w in zip(labels, weights, strict=True))


def as_dict(sc, fc: Forecast) -> dict[str, object]:
    """The scores as one JSON-ready object (each row with its reliability curve)."""
    def row(step: int, looks: bool, name: str, s: Scores) -> dict[str, object]:
        rel = [None if math.isnan(v) else float(v) for v in s.reliability()]
        return {"step": step, "looks": looks, "density": name, **s.as_dict(),
                "reliability": rel}

    rows = []
    for r in fc.rows:
        rows += [row(r.step, False, fc.model, r.alone),
                 row(r.step, False, "uniform", r.alone_uniform),
                 row(r.step, True, fc.model, r.looks),
                 row(r.step, True, "uniform", r.looks_uniform)]
    out = {"scenario": sc.name, "variant": sc.variant_name, "seed": fc.seed,
           "trials": fc.trials, "steps": list(fc.steps), "n_hospitable": fc.n_hospitable,
           "floor": FLOOR, "reliability_levels": list(RELIABILITY), "rows": rows,
           "seconds": round(fc.seconds, 3)}
    if fc.components:
        out["components"] = list(fc.components)
        out["weights"] = [None if w is None else list(w) for w in fc.weights]
    return out


def plot_reliability(sc, fc: Forecast, path: str | Path) -> Path:
    """Coverage against ``q`` (:data:`RELIABILITY`), one panel per step: the model without
    and with looks, the uniform reference, the diagonal of a calibrated forecast and its
    ±2 standard errors for the trials with looks."""
    from hmapsearch.viz.plot import pyplot, save_figure

    plt = pyplot()
    q = np.asarray(RELIABILITY)
    fig, axes = plt.subplots(1, len(fc.rows), figsize=(3.2 * len(fc.rows), 3.4), squeeze=False,
                             sharey=True)
    for ax, r in zip(axes[0], fc.rows, strict=True):
        n = max(r.looks.n, 1)
        band = 2 * np.sqrt(q * (1 - q) / n)
        ax.fill_between(q, q - band, q + band, color="0.9", label="calibrated ± 2 se (looks)")
        ax.plot([0, 1], [0, 1], color="0.5", lw=0.8, ls="--")
        ax.plot(q, r.alone.reliability(), "o-", ms=3, label=f"{fc.model}, no looks")
        ax.plot(q, r.looks.reliability(), "s-", ms=3, label=f"{fc.model}, looks")
        ax.plot(q, r.looks_uniform.reliability(), color="0.4", lw=1,
                label="uniform on H > 0, looks")
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="q (mass of the region)",
               title=f"step {r.step} ({r.looks.n} running)")
    axes[0, 0].set_ylabel("coverage (share of trials)")
    axes[0, -1].legend(loc="lower right", fontsize=7)
    name = f"{sc.name}{f' [{sc.variant_name}]' if sc.variant_name else ''}"
    fig.suptitle(f"{name}: reliability, {fc.trials} trials, seed {fc.seed}", fontsize=10,
                 y=1.03)
    return save_figure(fig, path)
