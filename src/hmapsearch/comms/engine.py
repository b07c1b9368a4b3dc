"""The decentralised trial: every vehicle plans on its own belief, and knows the others only by
the messages that reached it (a Python engine over the compiled halves of the step).

Within step ``k`` (the shared step of :mod:`hmapsearch.sim.steps`, split per vehicle):

1. every vehicle looks at its footprint; the truth (a detection, the clock, the static targets)
   is the trial's, the looks each vehicle's own (:func:`hmapsearch.comms.kernels.sense_looks`);
2. at a broadcast step each vehicle sends its cell and its looks since its last message; the
   messages due now (sent ``latency`` steps ago) are heard, their looks merged into the
   receivers' beliefs (:class:`hmapsearch.comms.belief.Belief`, late looks replayed);
3. each converging vehicle advances its own density and search map with the looks it knows;
4. the drive-search vehicles, then the converging ones, in the shared order, plan by PPP on
   their own map (:func:`hmapsearch.comms.kernels.plan_one`). *Present*: the cell each other
   vehicle was at when it last sent, moved along the path it sent by the message's age (unknown
   once the age passes the path's end); *predicted future*: what is left of the paths last
   heard from the vehicles earlier in the order. A vehicle's path joins its message of this
   step, so with latency 0 the later vehicles plan around it, as in the shared loop;
5. the vehicles move and the target moves on.

With ``range = inf``, ``loss = 0``, ``latency = 0`` and ``period = 1`` every belief is the
shared one at every step and the trial is the shared loop's, to the last bit (a test). The
trial's :attr:`~hmapsearch.sim.Trial.density` and search map are those of the first converging
vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hmapsearch.comms import kernels as ck
from hmapsearch.comms.belief import Belief, apply_looks, distinct, merge_agreeing
from hmapsearch.comms.channel import Channel, Message
from hmapsearch.comms.config import CommsConfig
from hmapsearch.density.model import stepper_of
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import compiled as pc
from hmapsearch.planners import kernels as pk
from hmapsearch.planners.base import compiled_kind
from hmapsearch.sim import steps as st
from hmapsearch.sim.engine import Trial
from hmapsearch.sim.setup import CLOCK_LAUNCH, CLOCK_REACH

#: The density models a belief replays (they draw nothing, so a replay is exact).
DIFFUSIONS = ("barrier", "multiply")


@dataclass(frozen=True)
class CommsSetup:
    """What a trial setup carries with ``[comms]``: the channel and the trial class that runs
    it (:attr:`hmapsearch.sim.TrialSetup.comms`)."""

    config: CommsConfig
    trial_class: Any = None


def comms_setup(config: CommsConfig, planner, model) -> CommsSetup:
    """The setup's comms part, or a one-line refusal of what the decentralised engine cannot
    run (the particle density, planners without a per-vehicle PPP form); ``planner`` a
    planner or its class."""
    if compiled_kind(planner) is not pc.LOOKAHEAD:
        raise HmapsearchError(f"comms: planner {planner.name!r} has no decentralised form; with "
                              "[comms] the converging vehicles plan by ppp (time-indexed or "
                              "not) or greedy")
    if getattr(model, "name", "") not in DIFFUSIONS:
        raise HmapsearchError(f"comms: the per-vehicle belief runs on the diffusion "
                              f"(density.model = 'diffusion'); got the {model.name!r} model")
    return CommsSetup(config, CommsTrial)


def comms_stream(seed, taken: bool) -> np.random.Generator:
    """The channel's own stream: the trial seed's third child (the target's and the
    sensors' are the first two, :func:`hmapsearch.sim.seeds.generators`), so that its draws
    shift no other draw of the trial."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(np.random.SeedSequence(
            seed.entropy, spawn_key=(*seed.spawn_key, 2), pool_size=seed.pool_size))
    if isinstance(seed, np.random.Generator) and taken:
        return seed.spawn(1)[0]  # its children 0 and 1 are the trial's two streams
    return np.random.default_rng(seed).spawn(3)[2]


class CommsTrial(Trial):
    """A trial with a belief per vehicle (:mod:`hmapsearch.comms`); the Python engine only.
    With ``engine="manual"`` a driver turns the converging vehicles itself: it calls
    :meth:`hear_and_drive`, sets their turns, and moves on (:mod:`hmapsearch.env.beliefs`).

    Attributes:
        beliefs: One :class:`Belief` per vehicle.
        channel: The :class:`Channel` (its ``log`` says who heard which message).
        heard: ``heard[v][s]``: the last message vehicle ``v`` heard from ``s``.
        looks_log: ``step -> [(vehicle, cells, mobile)]``: every look made.
        share_beliefs: Vehicles whose beliefs agree hold one copy of it, copied when one
            first hears what the others do not (:func:`hmapsearch.comms.belief.apply_looks`)
            and shared again once they agree again
            (:func:`hmapsearch.comms.belief.merge_agreeing`); ``False``: a copy per vehicle
            from the start (the same trial, bit for bit).
        merge_beliefs: ``False``: beliefs once parted stay parted (the same trial, bit for
            bit; ``benchmarks/bench_scale.py`` compares the memory).
    """

    share_beliefs = True
    merge_beliefs = True
    belief_per_vehicle = True

    def __init__(self, setup, seed=None, *, engine: str = "auto", trackers=(),
                 planner=None) -> None:
        if engine not in ("auto", "python", "manual"):
            raise HmapsearchError(f"engine {engine!r} with [comms]: the decentralised engine "
                                  "runs in Python (engine 'auto' or 'python')")
        super().__init__(setup, seed, engine="manual" if engine == "manual" else "python",
                         trackers=trackers, planner=planner)
        cfg: CommsConfig = setup.comms.config
        P, m = self._P, setup.n_vehicles
        conv = np.asarray(setup.converging, dtype=bool)
        stepper = stepper_of(type(P.density))
        self.beliefs = self._start_beliefs(P, stepper, conv, cfg.window)
        reach, sx, sy = cfg.range_cells(setup.grid.dx, setup.grid.dy)
        self.channel = Channel(m, reach, sx, sy, cfg.loss, cfg.latency, cfg.period, cfg.relay,
                               comms_stream(seed, isinstance(seed, np.random.Generator)))
        empty = np.zeros((0, 2), dtype=np.int64)
        start = [(int(r), int(c)) for r, c in P.start.pos]
        self.heard = [[Message(s, 0, start[s], [], empty) for s in range(m)] for _ in range(m)]
        self.looks_log: dict[int, list[tuple[int, np.ndarray, bool]]] = {}
        self._pending: list[list[tuple[int, np.ndarray, bool]]] = [[] for _ in range(m)]
        r = setup.footprint
        self._cells = np.zeros((m, r * r, 2), dtype=np.int64)
        self._counts = np.zeros(m, dtype=np.int64)
        self._mobile = np.zeros(m, dtype=np.bool_)
        shape = setup.hmap.shape
        self._blocked = np.zeros(shape, dtype=np.int64)
        self._seen = np.zeros(shape, dtype=np.int64)
        self._stamp = np.zeros(1, dtype=np.int64)
        own = self.planner if self.planner is not None else planner  # manual: none asked
        self._kp = (own if own is not None else setup.planner_factory()).kernel_params(setup)
        self._ahead = np.zeros((P.planner.npred, *shape))
        self._no_ahead = np.zeros((0, *shape))

    def _start_beliefs(self, P, stepper, conv: np.ndarray, window: int) -> list[Belief]:
        """One belief per vehicle: while they agree, one object for the converging vehicles
        and one for the drive-search ones (:attr:`share_beliefs`)."""
        made: dict[object, Belief] = {}
        out = []
        for v, c in enumerate(conv.tolist()):
            key = c if self.share_beliefs else v
            if key not in made:
                made[key] = Belief(P, stepper, density=bool(c), window=window, rng=self._rng)
            out.append(made[key])
        return out

    # ---------------------------------------------------------------- the step
    def _python_step(self) -> None:
        sent = self.hear_and_drive()
        if sent is not None:
            self._plan(self.k, self._P.planner.conv_idx, sent, drive=False)
            st.move_target(self._P, self._S, self._trng)

    def hear_and_drive(self) -> list[Message | None] | None:
        """Steps 1-4 of step :attr:`k` up to the converging vehicles' turns (the looks, the
        messages, the beliefs, the clock, the drive-search vehicles' plans). Returns the
        step's broadcasts by sender (``None`` for a vehicle that did not send; a converging
        vehicle's ``path`` is filled in by whoever turns it), or ``None`` when the trial
        ended within this step."""
        P, S = self._P, self._S
        c = S.counters
        k = int(c[st.K])
        detected = ck.sense_looks(P, S, self._rng, self._cells, self._counts, self._mobile)
        if detected and c[st.FOUND] == 0:
            c[st.FOUND] = 1
            c[st.KDET] = k
            if P.clock.stop:
                return self._stop(st.OK, k + 1)
        sent = self._exchange(k)
        merge = self.share_beliefs and self.merge_beliefs
        if merge:
            merge_agreeing(self.beliefs)  # those about to replay the same looks: once
        for b in distinct(self.beliefs):
            if not b.advance():
                return self._stop(st.NO_MASS, k + 1)
        if merge:
            merge_agreeing(self.beliefs)
        self._show()
        if self._clock_ends(k):
            return self._stop(st.OK, k + 1)
        self._plan(k, P.planner.drive_idx, sent, drive=True)
        return sent

    def present_of(self, v: int) -> np.ndarray:
        """``(q, 2)``: the cells where vehicle ``v`` believes the other vehicles stand now
        (the *present* it plans around, without its own cell)."""
        return self._belief_of_others(v, self.k, set())[0][1:]

    def _stop(self, status: int, steps: int) -> None:
        c = self._S.counters
        c[st.STATUS] = status
        c[st.STEPS] = steps
        c[st.DONE] = 1

    def _clock_ends(self, k: int) -> bool:
        ck_, c = self._P.clock, self._S.counters
        if ck_.kind == CLOCK_LAUNCH:
            clock = k
        elif ck_.kind == CLOCK_REACH:
            clock = k - ck_.k0
        else:
            clock = k - c[st.KARR] if c[st.KARR] >= 0 else -1
        return clock >= ck_.max_steps - 1 or k >= ck_.cap - 1

    def _show(self) -> None:
        """The trial's density and search map: the first converging vehicle's."""
        ids = self._P.planner.conv_idx
        if ids.shape[0]:
            b, ds = self.beliefs[int(ids[0])], self._S.ds
            ds.buf[ds.cur[0]][...] = b.p
            self._S.msm[...] = b.msm

    def _exchange(self, k: int) -> list[Message | None]:
        """Step 2: own looks into own beliefs, this step's broadcasts, the messages heard."""
        m = len(self.beliefs)
        log = self.looks_log.setdefault(k, [])
        heard: list[list[tuple[int, int, np.ndarray, bool]]] = []
        for v in range(m):
            cells = self._cells[v, :self._counts[v]].copy()
            mob = bool(self._mobile[v])
            log.append((v, cells, mob))
            heard.append([(v, k, cells, mob)])
            self._pending[v].append((k, cells, mob))
        sent: list[Message | None] = [None] * m
        if self.channel.due(k):
            pos = self._S.pos
            for v in range(m):
                sent[v] = Message(v, k, (int(pos[v, 0]), int(pos[v, 1])), self._pending[v])
                self._pending[v] = []
            self.channel.send(k, pos.copy(), sent)
        for msg, who in self.channel.arrivals(k):
            for b in who:
                heard[b] += [(msg.sender, j, cells, mob) for j, cells, mob in msg.looks]
                if msg.k >= self.heard[b][msg.sender].k:
                    self.heard[b][msg.sender] = msg
        apply_looks(self.beliefs, heard, share=self.share_beliefs)
        return sent

    def _belief_of_others(self, v: int, k: int, earlier) -> tuple[np.ndarray, np.ndarray]:
        """Vehicle ``v``'s *present* (cells where it believes the vehicles stand, its own
        included) and *predicted future* (the rest of the paths of ``earlier``)."""
        pos = self._S.pos
        present = [(int(pos[v, 0]), int(pos[v, 1]))]
        future: list[np.ndarray] = []
        for s, msg in enumerate(self.heard[v]):
            if s == v:
                continue
            age = k - msg.k
            path = msg.path
            if age == 0:
                present.append(msg.cell)
            elif path is not None and age <= len(path):
                present.append((int(path[age - 1, 0]), int(path[age - 1, 1])))
            if s in earlier and path is not None and age < len(path):
                future.append(path[age:])
        fut = np.concatenate(future) if future else np.zeros((0, 2), dtype=np.int64)
        return np.array(present, dtype=np.int64), np.ascontiguousarray(fut, dtype=np.int64)

    def _maps(self, b: Belief, drive: bool) -> tuple[np.ndarray, np.ndarray]:
        """The map vehicle ``b`` plans on and its maps ahead (time-indexed PPP)."""
        if drive:
            return b.mp, self._no_ahead
        kp = self._kp
        m = b.msm if kp.plan_map == 0 else b.p
        n = self._ahead.shape[0]
        if n == 0:
            return m, self._no_ahead
        stepper_of(type(self._P.density)).predict(self._P.density, b.ds, n, self._ahead,
                                                  self._rng)
        if kp.plan_map == 0:
            pk.search_ahead(b.msm, kp.h, kp.cinv, self._ahead, n, self._ahead)
        return m, self._ahead

    def _plan(self, k: int, order: np.ndarray, sent: list[Message | None], *,
              drive: bool) -> None:
        """Step 4 for one group (drive-search or converging), in the shared order."""
        P, S = self._P, self._S
        pl = P.planner
        horizon = pl.drive_h if drive else self._kp.lookahead
        tol = pl.drive_tol if drive else self._kp.flat_tol
        share = True if drive else bool(self._kp.share_future)
        path = np.zeros((horizon, 2), dtype=np.int64)
        earlier: set[int] = set()
        for v in (int(x) for x in order):
            m, ahead = self._maps(self.beliefs[v], drive)
            present, future = self._belief_of_others(v, k, earlier if share else set())
            turn, n = ck.plan_one(m, ahead, S.pos[v, 0], S.pos[v, 1], S.head[v], horizon,
                                  P.sensing.r, tol, present, present.shape[0], future,
                                  future.shape[0], self._blocked, self._seen, self._stamp,
                                  path)
            S.turns[v] = turn
            if sent[v] is not None:
                sent[v].path = path[:n].copy()
            earlier.add(v)
