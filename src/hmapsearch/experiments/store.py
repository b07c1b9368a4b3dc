"""The results store: SQLite, one row per trial, written as soon as the trial is done.

Rows are keyed by ``(scenario digest, variant, trial index)``. A store belongs to one scenario
(its digest covers every parameter, the root seed, the variants, the contents of the files the
scenario reads and the package version): opening it for another is an error, and nothing is
written. Each batch of finished trials goes in one transaction, so a run killed at any point
leaves whole rows only, and running again skips them. One run writes a store at a time.
"""

from __future__ import annotations

import contextlib
import csv
import os
import sqlite3
from collections.abc import Iterable, Iterator
from pathlib import Path

from hmapsearch.common.outputs import atomic_path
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


def _fail(path: Path | None, exc: sqlite3.Error) -> HmapsearchError:
    """A store error as one line naming the file (a damaged page, a full disk, a lock)."""
    msg = str(exc)
    if "malformed" in msg or "not a database" in msg:
        msg += " (the file is damaged: keep a copy; sqlite3's .recover command can save its rows)"
    return HmapsearchError(f"--store {str(path) if path else ':memory:'!r}: {msg}")


def _count(v: object, empty: bool = False) -> bool:
    return (v is None and empty) or (type(v) is int and v >= 0)


def _checked(path: Path | None, row: dict[str, object]) -> dict[str, object]:
    """A stored row as it was written: counts that are integers >= 0, ``found`` 0 or 1 and
    ``T`` set exactly when found, at most ``steps``; else one line naming the row and the
    value."""
    bad = next((c for c in ("trial", "steps", "false_alarms", "static_found")
                if not _count(row[c])), None)
    if bad is None:
        bad = next((c for c in ("k_detect", "k_arrival") if not _count(row[c], True)), None)
    if bad is None and row["found"] not in (0, 1):
        bad = "found"
    if bad is None and not (_count(row["T"]) and row["T"] <= row["steps"] if row["found"]
                            else row["T"] is None):
        bad = "T"  # a trial's T counts steps it simulated
    if bad is None and not (type(row["seconds"]) in (int, float) and row["seconds"] >= 0):
        bad = "seconds"
    if bad is None:
        return row
    val = "NULL" if row[bad] is None else repr(row[bad])
    raise HmapsearchError(
        f"--store {str(path) if path else ':memory:'!r}: the row of variant {row['variant']!r}, "
        f"trial {row['trial']!r} is damaged ({bad} = {val}, found = {row['found']!r}): delete "
        "that row, and the same command runs the trial again")


def check_store(path: str | Path, digest: str, name: str) -> None:
    """Raise if the store at ``path`` exists and belongs to another scenario. Writes nothing."""
    path = Path(path)
    if not path.exists() or (path.is_file() and path.stat().st_size == 0):
        return  # nothing stored yet (an empty file is an empty SQLite database)
    if path.is_dir():
        raise HmapsearchError(f"--store {str(path)!r} is a folder, not a store file")
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            rows = dict(con.execute("SELECT key, value FROM meta").fetchall())
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise HmapsearchError(f"--store {str(path)!r}: not a results store ({exc})") from None
    if rows.get("digest") not in (None, digest):
        other = rows.get("name")
        why = ("with other parameters, input files (map, layers, planner module) or another "
               "hmapsearch version" if other == name else f"not by {name!r}")
        raise HmapsearchError(f"--store {str(path)!r} was written by scenario {other!r} {why} ("
                              "digest "
                              f"{rows.get('digest')}; this run's digest is {digest}): use "
                              "another store file")


class Store:
    """An open results store for one scenario (``path=None``: in memory).

    A store that cannot be written (a read-only file or folder) opens read-only: it can be
    summarised and exported, and :meth:`add` refuses. Writers take :meth:`lock` first, so two
    runs never write one store at once.
    """

    def __init__(self, path: str | Path | None, digest: str, name: str) -> None:
        self.path = None if path is None else Path(path)
        self.digest = digest
        self.readonly = False
        self._lock_fd: int | None = None
        if self.path is not None:
            check_store(self.path, digest, name)
            self.readonly = self.path.exists() and not (
                os.access(self.path, os.W_OK) and os.access(self.path.parent, os.W_OK))
            if not self.readonly:
                try:
                    self.path.parent.mkdir(parents=True, exist_ok=True)
                except OSError as exc:
                    raise HmapsearchError(f"--store {str(self.path)!r}: cannot create its "
                                          f"folder: {exc.strerror}") from None
        new = self.path is not None and not self.path.exists()
        try:
            if self.readonly:
                self.con = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
                return
            self.con = sqlite3.connect(":memory:" if self.path is None else str(self.path))
            self.con.executescript(_SCHEMA)
            with self.con:
                self.con.execute("INSERT OR IGNORE INTO meta VALUES ('digest', ?)", (digest,))
                self.con.execute("INSERT OR IGNORE INTO meta VALUES ('name', ?)", (name,))
        except sqlite3.Error as exc:
            with contextlib.suppress(Exception):
                self.con.close()
            if new and self.path is not None:  # a store that could not be made is not left
                with contextlib.suppress(OSError):
                    self.path.unlink()
            raise _fail(self.path, exc) from None

    def lock(self) -> bool:
        """Take the store for this process; ``False`` when another process holds it.

        The lock is an ``flock`` on the store file, released when the store is closed or the
        process ends, however it ends. It is held on its own descriptor, closed only after
        SQLite's connection (closing a descriptor of the file drops SQLite's own locks).
        """
        if self.path is None or self._lock_fd is not None:
            return True
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return True
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        self._lock_fd = fd
        return True

    def done(self, variant: str) -> set[int]:
        """The trial indices already stored for a variant."""
        try:
            cur = self.con.execute("SELECT trial FROM trials WHERE scenario = ? AND variant = ?",
                                   (self.digest, variant))
            return {int(r[0]) for r in cur}
        except sqlite3.Error as exc:
            raise _fail(self.path, exc) from None

    def add(self, rows: Iterable[dict[str, object]]) -> None:
        """Store finished trials, all in one transaction."""
        if self.readonly:
            raise HmapsearchError(f"--store {str(self.path)!r} is read-only: cannot add trials")
        values = [(self.digest, *(r[c] for c in COLUMNS)) for r in rows]
        try:
            with self.con:
                self.con.executemany(
                    f"INSERT INTO trials (scenario, {', '.join(COLUMNS)}) "
                    f"VALUES ({', '.join('?' * (len(COLUMNS) + 1))})", values)
        except sqlite3.Error as exc:
            raise _fail(self.path, exc) from None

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
        try:
            for r in self.con.execute(sql + " ORDER BY variant, trial", args):
                yield _checked(self.path, dict(zip(COLUMNS, r, strict=True)))
        except sqlite3.Error as exc:
            raise _fail(self.path, exc) from None

    def close(self) -> None:
        self.con.close()
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None


def export_csv(rows: Iterable[dict[str, object]], path: str | Path) -> Path:
    """Write trial rows as CSV."""
    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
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
    with atomic_path(path) as tmp:
        pq.write_table(table, str(tmp))
    return Path(path)
