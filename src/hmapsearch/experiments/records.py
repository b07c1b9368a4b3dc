"""The per-trial records of a results folder: ``records.csv``, written by ``hmapsearch
reproduce --out`` beside ``reproduce.json`` and read back by ``hmapsearch results check``."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from pathlib import Path

from hmapsearch.errors import HmapsearchError

RECORDS = "records.csv"
SUMMARY = "reproduce.json"
FIELDS = ("scenario", "seed", "variant", "planner", "converging", "trial", "found", "T",
          "steps")


def record_rows(scenario_name: str, result) -> list[dict[str, object]]:
    """The per-trial records of an :class:`hmapsearch.experiments.experiment.ExperimentResult`."""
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
    from hmapsearch.common.outputs import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(FIELDS), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def read_records(path: Path) -> list[dict[str, object]]:
    """Read a records CSV back (integers as integers, ``T`` ``None`` when empty).

    Raises:
        HmapsearchError: a missing file, one that is not UTF-8, a missing column or a value
            that is not an integer.
    """
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise HmapsearchError(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise HmapsearchError(f"{str(path)!r}: not UTF-8 text ({exc.reason} at byte "
                              f"{exc.start}: {exc.object[exc.start:exc.start + 1]!r})") from None
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        missing = set(FIELDS) - set(reader.fieldnames or ())
        if missing:
            raise HmapsearchError(f"{str(path)!r}: no column(s) {', '.join(sorted(missing))}")
        rows = list(reader)
    except csv.Error as exc:
        raise HmapsearchError(f"{str(path)!r}: not CSV: {exc}") from None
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
