"""The fuzz suite's harness: a sandbox per case, the command line run in a forked copy of the
test process (``main()`` with the kernels already compiled, yet killable at the per-case limit),
and the checks every case must pass.

The sandbox is ``root/outside/...`` (sentinel files) beside ``root/a/b/case`` (the case's input
files; its output folder is ``case/out``). After the run, nothing under ``root`` but
``case/out`` may have changed: a path that escapes by ``..`` or an absolute path into ``root``
(the generators write :data:`tomlgen.ROOT`) shows up as a new or changed file.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

#: Seconds a case may run (the per-case limit; a case over it fails, showing the case).
CASE_SECONDS = float(os.environ.get("FUZZ_CASE_SECONDS", "90"))


@dataclass
class Outcome:
    code: int | None
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool = False


class Sandbox:
    """A fresh sandbox folder tree for one case (see the module docstring)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.case = root / "a" / "b" / "case"
        self.out = self.case / "out"
        self.io = root.parent / (root.name + ".io")  # the child's stdout and stderr
        for d in (self.case, root / "outside" / "deep", self.io):
            d.mkdir(parents=True, exist_ok=True)
        for f in (root / "outside" / "keep.txt", root / "a" / "keep.txt",
                  root / "outside" / "deep" / "record.json"):
            f.write_text("sentinel\n")
        self._before: dict[str, tuple[int, int]] | None = None

    def write(self, name: str, text: str | bytes) -> Path:
        """An input file of the case (``@ROOT@`` in it replaced by the sandbox's root)."""
        p = self.case / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, str):
            p.write_text(text.replace("@ROOT@", str(self.root)), encoding="utf-8")
        else:
            p.write_bytes(text)
        return p

    def snapshot(self) -> dict[str, tuple[int, int]]:
        out = {}
        for dirpath, dirnames, filenames in os.walk(self.root):
            d = Path(dirpath)
            if d == self.out or self.out in d.parents:
                dirnames[:] = []
                continue
            for name in filenames + dirnames:
                p = d / name
                if p == self.out:
                    continue
                with contextlib.suppress(OSError):
                    st = p.lstat()
                    # a folder counts by its entries (each listed), not its own times
                    key = (-1, 0) if name in dirnames else (st.st_size, st.st_mtime_ns)
                    out[str(p.relative_to(self.root))] = key
        return out

    def freeze(self) -> None:
        """Remember the tree before the run."""
        self._before = self.snapshot()

    def changed_outside(self) -> list[str]:
        """Paths under the root, outside ``case/out``, created or changed since :meth:`freeze`."""
        assert self._before is not None
        after = self.snapshot()
        return sorted(p for p, s in after.items() if self._before.get(p) != s)


def _child(argv: list[str], cwd: Path, io: Path) -> None:  # pragma: no cover - in the fork
    code = 97
    try:
        os.setpgid(0, 0)
        # the handlers a fresh Python process starts with
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)
        for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGALRM):
            signal.signal(sig, signal.SIG_DFL)
        os.chdir(cwd)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        for fd, name in ((1, "stdout"), (2, "stderr")):
            f = os.open(io / name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(f, fd)
            os.close(f)
        sys.stdin = open(0, closefd=False)
        sys.stdout = open(1, "w", encoding="utf-8", closefd=False)
        sys.stderr = open(2, "w", encoding="utf-8", errors="backslashreplace",
                          closefd=False)
        import numpy as np

        np.seterr(divide="warn", over="warn", under="ignore", invalid="warn")  # numpy's default
        import warnings

        warnings.resetwarnings()
        from hmapsearch.cli.main import main

        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if isinstance(exc.code, str):
                print(exc.code, file=sys.stderr)
        except BaseException:
            traceback.print_exc()
            code = 96
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        with contextlib.suppress(Exception):
            sys.stderr.flush()
    finally:
        os._exit(code if isinstance(code, int) else 95)


def run(argv: list[str], box: Sandbox, *, timeout: float = CASE_SECONDS) -> Outcome:
    """``hmapsearch ARGV`` (``main(ARGV)``) in a forked copy of this process, in the case
    folder; killed (with any worker it started) at ``timeout``. Past ``FUZZ_UNTIL`` (the end
    of a long run) the test is skipped instead: no new case starts."""
    until = os.environ.get("FUZZ_UNTIL")
    if until and time.time() > float(until):
        import pytest

        pytest.skip("FUZZ_UNTIL has passed")
    box.freeze()
    sys.stdout.flush()
    sys.stderr.flush()
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        _child(argv, box.case, box.io)
    timed_out, status = wait(pid, t0, timeout, status=True)
    seconds = time.monotonic() - t0
    code = os.waitstatus_to_exitcode(status)
    def read(n):
        return ((box.io / n).read_text(encoding="utf-8", errors="backslashreplace")
                if (box.io / n).exists() else "")
    return Outcome(None if timed_out else code, read("stdout"), read("stderr"), seconds,
                   timed_out)


def wait(pid: int, t0: float, timeout: float, status: bool = False):
    """Wait for child ``pid`` (polling); kill it and its process group at ``t0 + timeout``.
    Whether it timed out (and its wait status, with ``status``)."""
    timed_out, st = False, 0
    while True:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - t0 > timeout:
            timed_out = True
            with contextlib.suppress(OSError):
                os.killpg(pid, signal.SIGKILL)
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
            _, st = os.waitpid(pid, 0)
            break
        time.sleep(0.01)
    return (timed_out, st) if status else timed_out


def check(out: Outcome, box: Sandbox, argv: list[str], case: str = "") -> None:
    """Every case: exit 0 or 2 in time, no traceback, at most three lines on stderr, nothing
    written outside the output folder."""
    show = f"\nargv: {argv}\n{case}\n--- stderr ---\n{out.stderr[-3000:]}"
    assert not out.timed_out, f"over the per-case limit of {CASE_SECONDS:g} s{show}"
    assert out.code in (0, 2), f"exit {out.code}{show}"
    assert "Traceback (most recent call last)" not in out.stderr, f"a traceback{show}"
    lines = out.stderr.rstrip("\n").split("\n") if out.stderr else []
    assert len(lines) <= 3, f"{len(lines)} lines on stderr{show}"
    if out.code == 2:
        assert any(line.startswith("hmapsearch: error: ") for line in lines), \
            f"exit 2 without a one-line error{show}"
    changed = box.changed_outside()
    assert not changed, f"written outside the output folder: {changed[:10]}{show}"
