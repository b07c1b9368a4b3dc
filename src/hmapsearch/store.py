"""The results store: SQLite, one row per trial, written as soon as the trial is done.

Rows are keyed by ``(scenario digest, variant, trial index)``. A store belongs to one scenario
(its digest covers every parameter, the root seed and the variants): opening it for another is
an error, and nothing is written. Each batch of finished trials goes in one transaction, so a
run killed at any point leaves whole rows only, and running again skips them.
"""

from __future__ import annotations

import csv
import sqlite3
from collections.abc import Iterable, Iterator
from pathlib import Path

from hmapsearch.errors import HmapsearchError

COLUMNS = ("variant", "trial", "found", "T", "k_detect", "k_arrival", "steps", "false_alarms",
           "static_found", "seconds")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    scenario TEXT NOT NULL,
    variant TEXT NOT NULL,
    trial INTEGER NOT NULL,
    found INTEGER NOT NULL,
    T INTEGER,
    k_detect INTEGER,
    k_arrival INTEGER,
    steps INTEGER NOT NULL,
    false_alarms INTEGER NOT NULL,
    static_found INTEGER NOT NULL,
    seconds REAL NOT NULL,
    PRIMARY KEY (scenario, variant, trial)
);
"""


def check_store(path: str | Path, digest: str, name: str) -> None:
    """Raise if the store at ``path`` exists and belongs to another scenario. Writes nothing."""
    path = Path(path)
    if not path.exists():
        return
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            rows = dict(con.execute("SELECT key, value FROM meta").fetchall())
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise HmapsearchError(f"--store {str(path)!r}: not a results store ({exc})") from None
    if rows.get("digest") not in (None, digest):
        raise HmapsearchError(
            f"--store {str(path)!r} was written by scenario {rows.get('name')!r} "
            f"(digest {rows.get('digest')}), not by {name!r} (digest {digest}): "
            "use another store file"
        )


class Store:
    """An open results store for one scenario (``path=None``: in memory)."""

    def __init__(self, path: str | Path | None, digest: str, name: str) -> None:
        self.path = None if path is None else Path(path)
        self.digest = digest
        if self.path is not None:
            check_store(self.path, digest, name)
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.con = sqlite3.connect(":memory:" if self.path is None else str(self.path))
        self.con.executescript(_SCHEMA)
        with self.con:
            self.con.execute("INSERT OR IGNORE INTO meta VALUES ('digest', ?)", (digest,))
            self.con.execute("INSERT OR IGNORE INTO meta VALUES ('name', ?)", (name,))

    def done(self, variant: str) -> set[int]:
        """The trial indices already stored for a variant."""
        cur = self.con.execute("SELECT trial FROM trials WHERE scenario = ? AND variant = ?",
                               (self.digest, variant))
        return {int(r[0]) for r in cur}

    def add(self, rows: Iterable[dict[str, object]]) -> None:
        """Store finished trials, all in one transaction."""
        values = [(self.digest, *(r[c] for c in COLUMNS)) for r in rows]
        with self.con:
            self.con.executemany(
                f"INSERT INTO trials (scenario, {', '.join(COLUMNS)}) "
                f"VALUES ({', '.join('?' * (len(COLUMNS) + 1))})", values)

    def rows(self, variant: str | None = None, trials: int | None = None
             ) -> Iterator[dict[str, object]]:
        """Stored rows (of one variant, with index below ``trials``), in variant, trial order."""
        sql = f"SELECT {', '.join(COLUMNS)} FROM trials WHERE scenario = ?"
        args: list[object] = [self.digest]
        if variant is not None:
            sql += " AND variant = ?"
            args.append(variant)
        if trials is not None:
            sql += " AND trial < ?"
            args.append(trials)
        for r in self.con.execute(sql + " ORDER BY variant, trial", args):
            yield dict(zip(COLUMNS, r, strict=True))

    def close(self) -> None:
        self.con.close()


def export_csv(rows: Iterable[dict[str, object]], path: str | Path) -> Path:
    """Write trial rows as CSV."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return path


def export_parquet(rows: Iterable[dict[str, object]], path: str | Path) -> Path:
    """Write trial rows as Parquet (needs ``pyarrow``: ``pip install hmapsearch[parquet]``)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise HmapsearchError("Parquet export needs pyarrow: pip install 'hmapsearch[parquet]'"
                              ) from None
    data = list(rows)
    cols = {c: [r[c] for r in data] for c in COLUMNS}
    cols["found"] = [bool(v) for v in cols["found"]]
    types = {"variant": pa.string(), "trial": pa.int64(), "found": pa.bool_(),
             "T": pa.int64(), "k_detect": pa.int64(), "k_arrival": pa.int64(),
             "steps": pa.int64(), "false_alarms": pa.int64(), "static_found": pa.int64(),
             "seconds": pa.float64()}
    table = pa.table({c: pa.array(v, type=types[c]) for c, v in cols.items()})
    pq.write_table(table, str(path))
    return Path(path)
