"""Results made from committed code: per-trial records on disk, and a check that they still hold.

``hmapsearch reproduce ... --out DIR`` writes ``DIR/records.csv`` (one row per trial of every
variant) beside the summaries (``reproduce.json``, with the package version and each scenario's
digest) and the Markdown tables. ``hmapsearch results check DIR`` re-runs a random sample of
the stored trials (seeded, so a check is repeatable) and reports every record that differs: the
behaviour of the code has drifted from the committed results.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.records import (
    FIELDS,
    RECORDS,
    SUMMARY,
    read_records,
    record_rows,
    write_records,
)

__all__ = ["BEGIN", "COMPARED", "END", "FIELDS", "HEADLINE", "RECORDS", "SUMMARY", "CheckReport",
           "check_out_block", "check_results", "folder_block", "headline_markdown", "markers",
           "paste_into_readme", "read_records", "readme_block", "record_rows", "write_records"]

COMPARED = ("found", "T", "steps")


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


def _some(trials: list[int]) -> str:
    shown = ", ".join(map(str, trials[:5]))
    return f"trial {shown}" + (f" and {len(trials) - 5} more" if len(trials) > 5 else "")


def _incomplete(folder: Path, meta: dict, rows: list[dict[str, object]]) -> list[str]:
    """One line per variant of a study named in ``reproduce.json`` whose records are not
    every trial ``0 .. trials-1`` once, and per variant in the records that it does not name.

    Raises:
        HmapsearchError: ``reproduce.json`` names no study or no trial count, or an unknown
            study.
    """
    from collections import Counter

    from hmapsearch.experiments.reproduce import study_variants

    where, tables, trials = str(folder / SUMMARY), meta.get("tables"), meta.get("trials")
    if not isinstance(tables, dict) or not tables:
        raise HmapsearchError(f"{where!r}: tables must name the studies run, got {tables!r}")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise HmapsearchError(f"{where!r}: trials must be an integer >= 1, got {trials!r}")
    seen: dict[tuple[str, str], Counter] = {}
    for r in rows:
        seen.setdefault((str(r["scenario"]), str(r["variant"])), Counter())[int(r["trial"])] += 1
    out = []
    for name in tables:
        try:
            variants = study_variants(name)
        except HmapsearchError as exc:
            raise HmapsearchError(f"{where!r}: {exc}") from None
        for v in variants:
            got = seen.pop((name, v), Counter())
            missing = [i for i in range(trials) if not got[i]]
            twice = sorted(i for i, n in got.items() if n > 1)
            beyond = sorted(i for i in got if not 0 <= i < trials)
            if missing:
                out.append(f"{name} {v}: {len(missing)} of the {trials} trials are missing "
                           f"from {RECORDS} ({_some(missing)})")
            if twice:
                out.append(f"{name} {v}: {len(twice)} trial(s) stored more than once in "
                           f"{RECORDS} ({_some(twice)})")
            if beyond:
                out.append(f"{name} {v}: {RECORDS} holds {_some(beyond)}, beyond the {trials} "
                           f"trials of {SUMMARY}")
    out += [f"{name} {v}: {RECORDS} holds trials of this variant, which {SUMMARY} does not name"
            for name, v in seen]
    return out


def _tables_differ(folder: Path, meta: dict, rows: list[dict[str, object]]) -> list[str]:
    """A line when ``reproduce.md`` is not the tables that the records give."""
    from hmapsearch.experiments.reproduce import markdown_from_records

    want = markdown_from_records(meta, rows)
    try:
        have = (folder / "reproduce.md").read_text(encoding="utf-8")
    except OSError as exc:
        return [f"reproduce.md: cannot read: {exc.strerror}"]
    except UnicodeDecodeError as exc:
        return [f"reproduce.md: not UTF-8 ({exc.reason} at byte {exc.start})"]
    if have == want:
        return []
    from itertools import zip_longest

    pairs = zip_longest(have.split("\n"), want.split("\n"), fillvalue="(end of file)")
    n, (line, fresh) = next((i, p) for i, p in enumerate(pairs) if p[0] != p[1])
    return [f"reproduce.md is not the tables its records give: line {n + 1} reads "
            f"{line[:120]!r}, the records give {fresh[:120]!r}"]


def check_results(folder: str | Path, *, sample: int = 50, seed: int = 0) -> CheckReport:
    """Check a results folder, then re-run a random sample of its trials; report differences.

    First the records must hold every trial of every variant that ``reproduce.json`` names,
    once, and ``reproduce.md`` must be the tables those records give; then a sample of the
    trials is re-run and compared with the records.

    Args:
        folder: A folder written by ``hmapsearch reproduce --out``.
        sample: Records to re-run (all when there are fewer), drawn across every variant.
        seed: Seed of the draw.

    Raises:
        HmapsearchError: a folder without records or summaries, or an unknown scenario.
    """
    from hmapsearch.experiments.experiment import run_chunk, store_digest
    from hmapsearch.experiments.studies import study_scenario

    if isinstance(sample, bool) or not isinstance(sample, int) or sample < 1:
        raise HmapsearchError(f"--sample must be an integer >= 1, got {sample!r}")
    folder = Path(folder)
    rows = read_records(folder / RECORDS)
    try:
        meta = json.loads((folder / SUMMARY).read_text(encoding="utf-8"))
    except OSError as exc:
        raise HmapsearchError(f"{str(folder / SUMMARY)!r}: cannot read: {exc.strerror}"
                              ) from None
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise HmapsearchError(f"{str(folder / SUMMARY)!r}: not JSON: {_why(exc)}") from None
    if not isinstance(meta, dict):
        raise HmapsearchError(f"{str(folder / SUMMARY)!r}: expected a JSON object, got "
                              f"{type(meta).__name__}")
    report = CheckReport(total=len(rows), version=str(meta.get("version", "")))
    report.differences += _incomplete(folder, meta, rows)
    if not report.differences:  # every trial once: the tables must be the records'
        report.differences += _tables_differ(folder, meta, rows)
    tables = meta["tables"]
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


#: The README's one short results block: PPP against exhaustive-road, from the paper's tables.
HEADLINE = "headline"
BEGIN = "<!-- results: begin (written by make results from results/reproduce.md) -->"
END = "<!-- results: end -->"


def markers(block: str = "") -> tuple[str, str]:
    """The README markers of a results block: :data:`BEGIN` / :data:`END` for the paper's
    tables, ``<!-- results particles: begin ... -->`` for block ``particles``."""
    if not block:
        return BEGIN, END
    if block == HEADLINE:
        return (f"<!-- results {HEADLINE}: begin (written by make results from "
                "results/reproduce.json) -->", f"<!-- results {HEADLINE}: end -->")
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



def _why(exc: Exception) -> str:
    """Why a JSON file could not be read, in a few words."""
    return ("nested too deeply to read" if isinstance(exc, RecursionError) else str(exc))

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
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise HmapsearchError(f"{str(where)!r}: not JSON ({_why(exc)})") from None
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


def _utf8(path: Path) -> str:
    """The text of ``path``; one that is not UTF-8 is refused naming the file and the byte."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise HmapsearchError(f"{str(path)!r}: not UTF-8 text ({exc.reason} at byte "
                              f"{exc.start}: {exc.object[exc.start:exc.start + 1]!r})") from None


def _headline_rows(where: str, tables: object) -> list[str]:
    def pct(x: object) -> str:
        return "—" if x is None else f"{100 * float(x):.0f} %"

    def steps(x: object) -> str:
        return "—" if x is None else f"{float(x):.1f}"

    rows = []
    for name, roads in (("table1", "I, 1 wide"), ("table2", "II, 4 wide")):
        try:
            by = {(int(s["converging"]), s["planner"]): s
                  for s in tables[name]["summaries"]}  # type: ignore[index]
        except (KeyError, TypeError, ValueError) as exc:
            raise HmapsearchError(f"{where!r}: tables.{name}.summaries: not the summaries of "
                                  f"reproduce all ({exc!r})") from None
        for c in sorted({k for k, _ in by}):
            ppp, ex = by.get((c, "ppp")), by.get((c, "exhaustive-road"))
            if ppp is None or ex is None:
                continue
            rows.append(f"| {roads} | {c} | {pct(ppp['P'])} | {steps(ppp['T'])} | "
                        f"{pct(ex['P'])} | {steps(ex['T'])} | {pct(ppp['paper_P'])}, "
                        f"{ppp['paper_T']} | {pct(ex['paper_P'])}, {ex['paper_T']} |")
    return rows


def headline_markdown(folder: str | Path) -> str:
    """The README's headline table: PPP against exhaustive-road (P, mean T) on the paper's
    Tables I and II (target ``random-heading``), beside the paper's figures, from the
    ``reproduce.json`` that ``hmapsearch reproduce all`` wrote into ``folder``.

    Raises:
        HmapsearchError: no readable ``reproduce.json``, or one without Tables I and II.
    """
    where = Path(folder) / SUMMARY
    try:
        meta = json.loads(where.read_text(encoding="utf-8"))
    except OSError as exc:
        raise HmapsearchError(f"{str(where)!r}: cannot read: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise HmapsearchError(f"{str(where)!r}: not JSON ({_why(exc)})") from None
    tables = meta.get("tables") if isinstance(meta, dict) else None
    rows = _headline_rows(str(where), tables)
    seed = tables["table1"].get("seed", "?")  # type: ignore[index]
    return "\n".join([
        f"`hmapsearch reproduce all --trials {meta.get('trials')}` (seed {seed}, target "
        "`random-heading`; T: mean steps on the `reach` clock over the trials that found it):",
        "",
        "| roads | converging | PPP P | PPP T | exhaustive-road P | exhaustive-road T | "
        "paper PPP P, T | paper exhaustive P, T |",
        "|---|---|---|---|---|---|---|---|", *rows])


def paste_into_readme(readme: str | Path, folder: str | Path, *, headline: bool = False) -> Path:
    """Put ``folder/reproduce.md`` between the README's markers of the folder's block (never
    typed by hand); with ``headline``, :func:`headline_markdown` of the folder between the
    markers of block :data:`HEADLINE`.

    Raises:
        HmapsearchError: no markers in the README (an end marker must follow its begin
            marker), no ``reproduce.md`` in the folder, or a bad ``block``
            (:func:`folder_block`).
    """
    from hmapsearch.common.outputs import write_text

    readme, md = Path(readme), Path(folder) / "reproduce.md"
    try:
        text = _utf8(readme)
        table = headline_markdown(folder) if headline else _utf8(md)
    except OSError as exc:
        raise HmapsearchError(f"{exc.filename!r}: cannot read: {exc.strerror}") from None
    block = HEADLINE if headline else folder_block(folder)
    span = _block_span(text, block)
    if span is None:
        begin, end = markers(block)
        raise HmapsearchError(f"{str(readme)!r}: no results markers ({begin!r} then {end!r})")
    return write_text(readme, f"{text[:span[0]]}\n{table.strip()}\n{text[span[1]:]}")
