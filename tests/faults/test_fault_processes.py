"""Class 7, processes: SIGTERM, SIGHUP and Ctrl-C stop ``mc`` with one line, the signal's exit
code and the store intact (on a process pool and on ``--dask local``); pool workers never
outlive ``mc``; a worker that dies is one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from faultkit import ROOT, poll, stored_rows

TABLE2 = ROOT / "scenarios" / "paper" / "table2.toml"


def _mc(store: Path, *extra: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hmapsearch.cli", "mc", str(TABLE2),
                             "--trials", "2000", "--workers", "2", "--store", str(store),
                             "--no-progress", "--variant", "ppp/1", *extra],
                            start_new_session=True, **kw)


def _children(pid: int) -> list[int]:
    try:
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    except FileNotFoundError:
        pytest.skip("no pgrep here")
    return [int(x) for x in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is gone for our purpose
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return True


@pytest.mark.parametrize(("how", "code"), [("SIGTERM", 143), ("SIGHUP", 129),
                                           ("SIGINT to the group", 130)])
def test_a_signal_stops_mc_cleanly_and_keeps_the_store(tmp_path, how, code):
    st = tmp_path / "s.sqlite"
    proc = _mc(st, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    poll(lambda: stored_rows(st) > 0)
    workers = _children(proc.pid)
    if how.startswith("SIGINT"):
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends: mc and its workers
    else:
        os.kill(proc.pid, getattr(signal, how))  # to mc alone, as `kill` does
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert err.count("\n") == 1 and "results already written stay on disk" in err, err
    assert "the same command resumes from its store" in err, err
    assert "Traceback" not in err
    n = stored_rows(st)
    assert 0 < n < 2000
    poll(lambda: not any(_alive(w) for w in workers), timeout=30)


def test_ctrl_c_with_dask_local_is_one_line(tmp_path):
    pytest.importorskip("distributed")
    st = tmp_path / "s.sqlite"
    proc = _mc(st, "--dask", "local", stdout=subprocess.PIPE, stderr=subprocess.PIPE,
               text=True)
    poll(lambda: stored_rows(st) > 0, timeout=180)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "interrupted" in err, err


def test_pool_workers_never_outlive_mc_in_a_pipeline(tmp_path):
    st = tmp_path / "s.sqlite"
    mc = _mc(st, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    cat = subprocess.Popen(["cat"], stdin=mc.stdout, stdout=subprocess.PIPE)
    mc.stdout.close()
    poll(lambda: stored_rows(st) > 0)
    workers = _children(mc.pid)
    assert workers
    os.kill(mc.pid, signal.SIGKILL)  # mc alone, no chance to clean up
    mc.wait()
    cat.communicate(timeout=60)  # ends: no worker holds the pipe any more
    poll(lambda: not any(_alive(w) for w in workers), timeout=30)


def test_a_worker_that_dies_is_one_line(tmp_path):
    st = tmp_path / "s.sqlite"
    proc = _mc(st, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    poll(lambda: stored_rows(st) > 0)
    os.kill(_children(proc.pid)[0], signal.SIGKILL)  # as the OOM killer would
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert err.count("\n") == 1 and "a worker process died" in err, err


# A command whose stop signal is raised inside code that drops exceptions (Python drops an
# exception raised in a weak reference's callback, and Numba's compiler drops one raised in
# its callbacks): `demo` is replaced by one that swallows the interrupt, then returns or runs
# on; `main` must still end with the signal's exit code and one line.
_SWALLOW = """
import signal, sys, time
import hmapsearch.cli.main as m
import hmapsearch.cli.stops as stops
stops.STOP_GRACE_S = {grace}
def swallowing(args):
    try:
        signal.raise_signal(signal.{sig})
    except KeyboardInterrupt:
        pass  # lost, as in a callback
    print("went on", flush=True)
    while {forever}:
        time.sleep(0.01)
    return 0
m._demo = swallowing
sys.exit(m.main(["demo"]))
"""


@pytest.mark.parametrize(("sig", "code"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_lost_stop_still_ends_the_command_with_the_signals_code(sig, code):
    done = subprocess.run([sys.executable, "-c", _SWALLOW.format(grace=60, sig=sig,
                                                                  forever=False)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == code, done.stderr
    assert done.stdout == "went on\n"
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr


def test_a_lost_stop_ends_a_command_that_runs_on_after_the_grace():
    proc = subprocess.Popen([sys.executable, "-c", _SWALLOW.format(grace=0.5, sig="SIGTERM",
                                                                    forever=True)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert out == "went on\n"
    assert err.count("\n") == 1 and "stopped by SIGTERM" in err, err
