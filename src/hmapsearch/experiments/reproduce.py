"""``hmapsearch reproduce``: the paper's Tables I and II beside ours, with the records behind them.

The output folder gets the per-trial records (``records.csv``), the summaries and paired
comparisons (``reproduce.json``, with the package version and each scenario's digest; and
``reproduce.csv``), the Markdown tables (``reproduce.md``) and a chart (``reproduce.png``).
``hmapsearch results check`` re-runs a sample of the records against the code.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from hmapsearch.common.outputs import atomic_path, write_text
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import (
    ExperimentResult,
    format_comparisons,
    run_experiment,
    store_digest,
)
from hmapsearch.experiments.records import RECORDS, SUMMARY, record_rows, write_records
from hmapsearch.experiments.stats import PairedComparison
from hmapsearch.experiments.studies import (
    READINGS,
    SWEEP_SPEEDS,
    SWEEP_VARIANTS,
    planned_studies,
    run_studies,
    study_name,
    study_scenario,
    write_study,
)

#: The paper's numbers: {table: {converging: {"exhaustive": (T, P), "ppp": (T, P)}}}.
PAPER = {
    "table1": {1: {"exhaustive": (65.16, 0.52), "ppp": (48.41, 0.74)},
               2: {"exhaustive": (16.76, 0.86), "ppp": (29.83, 0.84)},
               3: {"exhaustive": (8.174, 1.00), "ppp": (20.39, 0.94)}},
    "table2": {1: {"exhaustive": (269.64, 0.34), "ppp": (184.65, 0.62)},
               2: {"exhaustive": (188.52, 0.68), "ppp": (115.12, 0.74)},
               3: {"exhaustive": (105.3, 0.76), "ppp": (79.23, 0.88)}},
}
TITLES = {"table1": "Table I: roads 1 footprint wide",
          "table2": "Table II: roads 4 footprints wide"}
#: Our planners that read a planner of the paper; the others have no paper column.
PAPER_METHOD = {"ppp": "ppp", "exhaustive-road": "exhaustive",
                "exhaustive-expanding": "exhaustive"}


def rows_of(table: str, result: ExperimentResult) -> list[dict[str, object]]:
    """One summary row per variant; the paper's figures only beside the planners it has."""
    rows = []
    for v in result.variants:
        meth = PAPER_METHOD.get(v.planner)
        pt, pp = PAPER[table][v.converging][meth] if meth else (None, None)
        t_lo, t_hi = v.T_ci95 if v.T_ci95 is not None else (None, None)
        rows.append({"table": table, "converging": v.converging, "planner": v.planner,
                     "trials": v.trials, "found": v.found, "T": v.T_mean, "T_lo": t_lo,
                     "T_hi": t_hi, "T_median": v.T_median, "P": v.P, "P_lo": v.P_ci95[0],
                     "P_hi": v.P_ci95[1], "paper_method": meth, "paper_T": pt,
                     "paper_P": pp})
    rows.sort(key=lambda r: r["converging"])  # stable: the scenario's order within a count
    return rows


def _fmt_t(t: float | None) -> str:
    return "-" if t is None else f"{t:.1f}"


def _t_ci(r: dict[str, object]) -> str:
    return "" if r["T_lo"] is None else f" ({r['T_lo']:.1f}-{r['T_hi']:.1f})"


def _paper(r: dict[str, object], md: bool = False) -> tuple[str, str]:
    if r["paper_method"] is None:
        return ("—", "—") if md else ("-", "-")
    return f"{r['paper_T']:g}", f"{r['paper_P']:.0%}"


def markdown(table: str, rows: list[dict[str, object]], comparisons: list[PairedComparison],
             clock: str, reading: str = "") -> str:
    """One table's summaries and paired comparisons as Markdown."""
    head = f"### {TITLES[table]}" + (f" — target `{reading}`" if reading else "")
    out = [head, "",
           f"T in steps on the `{clock}` clock, over the trials that found the target.", "",
           "| converging | planner | ours T (95 % CI) | ours P (95 % CI) | paper T | paper P |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        pt, pp = _paper(r, md=True)
        out.append(f"| {r['converging']} | {r['planner']} | {_fmt_t(r['T'])}{_t_ci(r)} | "
                   f"{r['P']:.0%} ({r['P_lo']:.0%}-{r['P_hi']:.0%}) | {pt} | {pp} |")
    if comparisons:
        out += ["", "Paired comparisons (trial i of every planner meets the same target; "
                "differences a − b; T over the trials both found):", "",
                "| converging | a | b | a only | b only | McNemar p | P a − b (95 % CI) | "
                "both found | T a − b (95 % CI) |", "|---|---|---|---|---|---|---|---|---|"]
        for c in comparisons:
            dt = "—" if c.dT_mean is None else f"{c.dT_mean:+.1f}"
            if c.dT_ci95 is not None:
                dt += f" ({c.dT_ci95[0]:+.1f} to {c.dT_ci95[1]:+.1f})"
            out.append(f"| {c.converging} | {c.planner_a} | {c.planner_b} | {c.b} | {c.c} | "
                       f"{c.p_mcnemar:.3g} | {c.dP:+.0%} ({c.dP_ci95[0]:+.0%} to "
                       f"{c.dP_ci95[1]:+.0%}) | {c.dT_n} | {dt} |")
    return "\n".join(out) + "\n"


def text(table: str, rows: list[dict[str, object]]) -> str:
    head = (f"{'conv':>4} {'planner':<20} {'ours T':>7} {'T 95% CI':>13} {'ours P':>7} "
            f"{'P 95% CI':>11}   {'paper':<10} {'T':>7} {'P':>5}")
    lines = [TITLES[table], head]
    for r in rows:
        tci = "-" if r["T_lo"] is None else f"{r['T_lo']:.1f}-{r['T_hi']:.1f}"
        pt, pp = _paper(r)
        lines.append(f"{r['converging']:>4} {r['planner']:<20} {_fmt_t(r['T']):>7} "
                     f"{tci:>13} {r['P']:>7.0%} {r['P_lo']:>5.0%}-{r['P_hi']:<5.0%}  "
                     f"{r['paper_method'] or '-':<10} {pt:>7} {pp:>5}")
    return "\n".join(lines)


def _summary_json(trials: int, done: dict[str, tuple[object, ExperimentResult]],
                  rows: list[dict[str, object]], trends) -> dict[str, object]:
    import hmapsearch

    tables = {}
    for name, (sc, res) in done.items():
        tables[name] = {"scenario": sc.name, "digest": store_digest(sc), "seed": sc.run.seed,
                        "clock": sc.run.clock, "max_steps": sc.run.max_steps,
                        "target_motion": sc.target.motion, "target_speed": sc.target.speed,
                        "summaries": [r for r in rows if r["study"] == name],
                        "comparisons": [c.as_dict() for c in res.comparisons]}
    return {"version": hmapsearch.__version__, "trials": trials, "tables": tables,
            "trends": [{"number": t.number, "claim": t.claim, "reading": t.reading,
                        "holds": t.holds, "figures": t.figures} for t in trends]}


def _run_studies(tables, trials, *, workers, progress, dask, store_dir):
    """Every study's experiment: ``{name: (scenario, result)}`` and the tagged summary rows."""
    done: dict[str, tuple[object, ExperimentResult]] = {}
    rows: list[dict[str, object]] = []
    for table, reading, speed, variants in planned_studies(tables):
        name = study_name(table, reading, speed)
        sc = study_scenario(name)
        store = None if store_dir is None else str(Path(store_dir) / f"{name}.sqlite")
        res = run_experiment(sc, trials=trials, variants=variants, workers=workers,
                             progress=progress, dask=dask, store=store)
        done[name] = (sc, res)
        rows += study_rows(name, sc, res)
    return done, rows


def study_rows(name: str, sc, res: ExperimentResult) -> list[dict[str, object]]:
    """A study's summary rows (:func:`rows_of`), tagged with the study, reading and speed."""
    return [{"study": name, "reading": sc.target.motion, "speed": sc.target.speed, **r}
            for r in rows_of(name.split("@")[0], res)]


def paper_markdown(done: dict[str, tuple[object, ExperimentResult]],
                   rows: list[dict[str, object]], trials: int, trends) -> str:
    """``reproduce.md`` of the paper's tables: a table per study but the speed sweep's, and
    the paper's conclusions (``trends``) when there are any."""
    md = []
    for name, (sc, res) in done.items():
        if "@speed=" not in name:
            mine = [r for r in rows if r["study"] == name]
            md.append(markdown(mine[0]["table"], mine, res.comparisons, sc.run.clock,
                               reading=sc.target.motion))
    if trends:
        md.append("### The paper's conclusions\n\n" + "\n".join(f"- {t.line()}"
                                                                 for t in trends) + "\n")
    seeds = ", ".join(str(s) for s in sorted({sc.run.seed for sc, _ in done.values()}))
    note = (f"Report seed {seeds}. No tuning seed: the settings are the paper's own, and the few "
            "it leaves open were chosen once for both tables (each scenario lists them), so "
            "these tables stay on the seed the paper's runs have always used.\n\n")
    return (f"## Reproduction of the paper's tables ({trials} trials per row)\n\n" + note
            + "\n".join(md))


#: The README blocks of the particle and mixture studies: their title, by block.
BLOCKS = {"particles": "The particle density against the paper's diffusion",
          "mixture": "The mixture density against the particles, on a held-out seed"}


def particles_markdown(done: dict[str, tuple[object, ExperimentResult]], trials: int,
                       block: str = "particles") -> str:
    """``reproduce.md`` of the particle (or mixture) studies: a table per study, then the
    claims."""
    from hmapsearch.experiments import particle_results as pr

    md = [pr.markdown(name, res, sc.run.clock, sc.run.seed) for name, (sc, res) in done.items()]
    md.append("### Claims\n\n" + "\n".join(f"- {c.line()}" for c in pr.claims(done)) + "\n")
    return f"## {BLOCKS[block]} ({trials} trials per row)\n\n" + "\n".join(md)


def markdown_from_records(meta: dict, records: list[dict[str, object]]) -> str:
    """The ``reproduce.md`` that the per-trial records of a results folder give, for its
    ``reproduce.json`` (``meta``: its studies, in order, and the trial count); the records
    must hold every trial of every variant of each study once."""
    from hmapsearch.experiments.experiment import summarise_records

    done: dict[str, tuple[object, ExperimentResult]] = {}
    for name in meta["tables"]:
        sc = study_scenario(name)
        by: dict[str, list[dict[str, object]]] = {}
        for r in sorted((r for r in records if r["scenario"] == name),
                        key=lambda r: int(r["trial"])):
            by.setdefault(str(r["variant"]), []).append(r)
        done[name] = (sc, summarise_records(sc, by, study_variants(name)))
    if meta.get("block") in BLOCKS:
        return particles_markdown(done, meta["trials"], meta["block"])
    if meta.get("block") in ("comms", "scale"):
        from hmapsearch.experiments import comms_results as cr

        md = cr.comms_markdown if meta["block"] == "comms" else cr.scale_markdown
        return md(done, meta["trials"])
    rows = [r for name, (sc, res) in done.items() for r in study_rows(name, sc, res)]
    both = {n.split("@")[0] for n in done} == {"table1", "table2"}  # reproduce all
    return paper_markdown(done, rows, meta["trials"], _trends(done, rows) if both else [])


def study_variants(name: str) -> list[str]:
    """The variants ``reproduce`` runs of study ``name``."""
    return list(SWEEP_VARIANTS) if "@speed=" in name else study_scenario(name).variant_names()


def _trends(done, rows):
    from hmapsearch.experiments.trends import evaluate

    main = [r for r in rows if "@speed=" not in r["study"]]
    comps = [{**c.as_dict(), "table": name.split("@")[0], "reading": sc.target.motion}
             for name, (sc, res) in done.items() if "@speed=" not in name
             for c in res.comparisons]
    speeds = sorted({*SWEEP_SPEEDS, *(r["speed"] for r in main)})
    sweep = [r for r in rows if r["planner"] in {v.split("/")[0] for v in SWEEP_VARIANTS}
             and r["converging"] == 1]
    return evaluate(main, comps, sweep, speeds, READINGS)


def reproduce(which: str, *, trials: int = 50, out: Path, workers: int | None = None,
              progress: bool = True, dask: str | None = None,
              store_dir: Path | None = None,
              only: list[str] | None = None) -> tuple[str, list[Path]]:
    """Run the paper's configurations for both target readings and the speed sweep; write
    records, summaries, Markdown, the trends and a chart per reading.

    With ``store_dir`` every trial goes to ``store_dir/<study>.sqlite`` as it finishes, so an
    interrupted reproduction resumes.

    Returns:
        The text to print and the files written.
    """
    from hmapsearch.viz.plot import reproduce_chart

    if which in ("comms", "scale"):
        from hmapsearch.experiments import comms_results as cr

        if which == "comms":
            return cr.reproduce_comms(trials=trials, out=out, workers=workers,
                                      progress=progress, dask=dask, store_dir=store_dir,
                                      only=only)
        if not only:
            return cr.reproduce_scale(trials=trials, out=out, workers=workers,
                                      progress=progress, dask=dask, store_dir=store_dir)
    if only:
        raise HmapsearchError(f"--only: reproduce {which} runs all its studies; --only picks "
                              "among those of reproduce comms")
    if which in BLOCKS:
        return reproduce_particles(trials=trials, out=out, workers=workers, progress=progress,
                                   dask=dask, store_dir=store_dir, block=which)
    tables = ["table1", "table2"] if which == "all" else [which]
    done, all_rows = _run_studies(tables, trials, workers=workers, progress=progress,
                                  dask=dask, store_dir=store_dir)
    trends = _trends(done, all_rows) if which == "all" else []
    texts, records = [], []
    for name, (sc, res) in done.items():
        rows = [r for r in all_rows if r["study"] == name]
        records += record_rows(name, res)
        if "@speed=" in name:
            continue
        label = f" — target reading {sc.target.motion!r}"
        texts.append(text(rows[0]["table"], rows) + label + f"\n({res.wall_s:.1f} s wall, "
                     f"{trials} trials per row, T on the {sc.run.clock} clock)\n\n"
                     + format_comparisons(res.comparisons))
    if trends:
        texts.append("The paper's conclusions:\n" + "\n".join(t.line() for t in trends))
    out.mkdir(parents=True, exist_ok=True)
    written = [write_text(out / "reproduce.md", paper_markdown(done, all_rows, trials, trends))]
    p = out / "reproduce.csv"
    with atomic_path(p) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(all_rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(all_rows)
    written.append(p)
    written.append(write_text(out / SUMMARY, json.dumps(
        _summary_json(trials, done, all_rows, trends), indent=1) + "\n"))
    written.append(write_records(records, out / RECORDS))
    for reading in READINGS:
        rows = [r for r in all_rows if r["reading"] == reading and "@speed=" not in r["study"]]
        suffix = "" if reading == READINGS[0] else f"-{reading}"
        written.append(reproduce_chart(rows, PAPER, TITLES, out / f"reproduce{suffix}.png"))
    return "\n\n".join(texts), written


def reproduce_particles(*, trials: int, out: Path, workers: int | None = None,
                        progress: bool = True, dask: str | None = None,
                        store_dir: Path | None = None,
                        block: str = "particles") -> tuple[str, list[Path]]:
    """Run the particle studies (:data:`~hmapsearch.experiments.particle_results.STUDIES`,
    every variant; block ``mixture``:
    :data:`~hmapsearch.experiments.particle_results.MIXTURE_STUDIES`); write records,
    summaries, the Markdown tables with the claims checked, and (particles) the particle
    cloud beside the diffusion for trial 0 of Table II with the road driver
    (:func:`hmapsearch.runs.cloud_figure.cloud_figure`).

    Returns:
        The text to print and the files written.
    """
    from hmapsearch.experiments import particle_results as pr
    from hmapsearch.runs.cloud_figure import cloud_figure

    done = run_studies(pr.STUDIES if block == "particles" else pr.MIXTURE_STUDIES,
                       trials=trials, workers=workers, progress=progress, dask=dask,
                       store_dir=store_dir)
    found = pr.claims(done)
    written = write_study(done, found, out, trials=trials, block=block,
                          markdown=particles_markdown(done, trials, block))
    if "particles/table2" in done:
        written.append(cloud_figure(done["particles/table2"][0],
                                    out / "cloud-table2-road-trial0.png", trial=0).path)
    texts = [f"{name}: {res.wall_s:.1f} s wall, {trials} trials per variant"
             for name, (_, res) in done.items()]
    texts.append("Claims:\n" + "\n".join(c.line() for c in found))
    return "\n".join(texts), written
