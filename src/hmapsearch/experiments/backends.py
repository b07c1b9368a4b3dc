"""Where the trials of a Monte Carlo run execute: this process, a local process pool, or a
Dask cluster; each backend takes ``submit(fn, *args) -> future`` and ``close(cancel)``.

Pool workers leave signals to the process that started them (it stops them on Ctrl-C,
SIGTERM or SIGHUP) and end by themselves when it is gone. A Dask scheduler is asked who it is,
under one deadline, before Dask's own client connects (which would wait without limit for a
listener that never answers).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

from hmapsearch.common.guards import cores
from hmapsearch.errors import HmapsearchError

#: Seconds to wait for a Dask scheduler to answer (``HMAPSEARCH_DASK_TIMEOUT``).
DASK_TIMEOUT = 5.0
DASK_TIMEOUT_ENV = "HMAPSEARCH_DASK_TIMEOUT"
#: The longest wait it allows: a day (1e308 was taken, and a refused port then waited on).
MAX_DASK_TIMEOUT = 86_400


def _watch_parent() -> None:
    """End this worker when the process that started it is gone (``kill -9`` of ``mc``), so a
    worker never outlives ``mc`` nor holds a pipeline (``mc ... | cat``) open."""
    import threading

    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.25)
        os._exit(1)

    threading.Thread(target=watch, name="hmapsearch-parent-watch", daemon=True).start()


def _worker_init() -> None:
    """A pool worker: one Numba thread; signals are the parent's business (it stops the
    workers itself), and the worker ends when the parent does."""
    import signal

    import numba

    numba.set_num_threads(1)
    for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_IGN)
    _watch_parent()


def _dask_worker_init() -> None:
    import numba

    numba.set_num_threads(1)


class LocalBackend:
    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)

    def submit(self, fn: Callable, *args) -> Future:
        return self.pool.submit(fn, *args)

    def close(self, cancel: bool = False) -> None:
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=not cancel, cancel_futures=cancel)
        if cancel:  # the workers ignore signals: stop them, do not wait for their chunks
            for proc in procs:
                with contextlib.suppress(Exception):
                    proc.kill()
            for proc in procs:
                with contextlib.suppress(Exception):
                    proc.join(5)


class InlineBackend:
    """Runs tasks in this process: for one worker, and for tests."""

    workers = 1

    def submit(self, fn: Callable, *args) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            fut.set_exception(exc)
        return fut

    def close(self, cancel: bool = False) -> None:
        pass


def dask_timeout() -> float:
    """Seconds to wait for a Dask scheduler (``HMAPSEARCH_DASK_TIMEOUT``, default 5)."""
    from hmapsearch.common.guards import env_setting

    return env_setting(DASK_TIMEOUT_ENV, DASK_TIMEOUT, float,
                       lambda v: 0 < v <= MAX_DASK_TIMEOUT,
                       f"a number of seconds in (0, {MAX_DASK_TIMEOUT}]")


def check_dask_address(address: str) -> None:
    """A one-line error for an address Dask cannot parse, before any connection."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    try:
        scheme, loc = parse_address(address, strict=True)
        get_backend(scheme)
        if scheme in ("tcp", "tls", "ws", "wss"):
            parse_host_port(loc)
        if scheme == "inproc":
            raise ValueError("inproc:// reaches only a scheduler in this same process")
    except (ValueError, TypeError) as exc:
        raise HmapsearchError(f"--dask {address!r}: not a scheduler address ({exc}); give "
                              "tcp://HOST:PORT or 'local'") from None


def probe_scheduler(address: str, timeout: float) -> dict:
    """Ask the scheduler at ``address`` who it is: connecting, the handshake and the answer
    each within ``timeout`` seconds (an unreachable address fails after ``timeout``, a silent
    listener after ``timeout + 1``).

    Dask's own client waits without limit for a listener that accepts the connection but never
    answers; this asks first, under deadlines, and does not unpickle the answer.

    Raises:
        HmapsearchError: unreachable, no answer in time, or not a Dask scheduler.
    """
    import asyncio

    from distributed.comm import connect

    async def ask() -> object:
        # Dask's connect gives up after `timeout` on a refused or unroutable address; the
        # outer deadline, a little later, ends a handshake that never comes
        comm = await asyncio.wait_for(connect(address, timeout=timeout, deserialize=False),
                                      timeout + 1)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
            return await asyncio.wait_for(comm.read(), timeout)
        finally:
            comm.abort()

    try:
        info = asyncio.run(ask())
    except TimeoutError:
        raise HmapsearchError(f"--dask {address!r}: no answer from a scheduler within "
                              f"{timeout:g} s (set {DASK_TIMEOUT_ENV} to wait longer)") from None
    except OSError as exc:
        raise HmapsearchError(f"--dask: cannot reach a scheduler at {address!r}: {exc}"
                              ) from None
    except Exception as exc:  # garbage from a server of another protocol
        raise HmapsearchError(f"--dask {address!r}: the server there does not speak Dask's "
                              f"protocol ({type(exc).__name__}: {exc})") from None
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        raise HmapsearchError(f"--dask {address!r}: the server there is not a Dask scheduler")
    return info


class DaskBackend:
    def __init__(self, address: str, workers: int | None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise HmapsearchError("--dask needs the distributed package: "
                                  "pip install 'hmapsearch[dask]'") from None
        self.cluster = None
        timeout = dask_timeout()
        try:
            if address == "local":
                with _no_sigint():  # Ctrl-C reaches this process only, never the workers
                    self.cluster = LocalCluster(n_workers=cores(workers),
                                                threads_per_worker=1, processes=True,
                                                host="127.0.0.1", dashboard_address=None,
                                                silence_logs=50)
                self.client = Client(self.cluster, timeout="20s")
            else:
                check_dask_address(address)
                probe_scheduler(address, timeout)
                self.client = Client(address, timeout=f"{timeout}s")
                try:
                    self.client.wait_for_workers(1, timeout=timeout)
                except (TimeoutError, OSError):
                    self.client.close()
                    raise HmapsearchError(f"--dask {address!r}: the scheduler has no workers "
                                          f"(waited {timeout:g} s)") from None
        except (OSError, TimeoutError) as exc:
            if self.cluster is not None:
                self.cluster.close()
            raise HmapsearchError(f"--dask: cannot reach a scheduler at {address!r}: {exc}"
                                  ) from None
        self.client.run(_dask_worker_init)
        self.workers = max(len(self.client.scheduler_info().get("workers", {})), 1)

    def submit(self, fn: Callable, *args):
        return self.client.submit(fn, *args, pure=False)

    def close(self, cancel: bool = False) -> None:
        with _quiet_logs():
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


@contextlib.contextmanager
def _no_sigint() -> Iterator[None]:
    """Ignore SIGINT while worker processes start, so they inherit the ignoring."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """Dask's shutdown chatter (closed comms, cancelled tasks) stays out of the user's way."""
    import logging

    log = logging.getLogger("distributed")
    old = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(old)


def wait_any(pending: set, dask: bool):
    if dask:
        from distributed import wait as dwait

        futures = list(pending)
        client = futures[0].client
        alone_since = None
        while True:
            try:
                done, not_done = dwait(futures, timeout=1.0, return_when="FIRST_COMPLETED")
                return set(done), set(not_done)
            except TimeoutError:
                pass
            # a scheduler whose workers all left would keep the trials queued for ever
            if client.nthreads():
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since > dask_timeout():
                raise HmapsearchError(
                    f"--dask: the scheduler has had no workers for {dask_timeout():g} s with "
                    f"trials unfinished (set {DASK_TIMEOUT_ENV} to wait longer); with --store "
                    "the same command resumes")
    return wait(pending, return_when=FIRST_COMPLETED)
