"""Running trials: :class:`Trial` (resumable, with live trackers), :func:`run_trial` and
:func:`run_trials`.

Two engines run the same step (:mod:`hmapsearch.sim.steps`): ``compiled`` plans the
converging vehicles inside the compiled loop (planners whose own class declares a compiled
kind), ``python`` asks the planner object each step and checks its answer. The same seed gives
the same trial on both.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import numpy as np

from hmapsearch.common import guards, usercode
from hmapsearch.errors import HmapsearchError, ZeroMassError
from hmapsearch.planners.base import Planner, SimState
from hmapsearch.sim import steps as st
from hmapsearch.sim.result import TrialResult
from hmapsearch.sim.seeds import generators
from hmapsearch.sim.setup import TrialSetup
from hmapsearch.sim.trackers import DensityTracker, PathTracker, Tracker, WeightTracker

ENGINES = ("auto", "compiled", "python")
_FOREVER = np.iinfo(np.int64).max


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


#: Each setup's compiled entries of ``new_state``, ``run_steps`` and ``outcome`` for its
#: parameters, by ``(id(setup), compiled)`` (dropped with the setup), remembered after its
#: first trial: calling them skips Numba's type dispatch over the trial's nested parameter and
#: state tuples at every call, some tens of µs a trial against Table I's ~1.6 ms
#: (``benchmarks/bench_baseline.py``).
_ENTRIES: dict[tuple[int, bool], tuple] = {}


def _entry(dispatcher, *args):
    """``dispatcher``'s compiled entry for these arguments' types, or ``None`` (not compiled
    for them, or no JIT)."""
    overloads = getattr(dispatcher, "overloads", None)
    if not overloads:
        return None
    cres = overloads.get(tuple(dispatcher.typeof_pyval(a) for a in args))
    return None if cres is None else cres.entry_point


def _remember_entries(setup: TrialSetup, P, S, trng, rng) -> None:
    """Remember the entries for a compiled trial of ``setup`` (``P``, ``S`` and the
    generators of one of its trials, all three kernels called once already)."""
    key = (id(setup), True)
    if key in _ENTRIES:
        return
    calls = (_entry(st.new_state, P, trng, rng), _entry(st.run_steps, P, S, 0, trng, rng),
             _entry(st.outcome, S))
    if all(c is not None for c in calls):
        _ENTRIES[key] = calls
        weakref.finalize(setup, _ENTRIES.pop, key, None)


def _engine_compiled(setup: TrialSetup, engine: str) -> bool:
    """Whether the converging planner runs compiled (else in the Python loop)."""
    if engine not in ENGINES:
        raise HmapsearchError(f"engine must be one of {', '.join(ENGINES)}; got {engine!r}")
    if setup.comms is not None:  # a belief per vehicle: hmapsearch.comms, in Python
        if engine == "compiled":
            raise HmapsearchError("engine 'compiled' with [comms]: the decentralised engine "
                                  "runs in Python (engine 'auto' or 'python')")
        return False
    kernel = setup.planner_kind
    if engine == "compiled" and kernel is None:
        raise HmapsearchError(f"planner {setup.planner_name!r} has no compiled form (its class "
                              f"{setup.planner_factory.cls.__name__} declares none)")
    return engine != "python" and kernel is not None


class Trial:
    """One trial, run step by step or to the end (py-pde's controller pattern).

    Args:
        setup: From :func:`hmapsearch.config.assemble.build_setup`.
        seed: The trial's seed (:func:`hmapsearch.sim.trial_seed`) or a generator, split into
            the target's stream and the sensors' and planners' stream.
        engine: ``auto`` (compiled when the planner's class declares a compiled kind),
            ``compiled`` or ``python``; or ``manual``: the converging vehicles' turns come from
            a driver that steps the trial's compiled halves itself through
            :attr:`compiled_parts` (:mod:`hmapsearch.env.search_v0`); the scenario's planner
            is neither reset nor asked, and :meth:`run_until` refuses.
        trackers: Observers called live at every step (:class:`Tracker`).
        planner: The planner of the trial set this trial is one of (built by
            ``setup.planner_factory``); when not given and the planner runs in Python, the
            trial builds one.

    Attributes:
        planner: The planner asked each step (``None`` when it runs compiled or manually).
    """

    #: Whether each vehicle keeps a belief of its own (the decentralised trial of
    #: :mod:`hmapsearch.comms`, which a driver may step with engine ``manual`` too).
    belief_per_vehicle = False

    def __init__(self, setup: TrialSetup, seed=None, *, engine: str = "auto",
                 trackers: Sequence[Tracker] = (), planner: Planner | None = None) -> None:
        self.setup = setup
        self.manual = engine == "manual"
        if self.manual and setup.comms is not None and not self.belief_per_vehicle:
            raise HmapsearchError("[comms]: the environment steps the decentralised trial "
                                  "(setup.comms.trial_class) with engine 'manual', not Trial")
        self.compiled = not self.manual and _engine_compiled(setup, engine)
        self.trackers = tuple(trackers)
        self._trng, self._rng = generators(seed)
        self.planner = None
        if not self.compiled and not self.manual:
            self.planner = planner if planner is not None else setup.planner_factory()
        self._P = setup.params_for(self.compiled, planner if self.planner is None
                                   else self.planner)
        self._calls = _ENTRIES.get((id(setup), self.compiled))
        self._new_state, self._run_steps, self._outcome = self._calls or (
            st.new_state, st.run_steps, st.outcome)
        try:
            self._S = self._new_state(self._P, self._trng, self._rng)
        except Exception as exc:
            usercode.own_model_raised(setup.model, exc)
            raise
        self._conv_ids = tuple(int(v) for v in np.flatnonzero(setup.converging))
        self._reported = False
        self._stopped = False
        if self.planner is not None:
            usercode.planner_method(self.planner, "reset", setup, self._rng)
        for t in self.trackers:
            t.start(setup)

    # ------------------------------------------------------------------ state
    @property
    def k(self) -> int:
        """The step about to run."""
        return int(self._S.counters[st.K])

    @property
    def done(self) -> bool:
        return bool(self._S.counters[st.DONE])

    @property
    def positions(self) -> np.ndarray:
        return _readonly(self._S.pos)

    @property
    def headings(self) -> np.ndarray:
        return _readonly(self._S.head)

    @property
    def density(self) -> np.ndarray:
        """The current density ``p(k)`` (read-only)."""
        ds = self._S.ds
        return _readonly(ds.buf[ds.cur[0]])

    @property
    def particles(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The particle cloud now, for a particle density (``None`` for a diffusion): copies of
        the positions ``(N, 2)`` in cell units, ``x`` along the columns and ``y`` along the rows
        (the particle is in cell ``(int(y), int(x))``), and of the weights ``(N,)``, summing to
        1. Binned onto the grid they give :attr:`density`."""
        return self.setup.model.cloud(self._S.ds)

    @property
    def weights(self) -> np.ndarray | None:
        """A mixture density's component weights now (``None`` for another model)."""
        get = getattr(self.setup.model, "component_weights", None)
        return None if get is None else get(self._S.ds)

    @property
    def search_map(self) -> np.ndarray:
        return _readonly(self._S.msm)

    @property
    def target(self) -> np.ndarray:
        """The true target's world ``(x, y)``."""
        g, ts = self.setup.grid, self._S.tstate
        if not self.setup.target_present:
            return np.array([ts[0], ts[1]])  # (-1, -1): no target
        return np.array([ts[0] * g.dx, ts[1] * g.dy])

    @property
    def compiled_parts(self) -> tuple:
        """``(P, S, trng, rng)``: the trial's bundles (:class:`TrialParams`), its mutable
        :class:`TrialState` and its target and sensor/planner generators, for compiled code
        that runs the halves of :mod:`hmapsearch.sim.steps` itself (``S`` changes in place;
        this object's views and :meth:`result` follow it)."""
        return self._P, self._S, self._trng, self._rng

    def sim_state(self) -> SimState:
        """What a Python planner sees now (after the looks of step :attr:`k`)."""
        s, S = self.setup, self._S
        return SimState(k=self.k, density=self.density, search_map=self.search_map,
                        hmap=_readonly(s.hmap), prior=_readonly(S.mp), positions=self.positions,
                        headings=self.headings, converging=_readonly(s.converging),
                        controlled=self._conv_ids, last_known=s.last_known_cell,
                        footprint=s.footprint, rng=self._rng,
                        predicted=_readonly(S.ahead) if self._P.planner.npred else None)

    # ------------------------------------------------------------------ running
    def run_until(self, k: int) -> bool:
        """Run whole steps until step ``k`` is next (or the trial ends); True when it ended."""
        if self.manual:
            raise HmapsearchError("a trial with engine 'manual' is stepped by its driver")
        try:
            if self.trackers:
                while not self.done and self.k < k:
                    self._observe_and_step()
            elif self.compiled:
                self._run_steps(self._P, self._S, int(k), self._trng, self._rng)
            else:
                while not self.done and self.k < k:
                    self._python_step()
        except Exception as exc:
            usercode.own_model_raised(self.setup.model, exc)
            raise
        return self.done

    def run(self) -> TrialResult:
        """Run to the end; the result."""
        self.run_until(_FOREVER)
        return self.result()

    def _observe_and_step(self) -> None:
        k = self.k
        dens = self.density
        where = self.target
        stop = False
        for t in self.trackers:
            want = t.density_steps is None or k in t.density_steps
            stop |= bool(t.step(k, self.positions, where, dens if want else None))
        if stop:
            self._stopped = True
            st._end(self._S, st.STOPPED, k)
            return
        if self.compiled:
            self._run_steps(self._P, self._S, k + 1, self._trng, self._rng)
        else:
            self._python_step()
        c = self._S.counters
        if c[st.FOUND] and not self._reported:
            self._reported = True
            for t in self.trackers:
                t.detection(int(c[st.KDET]), where)

    def _python_step(self) -> None:
        P, S = self._P, self._S
        if not st.sense_to_plan(P, S, self._rng):
            return
        self._check_moves(usercode.call_planner(self.planner, self.sim_state()))
        st.move_target(P, S, self._trng)

    def _check_moves(self, moves) -> None:
        """Write a Python planner's turns into the state, or refuse them in one line."""
        S = self._S
        ny, nx = self.setup.hmap.shape
        for v, t in usercode.planner_turns(self.planner, moves, self._conv_ids, S.pos,
                                         S.head, ny, nx).items():
            S.turns[v] = t

    def result(self) -> TrialResult:
        """The record so far (complete once :attr:`done`); trackers finish with it."""
        out = _result(self.setup, self._outcome(self._S), stopped=self._stopped)
        if self._calls is None and self.compiled:
            _remember_entries(self.setup, self._P, self._S, self._trng, self._rng)
        for t in self.trackers:
            t.finish(out)
        return out


def _trial_class(setup: TrialSetup) -> type[Trial]:
    """:class:`Trial`, or with ``[comms]`` the decentralised trial the setup names
    (:class:`hmapsearch.comms.CommsTrial`)."""
    return Trial if setup.comms is None else setup.comms.trial_class


def _result(setup: TrialSetup, res: np.ndarray, *, stopped: bool = False) -> TrialResult:
    if res[6] == st.NO_MASS:
        model, whose = setup.model, ""
        if not type(model).__module__.startswith("hmapsearch."):  # the user's own model
            whose = (f" (density model {model.name!r} ({type(model).__name__}): its advance "
                     "left a NaN, negative or zero total mass)")
        raise ZeroMassError("the density lost all its mass on hospitable cells during the "
                            f"trial{whose}")
    if res[6] == st.BAD_MOVE:
        raise HmapsearchError(f"planner {setup.planner_name!r} returned a move off the map")
    found = bool(res[0])
    k_det = int(res[1]) if found else None
    k_arr = int(res[2]) if res[2] >= 0 else None
    T = None
    if found:
        if setup.clock == "launch":
            T = k_det
        elif setup.clock == "reach":
            T = max(k_det - setup.k0, 0)  # only a drive-search look can find it before k0
        else:
            T = max(k_det - (k_arr if k_arr is not None else k_det), 0)
    cloud = res[8] >= 0  # a particle density: its resamplings and re-seeds
    return TrialResult(found=found, T=T, k_detect=k_det, k_arrival=k_arr, steps=int(res[3]),
                       false_alarms=int(res[4]), static_found=int(res[5]), stopped=stopped,
                       resamples=int(res[7]) if cloud else None,
                       reseeds=int(res[8]) if cloud else None)


def run_trial(setup: TrialSetup, seed: np.random.SeedSequence | np.random.Generator | int |
              None = None, *, record: bool = False, engine: str = "auto",
              trackers: Sequence[Tracker] = (), planner: Planner | None = None) -> TrialResult:
    """Run one trial.

    Args:
        setup: From :func:`hmapsearch.config.assemble.build_setup`.
        seed: The trial's seed (see :func:`hmapsearch.sim.trial_seed`), or a generator. It is
            split into two streams: one moves the true target, the other serves the sensors and
            planners, so that every planner meets the same target motion for the same seed.
        record: Keep paths, the target's path, the density at the scenario's snapshot steps
            and a mixture's component weights at every step in the result (given trackers,
            the trial records too).
        engine: ``compiled`` (built-in planners only), ``python``, or ``auto``.
        trackers: :class:`Tracker` objects called live at every step.
        planner: The trial set's planner (:class:`Trial`).
    """
    if not (record or trackers):  # compiled: three compiled calls (a set: run_trials)
        return _trial_class(setup)(setup, seed, engine=engine, planner=planner).run()
    snaps = [s for s in setup.snapshots if s <= setup.cap]  # later ones never come
    ny, nx = setup.hmap.shape
    guards.check_recording(ny, nx, setup.n_vehicles, setup.cap, len(set(snaps)))
    paths, dens = PathTracker(), DensityTracker(snaps)
    trial: list[Trial] = []  # the weights are read from the trial, made below
    weights = WeightTracker(lambda: trial[0].weights if trial else None)
    trial.append(_trial_class(setup)(setup, seed, engine=engine, planner=planner,
                                     trackers=(paths, dens, weights, *trackers)))
    out = trial[0].run()
    return TrialResult(**out.record(), stopped=out.stopped, resamples=out.resamples,
                       reseeds=out.reseeds, paths=paths.paths,
                       target_path=paths.target_path, snapshots=dens.snapshots,
                       weights=weights.weights)


def run_trials(setup: TrialSetup, seeds: list[np.random.SeedSequence]) -> list[TrialResult]:
    """Run several trials (no recording); with a compiled planner in one compiled call.

    The results equal ``[run_trial(setup, s) for s in seeds]``; the planner is built once
    for them all.
    """
    if not _engine_compiled(setup, "auto"):
        planner = setup.planner_factory()
        return [run_trial(setup, s, planner=planner) for s in seeds]
    if not seeds:
        return []
    pairs = [generators(s) for s in seeds]
    try:
        rows = st.run_batch(setup.params_for(True), [a for a, _ in pairs],
                            [b for _, b in pairs])
    except Exception as exc:
        usercode.own_model_raised(setup.model, exc)
        raise
    return [_result(setup, row) for row in rows]
