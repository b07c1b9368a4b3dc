"""``hmapsearch reproduce``: the paper's Tables I and II beside ours."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from hmapsearch.demo import paper_scenario
from hmapsearch.experiment import ExperimentResult, run_experiment
from hmapsearch.outputs import atomic_path, write_text
from hmapsearch.scenario import load_scenario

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


def _paper_key(planner: str) -> str:
    return "ppp" if planner == "ppp" else "exhaustive"


def rows_of(table: str, result: ExperimentResult) -> list[dict[str, object]]:
    rows = []
    for v in result.variants:
        pt, pp = PAPER[table][v.converging][_paper_key(v.planner)]
        rows.append({"table": table, "converging": v.converging, "planner": v.planner,
                     "trials": v.trials, "T": v.T_mean, "P": v.P, "P_lo": v.P_ci95[0],
                     "P_hi": v.P_ci95[1], "T_median": v.T_median,
                     "paper_method": _paper_key(v.planner), "paper_T": pt, "paper_P": pp})
    rows.sort(key=lambda r: (r["converging"], r["planner"]))
    return rows


def _fmt_t(t: float | None) -> str:
    return "-" if t is None else f"{t:.1f}"


def markdown(table: str, rows: list[dict[str, object]]) -> str:
    out = [f"### {TITLES[table]}", "",
           "| converging | planner | ours T | ours P (95 % CI) | paper | paper T | paper P |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['converging']} | {r['planner']} | {_fmt_t(r['T'])} | "
                   f"{r['P']:.0%} ({r['P_lo']:.0%}-{r['P_hi']:.0%}) | {r['paper_method']} | "
                   f"{r['paper_T']:g} | {r['paper_P']:.0%} |")
    return "\n".join(out) + "\n"


def text(table: str, rows: list[dict[str, object]]) -> str:
    head = (f"{'conv':>4} {'planner':<16} {'ours T':>7} {'ours P':>7} {'P 95% CI':>12}   "
            f"{'paper':<10} {'T':>7} {'P':>5}")
    lines = [TITLES[table], head]
    for r in rows:
        lines.append(f"{r['converging']:>4} {r['planner']:<16} {_fmt_t(r['T']):>7} "
                     f"{r['P']:>7.0%} {r['P_lo']:>5.0%}-{r['P_hi']:<5.0%}  "
                     f"{r['paper_method']:<10} {r['paper_T']:>7g} {r['paper_P']:>5.0%}")
    return "\n".join(lines)


def bar_chart(rows: list[dict[str, object]], path: Path) -> Path:
    from hmapsearch.plot import _pyplot, _save

    plt = _pyplot()
    tables = sorted({r["table"] for r in rows})
    fig, axes = plt.subplots(2, len(tables), figsize=(6 * len(tables), 7), squeeze=False,
                             constrained_layout=True)
    planners = ["exhaustive-road", "lawnmower", "ppp"]
    width = 0.18
    for c, table in enumerate(tables):
        sub = [r for r in rows if r["table"] == table]
        for row_i, (key, label) in enumerate((("T", "mean T (steps)"), ("P", "P"))):
            ax = axes[row_i, c]
            for k in (1, 2, 3):
                for j, pl in enumerate(planners):
                    r = next((x for x in sub if x["converging"] == k and x["planner"] == pl), None)
                    if r is None:
                        continue
                    ax.bar(k + (j - 1.5) * width, r[key] or 0, width, color=f"C{j}",
                           label=pl if k == 1 else None)
                for j, meth in enumerate(("exhaustive", "ppp")):
                    ref = PAPER[table][k][meth][0 if key == "T" else 1]
                    ax.bar(k + (1.5 + j) * width, ref, width, color=f"C{j + 3}", hatch="//",
                           alpha=0.6, label=f"paper {meth}" if k == 1 else None)
            ax.set_xticks([1, 2, 3])
            ax.set_ylabel(label)
            if row_i == 0:
                ax.set_title(TITLES[table])
            else:
                ax.set_xlabel("converging UAVs")
            if row_i == 0 and c == 0:
                ax.legend(fontsize=7)
    return _save(fig, path)


def reproduce(which: str, *, trials: int = 50, out: Path, workers: int | None = None,
              progress: bool = True, dask: str | None = None,
              store_dir: Path | None = None) -> tuple[str, list[Path]]:
    """Run the paper's configurations; write Markdown, CSV and a bar chart; return the text.

    With ``store_dir`` every trial goes to ``store_dir/<table>.sqlite`` as it finishes, so an
    interrupted reproduction resumes.
    """
    tables = ["table1", "table2"] if which == "all" else [which]
    all_rows: list[dict[str, object]] = []
    texts, md = [], []
    for t in tables:
        sc = load_scenario(paper_scenario(t))
        store = None if store_dir is None else str(Path(store_dir) / f"{t}.sqlite")
        res = run_experiment(sc, trials=trials, workers=workers, progress=progress, dask=dask,
                             store=store)
        rows = rows_of(t, res)
        all_rows += rows
        texts.append(text(t, rows) + f"\n({res.wall_s:.1f} s wall, {trials} trials per row)")
        md.append(markdown(t, rows))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    written.append(write_text(out / "reproduce.md", "# Reproduction of the paper's tables "
                              f"({trials} trials per row)\n\n" + "\n".join(md)))
    p = out / "reproduce.csv"
    with atomic_path(p) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(all_rows[0]))
        w.writeheader()
        w.writerows(all_rows)
    written.append(p)
    written.append(write_text(out / "reproduce.json", json.dumps(all_rows, indent=1) + "\n"))
    written.append(bar_chart(all_rows, out / "reproduce.png"))
    return "\n\n".join(texts), written
