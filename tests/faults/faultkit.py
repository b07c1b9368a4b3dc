"""Helpers of the fault-injection suite: run the command line, check its one-line errors, poll
for a state, write planners of one's own."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def cli(*args, env: dict[str, str] | None = None, timeout: float = 300,
        **kw) -> subprocess.CompletedProcess:
    """``hmapsearch ARGS`` in a new process; its exit code and text output."""
    return subprocess.run([sys.executable, "-m", "hmapsearch.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, **kw)


def assert_one_line(proc: subprocess.CompletedProcess, *needles: str) -> None:
    """Exit 2 and exactly one ``hmapsearch: error:`` line holding every needle."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.startswith("hmapsearch: error: "), proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    for n in needles:
        assert n in proc.stderr, proc.stderr


def poll(predicate, timeout: float = 120.0, every: float = 0.05):
    """Wait for ``predicate()`` to be true (polling, no fixed sleep); its value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {predicate}")
        time.sleep(every)


def stored_rows(path: Path) -> int:
    """Trials in a store (0 while it is missing or being created)."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1)
        try:
            return con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def write_planner(folder: Path, body: str, name: str = "mine", extra: str = "") -> Path:
    """A planner module ``mine.py`` registering planner ``name`` with ``plan`` = ``body``
    (indented code with ``state`` and ``v``, the first controlled vehicle), and a scenario
    that uses it; returns the scenario's path."""
    (folder / "mine.py").write_text(
        "from hmapsearch.planners import Planner\n" + extra +
        f"class Mine(Planner, name={name!r}):\n"
        "    def plan(self, state):\n"
        "        v = state.controlled[0]\n"
        + "".join(f"        {line}\n" for line in body.splitlines()))
    sc = folder / "mine.toml"
    sc.write_text(f'name = "mine"\n[planner]\nname = "{name}"\nmodule = "mine.py"\n'
                  '[run]\nmax_steps = 20\n')
    return sc


def toml_str(text: str) -> str:
    """``text`` as a TOML basic string (every character outside printable ASCII escaped)."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ch.isascii() and ch.isprintable():
            out.append(ch)
        else:
            out.append(f"\\U{ord(ch):08X}")
    return '"' + "".join(out) + '"'


def written_outside(root: Path, inside: Path, before: set[Path]) -> list[Path]:
    """Files and folders under ``root`` that are new since ``before`` (a set of paths) and not
    under ``inside`` (nor ``inside``'s own folders)."""
    keep = {inside, *inside.parents}
    return sorted(p for p in root.rglob("*") if p not in before and p not in keep
                  and not p.is_relative_to(inside))
