"""How a command stops when its stop signal lands inside a finaliser (``__del__``), where
Python drops the exception and prints its traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

# `demo` replaced by one whose stop signal is raised inside an object's `__del__` (as when
# Numba's compiler frees an LLVM object while the signal arrives), then runs on for 20 s;
# the grace before the command is ended outright is a minute too.
_IN_DEL = """
import signal, sys, time
import hmapsearch.cli.main as m
import hmapsearch.cli.stops as stops
stops.STOP_GRACE_S = 60
class Freed:
    def __del__(self):
        signal.raise_signal(signal.{sig})
        for _ in range(1000):  # the handler runs here, inside the finaliser
            pass
def freeing(args):
    Freed()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        time.sleep(0.01)
    print("ran on", flush=True)
    return 0
m._demo = freeing
sys.exit(m.main(["demo"]))
"""


@pytest.mark.parametrize(("sig", "code"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_stop_raised_in_a_finaliser_ends_the_command_at_once_without_a_traceback(sig, code):
    done = subprocess.run([sys.executable, "-c", _IN_DEL.format(sig=sig)],
                          capture_output=True, text=True, timeout=50)
    assert done.returncode == code, done.stderr
    assert done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
