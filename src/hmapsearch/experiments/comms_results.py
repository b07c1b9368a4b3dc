"""``hmapsearch reproduce comms``: PPP over a limited channel against perfect communication.

The studies are the shipped scenarios ``comms/table1`` and ``comms/table2``
(``scenarios/comms/``): the paper's tables with a belief per vehicle, every variant named
``range=R,loss=L,latency=D/converging``. Each study's table gives ``P`` and ``T`` per channel
and the paired comparison with the perfect channel (``range=inf,loss=0,latency=0``, the paper's
PPP trial for trial) on the same targets. :func:`claims` checks the paper's "the level of
coordination increases as the quality of the communication channel improves": it holds when
the perfect channel finds more targets than the worst one (range 1, loss 0.7) with the exact
McNemar ``p < 0.05`` and no better channel than a neighbour (a larger range at the same loss
and latency, a lower loss at the same range, a lower latency) finds fewer with ``p < 0.05``.
"""

from __future__ import annotations

import dataclasses
from itertools import pairwise
from pathlib import Path

from hmapsearch.experiments.particle_results import versus
from hmapsearch.experiments.stats import PairedComparison, compare
from hmapsearch.experiments.trends import Trend as Claim

#: The studies ``reproduce comms`` runs, in the tables' order: the same channels on Table I's
#: roads (one footprint wide) and on Table II's (four).
STUDIES = ("comms/table1", "comms/table2")
TITLES = {"comms/table2": "Table II: roads 4 footprints wide",
          "comms/table1": "Table I: roads 1 footprint wide"}
RANGES = ("1", "4", "16", "inf")
LOSSES = ("0", "0.3", "0.7")
LATENCIES = ("0", "5", "20")
ROWS = (2, 3)
ALPHA = 0.05
PERFECT = ("inf", "0", "0")
WORST = ("1", "0.7", "0")


def variant(channel: tuple[str, str, str], converging: int) -> str:
    r, loss, lat = channel
    return f"range={r},loss={loss},latency={lat}/{converging}"


def channels() -> list[tuple[str, str, str]]:
    """The channels of a study, in the tables' order."""
    out = [(r, loss, "0") for r in RANGES for loss in LOSSES]
    return out + [("inf", "0", d) for d in LATENCIES[1:]]


def _pair(result, a: tuple, b: tuple, conv: int) -> PairedComparison | None:
    ra, rb = result.records.get(variant(a, conv)), result.records.get(variant(b, conv))
    if not ra or not rb:
        return None
    return compare(ra, rb, variant_a=variant(a, conv), variant_b=variant(b, conv),
                   converging=conv)


def _pct(x: float) -> str:
    return f"{x:.0%}"


def markdown(name: str, result, clock: str) -> str:
    """One study's table: P and T per channel and converging count, paired with perfect."""
    by = {v.variant: v for v in result.variants}
    out = [f"### Limited communication — {TITLES[name]}", "",
           f"PPP, each vehicle on its own belief. T in steps on the `{clock}` clock over the "
           "trials that found the target. *vs perfect*: paired trial by trial against the "
           "perfect channel on the same targets, ΔP (exact McNemar p) and the mean ΔT over the "
           "trials both found (95 % CI); negative ΔT is faster.", "",
           "| converging | range (cells) | loss | latency (steps) | P (95 % CI) | T (95 % CI) "
           "| vs perfect |", "|---|---|---|---|---|---|---|"]
    for conv in ROWS:
        for ch in channels():
            v = by.get(variant(ch, conv))
            if v is None:
                continue
            t = "—" if v.T_mean is None else f"{v.T_mean:.1f}"
            if v.T_ci95 is not None:
                t += f" ({v.T_ci95[0]:.1f}-{v.T_ci95[1]:.1f})"
            vs = "(itself)" if ch == PERFECT else versus(_pair(result, ch, PERFECT, conv))
            out.append(f"| {conv} | {ch[0]} | {ch[1]} | {ch[2]} | {_pct(v.P)} "
                       f"({_pct(v.P_ci95[0])}-{_pct(v.P_ci95[1])}) | {t} | {vs} |")
    out.append("")
    return "\n".join(out)


def _neighbours() -> list[tuple[tuple, tuple]]:
    """``(better, worse)`` channel pairs one step apart."""
    out = []
    for loss in LOSSES:
        out += [((a, loss, "0"), (b, loss, "0")) for b, a in pairwise(RANGES)]
    for r in RANGES:
        out += [((r, a, "0"), (r, b, "0")) for a, b in pairwise(LOSSES)]
    out += [(("inf", "0", a), ("inf", "0", b)) for a, b in pairwise(LATENCIES)]
    return out


def _label(ch: tuple) -> str:
    return f"range {ch[0]}, loss {ch[1]}, latency {ch[2]}"


def coordination_claim(name: str, result) -> list[Claim]:
    """The paper's claim on one study, per converging count."""
    out = []
    for conv in ROWS:
        best = _pair(result, PERFECT, WORST, conv)
        if best is None:
            continue
        gain = best.dP > 0 and best.p_mcnemar < ALPHA
        reversals = []
        for better, worse in _neighbours():
            c = _pair(result, better, worse, conv)
            if c is not None and c.dP < 0 and c.p_mcnemar < ALPHA:
                reversals.append(f"{_label(better)} below {_label(worse)} by "
                                 f"{-c.dP:.0%} (p {c.p_mcnemar:.2g})")
        figs = (f"perfect vs worst ({_label(WORST)}): ΔP {best.dP:+.0%}, p "
                f"{best.p_mcnemar:.2g}; significant reversals between neighbouring channels: "
                + ("; ".join(reversals) if reversals else "none"))
        out.append(Claim(number=0, claim="coordination increases with the quality of the "
                         f"channel (P, {conv} converging UAVs)",
                         reading=TITLES[name].split(":")[0], holds=gain and not reversals,
                         figures=figs))
    return out


def claims(done: dict[str, tuple[object, object]]) -> list[Claim]:
    """The paper's claim on every study run (``{name: (scenario, result)}``), numbered."""
    out = [c for name, (_, res) in done.items() for c in coordination_claim(name, res)]
    return [dataclasses.replace(c, number=i) for i, c in enumerate(out, start=1)]


def range_figure(name: str, result, path: Path) -> Path:
    """P against range, one line per loss, a panel per converging count (Wilson 95 %)."""
    import matplotlib.pyplot as plt

    from hmapsearch.viz.plot import save_figure

    by = {v.variant: v for v in result.variants}
    fig, axes = plt.subplots(1, len(ROWS), figsize=(5 * len(ROWS), 3.8), sharey=True)
    xs = list(range(len(RANGES)))
    for ax, conv in zip(axes, ROWS, strict=True):
        for loss in LOSSES:
            vs = [by.get(variant((r, loss, "0"), conv)) for r in RANGES]
            pts = [(x, v) for x, v in zip(xs, vs, strict=True) if v is not None]
            if not pts:
                continue
            ax.errorbar([x for x, _ in pts], [v.P for _, v in pts],
                        yerr=[[v.P - v.P_ci95[0] for _, v in pts],
                              [v.P_ci95[1] - v.P for _, v in pts]],
                        marker="o", capsize=3, label=f"loss {loss}")
        ax.set_xticks(xs, [f"{r}" for r in RANGES])
        ax.set_xlabel("range (cells)")
        ax.set_title(f"{conv} converging")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("P (found within the horizon)")
    axes[0].legend()
    fig.suptitle(f"PPP over a limited channel — {TITLES[name]}")
    fig.tight_layout()
    return save_figure(fig, path)


def comms_markdown(done: dict[str, tuple[object, object]], trials: int) -> str:
    """``reproduce.md`` of the comms studies: a table per study, then the claims."""
    md = [markdown(name, res, sc.run.clock) for name, (sc, res) in done.items()]
    md += [f"![P against range, {TITLES[name]}](results/comms/{_figure_name(name)})\n"
           for name in done]
    md.append("### The paper's claim\n\n" + "\n".join(f"- {c.line()}" for c in claims(done))
              + "\n")
    return (f"## PPP over a limited channel ({trials} trials per row)\n\n"
            "Each vehicle keeps its own density and search map and knows the others' looks, "
            "cells and paths only through the messages that reached it "
            "(`hmapsearch.comms`).\n\n" + "\n".join(md))


def _figure_name(name: str) -> str:
    return f"p-vs-range-{name.split('/')[-1]}.png"


def _read_back(name: str, out: Path, trials: int) -> tuple[object, object, dict]:
    """Study ``name`` as the results folder ``out`` holds it: ``(scenario, result, its entry of
    reproduce.json)``, when its records are trials ``0 .. trials-1`` of every variant, once,
    for the scenario as it is now (the same digest); else a one-line error."""
    import json

    from hmapsearch.errors import HmapsearchError
    from hmapsearch.experiments.experiment import store_digest, summarise_records
    from hmapsearch.experiments.records import RECORDS, SUMMARY, read_records
    from hmapsearch.experiments.studies import study_scenario

    sc = study_scenario(name)
    refuse = HmapsearchError(f"reproduce comms --only: {name} is not in {str(out)!r} with "
                             f"{trials} trials per variant of the scenario as it is now; run "
                             "it too (without --only)")
    try:
        meta = json.loads((out / SUMMARY).read_text(encoding="utf-8"))
        entry = meta["tables"][name]
        fresh = meta["trials"] == trials and entry["digest"] == store_digest(sc)
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        raise refuse from None
    if not fresh:
        raise refuse
    by: dict[str, list[dict[str, object]]] = {}
    for r in sorted((r for r in read_records(out / RECORDS) if r["scenario"] == name),
                    key=lambda r: int(r["trial"])):
        by.setdefault(str(r["variant"]), []).append(r)
    variants = sc.variant_names()  # every variant of a comms study runs
    if set(by) != set(variants) or any([int(r["trial"]) for r in by[v]] != list(range(trials))
                                       for v in variants):
        raise refuse
    return sc, summarise_records(sc, by, variants), entry


def reproduce_comms(*, trials: int, out: Path, workers: int | None = None,
                    progress: bool = True, dask: str | None = None,
                    store_dir: Path | None = None,
                    only: list[str] | None = None) -> tuple[str, list[Path]]:
    """Run the comms studies (:data:`STUDIES`, every variant); write records, summaries, the
    Markdown tables with the paper's claim checked, and a figure of P against range per study.

    Args:
        only: Run only these studies; the others are read back from ``out``, which must hold
            all their trials (the same count, the same scenario), and keep their figures and
            summaries (their run times included).

    Returns:
        The text to print and the files written.
    """
    from hmapsearch.errors import HmapsearchError
    from hmapsearch.experiments.studies import run_studies, write_study

    unknown = sorted(set(only or ()) - set(STUDIES))
    if unknown:
        raise HmapsearchError(f"--only {unknown[0]!r}: the comms studies are "
                              f"{', '.join(STUDIES)}")
    names = [n for n in STUDIES if not only or n in only]
    kept = {n: _read_back(n, out, trials) for n in STUDIES if n not in names}  # before writing
    ran = run_studies(names, trials=trials, workers=workers, progress=progress, dask=dask,
                      store_dir=store_dir)
    done = {n: ran[n] if n in ran else kept[n][:2] for n in STUDIES}
    found = claims(done)
    written = write_study(done, found, out, trials=trials, block="comms",
                          markdown=comms_markdown(done, trials),
                          kept={n: entry for n, (_, _, entry) in kept.items()})
    written += [range_figure(name, res, out / _figure_name(name))
                for name, (_, res) in ran.items()]
    texts = [f"{name}: {res.wall_s:.1f} s wall, {trials} trials per variant"
             for name, (_, res) in ran.items()]
    texts += [f"{name}: read back from {out} ({trials} trials per variant)" for name in kept]
    texts.append("The paper's claim:\n" + "\n".join(c.line() for c in found))
    return "\n".join(texts), written


# ------------------------------------------------------------------ the scaling study
#: The studies ``reproduce scale`` runs: every road network, each cell (1-64 UAVs, both
#: channels) N = 200 trials (``make bench`` prints the cost per trial of every cell). The
#: committed run's trials took 3.2 h for the 512² network and 0.7 h for the three smaller
#: ones together (docs/how-to/scale.md); ``--store`` resumes an interrupted run, ``--dask``
#: spreads it.
SCALE_STUDIES = ("scale/n56", "scale/n128", "scale/n256", "scale/n512")
SCALE_COUNTS = (1, 4, 16, 64)
SCALE_CHANNELS = ("perfect", "limited")


def _pt(v) -> tuple[str, str]:
    t = "—" if v.T_mean is None else f"{v.T_mean:.1f}"
    if v.T_ci95 is not None:
        t += f" ({v.T_ci95[0]:.1f}-{v.T_ci95[1]:.1f})"
    return f"{_pct(v.P)} ({_pct(v.P_ci95[0])}-{_pct(v.P_ci95[1])})", t


def scale_markdown(done: dict[str, tuple[object, object]], trials: int) -> str:
    """``reproduce.md`` of the scaling study: P and T per map size, UAV count and channel, and
    the limited channel paired with the perfect one on the same targets."""
    out = [f"## Scalability: PPP on a belief per vehicle ({trials} trials per cell)", "",
           "Road networks of `map.kind = \"road_network\"` (Fig. 1b's roads 4 footprints wide "
           "every 56 cells), every UAV converging; *perfect*: range inf, loss 0 (the paper's "
           "shared map); *limited*: range 16 cells, loss 0.3. T in steps on the `reach` clock "
           "over the trials that found the target; *limited vs perfect*: ΔP (exact McNemar p) "
           "and the mean ΔT over the trials both found (95 % CI).", "",
           "| map | UAVs | perfect P (95 % CI) | perfect T (95 % CI) | limited P (95 % CI) | "
           "limited T (95 % CI) | limited vs perfect |", "|---|---|---|---|---|---|---|"]
    for sc, res in done.values():
        by = {v.variant: v for v in res.variants}
        for m in SCALE_COUNTS:
            pv, lv = by.get(f"perfect/{m}"), by.get(f"limited/{m}")
            if pv is None or lv is None:
                continue
            ra, rb = res.records.get(f"limited/{m}"), res.records.get(f"perfect/{m}")
            c = compare(ra, rb, variant_a=f"limited/{m}", variant_b=f"perfect/{m}",
                        converging=m) if ra and rb else None
            n = sc.map.n
            out.append(f"| {n}² | {m} | {' | '.join(_pt(pv))} | {' | '.join(_pt(lv))} | "
                       f"{versus(c)} |")
    seeds = ", ".join(str(s) for s in sorted({sc.run.seed for sc, _ in done.values()}))
    out += ["", f"Report seed {seeds}, the paper tables' own; nothing was tuned.", ""]
    return "\n".join(out)


def reproduce_scale(*, trials: int, out: Path, workers: int | None = None,
                    progress: bool = True, dask: str | None = None,
                    store_dir: Path | None = None) -> tuple[str, list[Path]]:
    """Run the scaling study (:data:`SCALE_STUDIES`, every variant); write records, summaries
    and the Markdown table.

    Returns:
        The text to print and the files written.
    """
    from hmapsearch.experiments.studies import run_studies, write_study

    done = run_studies(SCALE_STUDIES, trials=trials, workers=workers, progress=progress,
                       dask=dask, store_dir=store_dir)
    written = write_study(done, [], out, trials=trials, block="scale",
                          markdown=scale_markdown(done, trials))
    texts = [f"{name}: {res.wall_s:.1f} s wall, {trials} trials per variant"
             for name, (_, res) in done.items()]
    return "\n".join(texts) + "\n\n" + scale_markdown(done, trials), written
