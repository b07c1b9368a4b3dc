"""Results made from committed code: per-trial records on disk, and a check that they still hold.

``hmapsearch reproduce ... --out DIR`` writes ``DIR/records.csv`` (one row per trial of every
variant) beside the summaries (``reproduce.json``, with the package version and each scenario's
digest) and the Markdown tables. ``hmapsearch results check DIR`` re-runs a random sample of
the stored trials (seeded, so a check is repeatable) and reports every record that differs: the
behaviour of the code has drifted from the committed results.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError

RECORDS = "records.csv"
SUMMARY = "reproduce.json"
FIELDS = ("scenario", "seed", "variant", "planner", "converging", "trial", "found", "T",
          "steps")
COMPARED = ("found", "T", "steps")


def record_rows(scenario_name: str, result) -> list[dict[str, object]]:
    """The per-trial records of an :class:`hmapsearch.experiment.ExperimentResult`."""
    rows = []
    seed = result.scenario.run.seed
    for v in result.variants:
        for r in result.records[v.variant]:
            rows.append({"scenario": scenario_name, "seed": seed, "variant": v.variant,
                         "planner": v.planner, "converging": v.converging,
                         "trial": int(r["trial"]), "found": int(bool(r["found"])),
                         "T": None if r["T"] is None else int(r["T"]), "steps": int(r["steps"])})
    return rows


def write_records(rows: Iterable[dict[str, object]], path: Path) -> Path:
    """Write records as CSV (``T`` empty when not found), atomically."""
    from hmapsearch.outputs import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(FIELDS), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def read_records(path: Path) -> list[dict[str, object]]:
    """Read a records CSV back (integers as integers, ``T`` ``None`` when empty).

    Raises:
        HmapsearchError: a missing file, a missing column or a value that is not an integer.
    """
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = set(FIELDS) - set(reader.fieldnames or ())
            if missing:
                raise HmapsearchError(f"{str(path)!r}: no column(s) {', '.join(sorted(missing))}")
            rows = list(reader)
    except OSError as exc:
        raise HmapsearchError(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    out = []
    for line, r in enumerate(rows, start=2):
        try:
            out.append({"scenario": r["scenario"], "seed": int(r["seed"]),
                        "variant": r["variant"], "planner": r["planner"],
                        "converging": int(r["converging"]), "trial": int(r["trial"]),
                        "found": int(r["found"]), "T": int(r["T"]) if r["T"] != "" else None,
                        "steps": int(r["steps"])})
        except (TypeError, ValueError):
            raise HmapsearchError(f"{str(path)!r} line {line}: not a trial record: "
                                  f"{dict(r)!r}") from None
    return out


@dataclass
class CheckReport:
    """What :func:`check_results` found.

    Attributes:
        checked: Records re-run.
        total: Records stored.
        differences: One line per record that differs, and per scenario that has changed.
        version: The package version that wrote the results.
    """

    checked: int = 0
    total: int = 0
    differences: list[str] = field(default_factory=list)
    version: str = ""

    @property
    def ok(self) -> bool:
        return not self.differences


def _fmt(r: dict[str, object]) -> str:
    return " ".join(f"{k}={'-' if r[k] is None else r[k]}" for k in COMPARED)


def check_results(folder: str | Path, *, sample: int = 50, seed: int = 0) -> CheckReport:
    """Re-run a random sample of the trials stored in a results folder; report differences.

    Args:
        folder: A folder written by ``hmapsearch reproduce --out``.
        sample: Records to re-run (all when there are fewer), drawn across every variant.
        seed: Seed of the draw.

    Raises:
        HmapsearchError: a folder without records or summaries, or an unknown scenario.
    """
    from hmapsearch.experiment import run_chunk, store_digest
    from hmapsearch.studies import study_scenario

    if isinstance(sample, bool) or not isinstance(sample, int) or sample < 1:
        raise HmapsearchError(f"--sample must be an integer >= 1, got {sample!r}")
    folder = Path(folder)
    rows = read_records(folder / RECORDS)
    try:
        meta = json.loads((folder / SUMMARY).read_text(encoding="utf-8"))
    except OSError as exc:
        raise HmapsearchError(f"{str(folder / SUMMARY)!r}: cannot read: {exc.strerror}"
                              ) from None
    except json.JSONDecodeError as exc:
        raise HmapsearchError(f"{str(folder / SUMMARY)!r}: not JSON: {exc}") from None
    report = CheckReport(total=len(rows), version=str(meta.get("version", "")))
    tables = meta.get("tables", {})
    scenarios = {}
    for name in sorted({str(r["scenario"]) for r in rows}):
        try:
            sc = study_scenario(name)
        except HmapsearchError as exc:
            raise HmapsearchError(f"{str(folder / RECORDS)!r}: {exc}") from None
        scenarios[name] = sc
        stored = tables.get(name, {}).get("digest")
        if stored != store_digest(sc):
            report.differences.append(f"{name}: the scenario has changed since the results were "
                                      f"written (digest {stored}, now {store_digest(sc)})")
    rng = np.random.default_rng(seed)
    picked = sorted(rng.choice(len(rows), size=min(sample, len(rows)), replace=False))
    groups: dict[tuple[str, str, int], list[dict[str, object]]] = {}
    for i in picked:
        r = rows[i]
        groups.setdefault((str(r["scenario"]), str(r["variant"]), int(r["seed"])), []).append(r)
    for (name, variant, root), stored in groups.items():
        sc = scenarios[name]
        if variant not in sc.variant_names():
            report.differences.append(f"{name}: no variant {variant!r} any more")
            continue
        if root != sc.run.seed:
            sc = sc.override({"run.seed": root})
        now = run_chunk(sc, variant, [int(r["trial"]) for r in stored])  # as mc runs them
        for r, res in zip(stored, now, strict=True):
            fresh = {"found": int(bool(res["found"])), "T": res["T"], "steps": res["steps"]}
            report.checked += 1
            if any(fresh[k] != r[k] for k in COMPARED):
                report.differences.append(f"{name} {variant} trial {r['trial']}: stored "
                                          f"{_fmt(r)}, now {_fmt(fresh)}")
    return report


BEGIN = "<!-- results: begin (written by make results from results/reproduce.md) -->"
END = "<!-- results: end -->"


def markers(block: str = "") -> tuple[str, str]:
    """The README markers of a results block: :data:`BEGIN` / :data:`END` for the paper's
    tables, ``<!-- results particles: begin ... -->`` for block ``particles``."""
    if not block:
        return BEGIN, END
    return (f"<!-- results {block}: begin (written by make results from "
            f"results/{block}/reproduce.md) -->", f"<!-- results {block}: end -->")


def readme_block(text: str, block: str = "") -> str | None:
    """A results block of a README (between its :func:`markers`), or ``None``."""
    span = _block_span(text, block)
    return None if span is None else text[span[0]:span[1]].strip("\n")


def _block_span(text: str, block: str) -> tuple[int, int] | None:
    """Where a block's text lies: after its begin marker, up to the first end marker after
    that; ``None`` when either is missing."""
    begin, end = markers(block)
    start = text.find(begin)
    if start < 0:
        return None
    stop = text.find(end, start + len(begin))
    return None if stop < 0 else (start + len(begin), stop)


def folder_block(folder: str | Path) -> str:
    """The README block a results folder belongs in: ``block`` of its ``reproduce.json`` (the
    paper's tables when it names none), checked against the tables it holds (a study named
    ``particles/table1`` belongs in block ``particles``).

    Raises:
        HmapsearchError: no readable ``reproduce.json``, a ``block`` that is not a word (ASCII
            letters, digits, ``_``: no look-alikes), or one its tables do not belong in.
    """
    where = Path(folder) / SUMMARY
    try:
        meta = json.loads(where.read_text(encoding="utf-8"))
    except OSError as exc:
        raise HmapsearchError(f"{str(where)!r}: cannot read: {exc.strerror}; a folder written "
                              "by reproduce --out has one") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise HmapsearchError(f"{str(where)!r}: not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise HmapsearchError(f"{str(where)!r}: expected a JSON object, got "
                              f"{type(meta).__name__}")
    block = meta.get("block", "")
    if not isinstance(block, str) or (block and not (block.isascii() and block.isidentifier())):
        raise HmapsearchError(f"{str(where)!r}: block must be the name of a README results "
                              f"block (a word, e.g. 'particles'), got {block!r}")
    tables = meta.get("tables")
    names = sorted(tables) if isinstance(tables, dict) else []
    homes = {n.split("/", 1)[0] if "/" in n else "" for n in names}
    if homes and homes != {block}:
        raise HmapsearchError(f"{str(where)!r}: block {_shown(block)} does not fit its tables "
                              f"({', '.join(names)}), which belong in block "
                              f"{' or '.join(map(_shown, sorted(homes)))}")
    return block


def check_out_block(folder: str | Path, block: str, what: str) -> None:
    """Before any trial: ``folder`` does not hold the results of another README block (what
    ``reproduce particles --out`` would write over the paper's tables, or the reverse).
    A folder without a readable ``reproduce.json`` holds nothing to keep.

    Raises:
        HmapsearchError: naming ``--out``, the folder and both blocks.
    """
    if not (Path(folder) / SUMMARY).is_file():
        return
    try:
        there = folder_block(folder)
    except HmapsearchError:
        return
    if there != block:
        raise HmapsearchError(f"--out {str(folder)!r} holds the results of block "
                              f"{_shown(there)}; {what} writes block {_shown(block)} and would "
                              "overwrite them: name another folder")


def _shown(block: str) -> str:
    return repr(block) if block else "'' (the paper's tables)"


def paste_into_readme(readme: str | Path, folder: str | Path) -> Path:
    """Put ``folder/reproduce.md`` between the README's markers of the folder's block (never
    typed by hand).

    Raises:
        HmapsearchError: no markers in the README (an end marker must follow its begin
            marker), no ``reproduce.md`` in the folder, or a bad ``block``
            (:func:`folder_block`).
    """
    from hmapsearch.outputs import write_text

    readme, md = Path(readme), Path(folder) / "reproduce.md"
    try:
        text, table = readme.read_text(encoding="utf-8"), md.read_text(encoding="utf-8")
    except OSError as exc:
        raise HmapsearchError(f"{exc.filename!r}: cannot read: {exc.strerror}") from None
    block = folder_block(folder)
    span = _block_span(text, block)
    if span is None:
        begin, end = markers(block)
        raise HmapsearchError(f"{str(readme)!r}: no results markers ({begin!r} then {end!r})")
    return write_text(readme, f"{text[:span[0]]}\n{table.strip()}\n{text[span[1]:]}")
