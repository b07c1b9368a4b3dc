"""How a command stops: Ctrl-C, SIGTERM and SIGHUP end it with one line and the signal's exit
code (130, 143, 129), also when Python dropped the signal's exception (raised inside a
callback, which loses it)."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: handled like Ctrl-C, with the signal's exit code."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: Seconds a command may go on after a stop signal whose exception was lost (raised while
#: Python ran a callback, say a weak reference's or a compiler's, which drops exceptions)
#: before it is ended outright with the signal's exit code.
STOP_GRACE_S = 10.0


def stop_exception(signum: int) -> KeyboardInterrupt:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


@contextlib.contextmanager
def stop_signals(pending: list[int]) -> Iterator[None]:
    """Ctrl-C raises ``KeyboardInterrupt``, SIGTERM and SIGHUP :class:`Terminated`, once:
    the first stop is noted in ``pending`` and the others are ignored (the cleanup must not be
    interrupted again). Python drops an exception raised inside a callback, so a stop can be
    lost: the command then ends with the signal's exit code when it returns
    (:func:`hmapsearch.cli.main.main` reads ``pending``), and after :data:`STOP_GRACE_S`
    seconds at the latest."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = [signal.SIGINT, signal.SIGTERM] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP")
                                              else [])
    timers: list[threading.Timer] = []
    lost: list[bool] = []  # the stop's exception was dropped by a finaliser: raise it again

    def stop(signum, frame):
        if pending and not lost:
            return
        if not pending:
            pending.append(signum)
            timer = threading.Timer(STOP_GRACE_S, stop_now, (signum,))
            timer.daemon = True
            timer.start()
            timers.append(timer)
        lost.clear()
        raise stop_exception(pending[0])

    old_hook = sys.unraisablehook

    def unraisable(u) -> None:
        """A stop raised inside a finaliser (``__del__``, say Numba's compiler freeing an
        LLVM object): Python drops it and prints its traceback. Print nothing, and deliver
        the stop again, from another thread: the main thread takes it once the finaliser
        has returned (raised here, it would be dropped again)."""
        if isinstance(u.exc_value, KeyboardInterrupt) and pending:
            lost.append(True)
            again = threading.Timer(0.01, signal.raise_signal, (pending[0],))
            again.daemon = True
            again.start()
            return
        old_hook(u)

    old = {s: signal.signal(s, stop) for s in sigs}
    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        sys.unraisablehook = old_hook
        for t in timers:
            t.cancel()
        for s, h in old.items():
            signal.signal(s, h)


def stop_now(signum: int) -> None:
    """The end of a command that did not stop within :data:`STOP_GRACE_S` of a signal."""
    code = interrupted(stop_exception(signum))
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
    os._exit(code)


#: What the stop line adds about picking up again: set for the command that runs (a store's
#: commands resume; see :func:`resume_hint`).
HINT: list[str] = [""]


def resume_hint(command: str | None, args) -> None:
    """Name, in the stop line, how the command resumes: ``mc --store`` and ``reproduce``
    (whose stores keep finished trials) do; other commands write all or nothing."""
    resumes = (command == "mc" and getattr(args, "store", None)) or (
        command == "reproduce" and getattr(args, "store_dir", None))
    HINT[0] = "; the same command resumes from its store" if resumes else ""


def interrupted(exc: KeyboardInterrupt) -> int:
    how = (f"stopped by {signal.Signals(exc.signum).name}"
           if isinstance(exc, Terminated) else "interrupted")
    with contextlib.suppress(OSError, ValueError):
        print(f"hmapsearch: {how}; results already written stay on disk{HINT[0]}",
              file=sys.stderr)
    return 128 + exc.signum if isinstance(exc, Terminated) else 130
