"""Class 3, no silent hangs: a time step that would need millions of FTCS sub-steps, an
overflowing one, a Dask address that never answers, answers in another protocol, has no
workers, or is malformed: each is one line, and soon."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest
from faultkit import ROOT, assert_one_line, cli

from hmapsearch.density import propagate
from hmapsearch.density.ftcs import plan_step
from hmapsearch.errors import HmapsearchError

TABLE1 = ROOT / "scenarios" / "paper" / "table1.toml"


def test_a_step_needing_too_many_substeps_is_refused_with_the_count(tmp_path, monkeypatch):
    p = tmp_path / "slow.toml"
    p.write_text("[density]\ndt = 1e6\n")
    assert_one_line(cli("mc", p, "--trials", "1", "--no-progress"),
                    "needs 2000000 FTCS sub-steps per step, more than the limit of 10000",
                    "HMAPSEARCH_MAX_SUBSTEPS")
    p.write_text("[density]\ndt = 1e300\nsigma = 1e10\n")
    assert_one_line(cli("mc", p, "--trials", "1", "--no-progress"), "overflows")
    monkeypatch.setenv("HMAPSEARCH_MAX_SUBSTEPS", "30000")
    assert plan_step(1e4, 1.0, warn=False).nsub == 20000
    with pytest.raises(HmapsearchError, match="more than the limit of 100:"):
        plan_step(60.0, 1.0, warn=False, max_substeps=100)
    with pytest.raises(HmapsearchError, match="more than the limit of 30000:"):
        propagate(np.ones((4, 4)) / 16, steps=1, dt=1e5, sigma=1.0)


class _Server:
    """A TCP listener on 127.0.0.1 that accepts and then stays silent, or says ``greeting``."""

    def __init__(self, greeting: bytes | None = None) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.greeting = greeting
        self.conns: list[socket.socket] = []
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(c)
            if self.greeting:
                c.sendall(self.greeting)

    def close(self) -> None:
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.parametrize(("greeting", "needle"), [
    (None, "no answer from a scheduler within 1 s"),
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "does not speak Dask's protocol"),
])
def test_a_dask_address_that_does_not_answer_fails_within_the_timeout(greeting, needle):
    pytest.importorskip("distributed")
    server = _Server(greeting)
    try:
        t0 = time.monotonic()
        proc = cli("mc", TABLE1, "--trials", "2", "--no-progress", "--dask",
                   f"tcp://127.0.0.1:{server.port}", env={"HMAPSEARCH_DASK_TIMEOUT": "1"},
                   timeout=60)
        took = time.monotonic() - t0
    finally:
        server.close()
    assert_one_line(proc, needle)
    assert took < 30  # a hang would run into the subprocess timeout instead


@pytest.mark.parametrize("address", ["tcp://foo:bar:baz", "http://127.0.0.1:8786",
                                     "tcp://127.0.0.1:notaport"])
def test_a_malformed_dask_address_is_one_line(address):
    pytest.importorskip("distributed")
    assert_one_line(cli("mc", TABLE1, "--trials", "2", "--no-progress", "--dask", address),
                    f"--dask {address!r}: not a scheduler address")


def test_a_scheduler_without_workers_is_named(monkeypatch):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    from hmapsearch.config.scenario import load_scenario
    from hmapsearch.experiments.experiment import run_experiment

    monkeypatch.setenv("HMAPSEARCH_DASK_TIMEOUT", "1")
    with LocalCluster(n_workers=0, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, pytest.raises(
            HmapsearchError, match=r"the scheduler has no workers \(waited 1 s\)"):
        run_experiment(load_scenario(TABLE1), trials=2, variants=["ppp/1"],
                       dask=cluster.scheduler_address, progress=False)


def test_trials_left_on_a_scheduler_whose_workers_all_left_end_in_one_line(monkeypatch):
    """The wait for a finished chunk woke only on a result: a scheduler that lost its last
    worker mid-run (here: one that has none while a chunk waits) kept mc waiting for ever."""
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    from hmapsearch.experiments.backends import wait_any

    monkeypatch.setenv("HMAPSEARCH_DASK_TIMEOUT", "1")
    with LocalCluster(n_workers=0, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        fut = client.submit(sum, [1, 2])
        raised: list[BaseException] = []

        def waiting():
            try:
                wait_any({fut}, True)
            except BaseException as exc:  # handed to the test's thread
                raised.append(exc)

        waiter = threading.Thread(target=waiting, daemon=True)
        waiter.start()
        waiter.join(timeout=60)  # ends within about 2 s; a hang would keep it alive
        assert not waiter.is_alive(), "still waiting after 60 s"
    assert len(raised) == 1 and isinstance(raised[0], HmapsearchError), raised
    assert str(raised[0]).startswith("--dask: the scheduler has had no workers for 1 s with "
                                     "trials unfinished")


@pytest.mark.parametrize("value", ["1e308", "inf", "nan", "0", "-1", "x"])
def test_a_dask_timeout_past_a_day_or_no_number_is_one_line(monkeypatch, value):
    from hmapsearch.experiments.backends import dask_timeout

    monkeypatch.setenv("HMAPSEARCH_DASK_TIMEOUT", value)
    with pytest.raises(HmapsearchError, match=r"^HMAPSEARCH_DASK_TIMEOUT must be a number of "
                                              rf"seconds in \(0, 86400\], got '{value}'$"):
        dask_timeout()
    monkeypatch.setenv("HMAPSEARCH_DASK_TIMEOUT", "86400")
    assert dask_timeout() == 86400
