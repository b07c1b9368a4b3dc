"""The runs behind ``hmapsearch reproduce``, by name: a paper table, the target reading and the
target speed. ``table1`` is the paper scenario as shipped; ``table1@road`` the second target
reading; ``table1@speed=0.05`` the speed sweep of the paper's conclusion 3; a shipped name with
its group (``particles/table2``) is that scenario as shipped. Records carry the
name, so ``hmapsearch results check`` rebuilds the scenario of every stored trial.
"""

from __future__ import annotations

from hmapsearch.config.scenario import Scenario, load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario

#: The target readings (SPEC §7): the paper scenarios' own first, then the second reading.
READINGS = ("random-heading", "road")
#: The speed sweep of conclusion 3: 1/20 and 1/5 of the UAV speed beside the tables' 1/10.
SWEEP_SPEEDS = (0.05, 0.2)
SWEEP_VARIANTS = ("ppp/1", "exhaustive-road/1")


def study_name(table: str, reading: str | None = None, speed: float | None = None) -> str:
    """``table1``, ``table1@road``, ``table1@speed=0.05``: a paper scenario and its changes."""
    name = table
    if reading not in (None, READINGS[0]):
        name += f"@{reading}"
    if speed is not None:
        name += f"@speed={speed:g}"
    return name


def study_scenario(name: str) -> Scenario:
    """The scenario of a study name (see :func:`study_name`).

    Raises:
        HmapsearchError: an unknown table or change.
    """
    from hmapsearch.common.names import plain_file_name
    from hmapsearch.config.catalog import shipped

    table, *changes = name.split("@")  # from a results folder's files: a shipped name only
    path = (shipped(table) if "/" in table
            else paper_scenario(table) if plain_file_name(table) else None)
    if path is None or not path.exists():
        raise HmapsearchError(f"unknown scenario {name!r}")
    sc = load_scenario(path)
    sets: dict[str, object] = {}
    for ch in changes:
        if ch in READINGS:
            sets["target.motion"] = ch
        elif ch.startswith("speed="):
            try:
                sets["target.speed"] = float(ch.partition("=")[2])
            except ValueError:
                raise HmapsearchError(f"unknown scenario {name!r}") from None
        else:
            raise HmapsearchError(f"unknown scenario {name!r}")
    return sc.override(sets) if sets else sc


def planned_studies(tables: list[str]) -> list[tuple[str, str, float | None, list[str] | None]]:
    """What ``hmapsearch reproduce`` runs, in order: ``(table, reading, swept speed or None,
    variants or None)``."""
    out = [(t, r, None, None) for r in READINGS for t in tables]
    out += [(t, r, s, list(SWEEP_VARIANTS)) for r in READINGS for t in tables
            for s in SWEEP_SPEEDS]
    return out


def run_studies(names, *, trials: int, workers: int | None = None, progress: bool = True,
                dask: str | None = None, store_dir=None) -> dict:
    """``{name: (scenario, result)}``: every variant of each study in ``names``, each in its
    own store ``<store_dir>/<name with / as ->.sqlite`` when ``store_dir`` is given."""
    from pathlib import Path

    from hmapsearch.experiments.experiment import run_experiment

    done = {}
    for name in names:
        sc = study_scenario(name)
        store = None if store_dir is None else str(Path(store_dir) /
                                                   f"{name.replace('/', '-')}.sqlite")
        done[name] = (sc, run_experiment(sc, trials=trials, workers=workers,
                                         progress=progress, dask=dask, store=store))
    return done


def write_study(done: dict, found, out, *, trials: int, block: str, markdown: str,
                kept: dict | None = None) -> list:
    """Write a block's ``reproduce.md`` (``markdown``), its summary (scenarios, digests,
    variant summaries, the claims ``found``) and its trial records into ``out``; the paths.
    ``kept``: the summary entries, by study, of studies read back rather than run (kept as
    they were)."""
    import json

    import hmapsearch
    from hmapsearch.common.outputs import write_text
    from hmapsearch.experiments.experiment import store_digest
    from hmapsearch.experiments.records import RECORDS, SUMMARY, record_rows, write_records

    out.mkdir(parents=True, exist_ok=True)
    written = [write_text(out / "reproduce.md", markdown)]
    kept = kept or {}
    summary = {"version": hmapsearch.__version__, "trials": trials, "block": block,
               "tables": {name: kept.get(name) or {
                   "scenario": sc.name, "digest": store_digest(sc), "seed": sc.run.seed,
                   "clock": sc.run.clock, "max_steps": sc.run.max_steps,
                   "summaries": [v.as_dict() for v in res.variants]}
                   for name, (sc, res) in done.items()},
               "claims": [{"number": c.number, "claim": c.claim, "table": c.reading,
                           "holds": c.holds, "figures": c.figures} for c in found]}
    written.append(write_text(out / SUMMARY, json.dumps(summary, indent=1) + "\n"))
    records = [row for name, (_, res) in done.items() for row in record_rows(name, res)]
    written.append(write_records(records, out / RECORDS))
    return written
