"""Fuzz: the RL environment driven by generated call sequences (reset with odd seeds and
options, step with valid, odd and wrong actions): every call returns or raises one
``HmapsearchError`` with a one-line message, in bounded time (each sequence in a forked copy of
this process, killed at the per-case limit)."""

from __future__ import annotations

import math
import os
import tempfile
import traceback
from pathlib import Path

import fuzzkit
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("pettingzoo")

SMALL = ('name = "env"\n[map]\nkind = "cross"\nn = 12\n[vehicles]\ncount = 3\n'
         'converging = 2\n[run]\nmax_steps = 15\n')
ODD = st.sampled_from([None, True, False, -1, 7, 3.0, 2.5, math.nan, math.inf, "3", "",
                       b"\x01", [3], (3,), {"a": 1}, 2**63, -(2**63), object])
ACTION = st.integers(0, 6) | st.integers(0, 6) | ODD | st.sampled_from(["np.int8", "np.uint64",
                                                                      "np.float32", "np.bool"])
AGENTS = st.sampled_from(["uav_0", "uav_1", "uav_2", "uav_9", "", None, 0])


@st.composite
def calls(draw) -> list[tuple]:
    seq: list[tuple] = []
    for _ in range(draw(st.integers(1, 25))):
        how = draw(st.sampled_from(["step", "step", "step", "step", "reset", "agent_of",
                                    "render", "state"]))
        if how == "reset":
            seq.append(("reset", draw(st.none() | st.integers(0, 3) | ODD),
                        draw(st.none() | st.fixed_dictionaries({"trial": st.integers(0, 3)
                                                                | ODD}) | ODD)))
        elif how == "step":
            acts = draw(st.dictionaries(AGENTS, ACTION, max_size=3))
            if draw(st.integers(0, 2)) > 0:  # mostly a complete, valid set
                acts = {"uav_0": draw(st.integers(0, 6)), "uav_1": draw(st.integers(0, 6))}
            seq.append(("step", draw(st.just(acts) | st.just(acts) | ODD)))
        elif how == "agent_of":
            seq.append(("agent_of", draw(st.integers(-1, 4) | ODD)))
        else:
            seq.append((how,))
    return seq


def _arg(x):
    import numpy as np

    if isinstance(x, str) and x.startswith("np."):
        return getattr(np, x[3:])(3)
    if isinstance(x, dict):
        return {k: _arg(v) for k, v in x.items()}
    return x


def _drive(seq: list[tuple], scenario: Path) -> None:  # pragma: no cover - in the fork
    from hmapsearch.env.search_v0 import parallel_env
    from hmapsearch.errors import HmapsearchError

    env = parallel_env(str(scenario), render_mode="rgb_array")
    for call in seq:
        refuse = _must_refuse(call, env.agents)
        try:
            if call[0] == "reset":
                env.reset(seed=_arg(call[1]), options=_arg(call[2]))
            elif call[0] == "step":
                env.step(_arg(call[1]))
            elif call[0] == "agent_of":
                env.agent_of(_arg(call[1]))
            else:
                getattr(env, call[0])()
        except HmapsearchError as exc:
            assert "\n" not in str(exc), f"{call}: a message of several lines: {exc}"
        else:
            assert not refuse, f"{call} was accepted: {refuse}"


def _must_refuse(call: tuple, agents: list[str]) -> str:
    """Why ``call`` must be refused ('' when it may pass): an action for an agent that is
    not flying, ``True``/``False`` as an action or a seed."""
    if call[0] == "reset" and isinstance(call[1], bool):
        return "a bool as the seed"
    if call[0] == "step" and isinstance(call[1], dict) and agents:
        if set(call[1]) - set(agents):
            return f"actions for agents not flying: {sorted(map(str, set(call[1]) - set(agents)))}"
        if any(isinstance(v, bool) for v in call[1].values()):
            return "a bool as an action"
    return ""


def run_sequence(seq: list[tuple], timeout: float = fuzzkit.CASE_SECONDS) -> fuzzkit.Outcome:
    """``seq`` in a forked copy of this process: its outcome (a traceback on stderr for any
    exception other than a one-line ``HmapsearchError``)."""
    import time

    until = os.environ.get("FUZZ_UNTIL")
    if until and time.time() > float(until):
        pytest.skip("FUZZ_UNTIL has passed")
    with tempfile.TemporaryDirectory() as tmp:
        sc = Path(tmp) / "env.toml"
        sc.write_text(SMALL)
        err = Path(tmp) / "stderr"
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            code = 0
            try:
                _drive(seq, sc)
            except BaseException:
                err.write_text(traceback.format_exc())
                code = 1
            os._exit(code)
        timed_out = fuzzkit.wait(pid, t0, timeout)
        text = err.read_text() if err.exists() else ""
        return fuzzkit.Outcome(None if timed_out else (1 if text else 0), "", text,
                               time.monotonic() - t0, timed_out)


@pytest.fixture(scope="module")
def warm_env():
    """The environment's kernels compiled in this process before any fork."""
    with tempfile.TemporaryDirectory() as tmp:
        sc = Path(tmp) / "env.toml"
        sc.write_text(SMALL)
        _drive([("reset", 0, None), ("step", {"uav_0": 3, "uav_1": 3}), ("render",),
                ("state",)], sc)


@given(seq=calls())
def test_generated_env_calls_return_or_raise_one_line(warm_env, log_case, seq):
    out = run_sequence(seq)
    log_case(out)
    show = f"\ncalls: {seq}\n{out.stderr[-3000:]}"
    assert not out.timed_out, f"over the per-case limit of {fuzzkit.CASE_SECONDS:g} s{show}"
    assert out.code == 0, f"an exception other than a one-line error{show}"
