"""What one trial needs, derived once from a scenario
(:func:`hmapsearch.config.assemble.build_setup`): a read-only view of the map, the density
model, a factory of the planner (the stateful planner is built by whoever runs a trial set,
once per set) and the named parameter bundles the compiled loop takes (built once per setup)."""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from hmapsearch.common.guards import planner_method
from hmapsearch.density.model import DensityModel
from hmapsearch.grid import Grid
from hmapsearch.hmap import HospitabilityMap
from hmapsearch.planners.base import Planner
from hmapsearch.vehicle import VehicleStart

#: Sensors: footprint side ``r``, ``pd``, ``pfa``, whether drive-search vehicles detect the
#: mobile target, and the converging mask.
SensingParams = namedtuple("SensingParams", ["r", "pd", "pfa", "drive_detects", "conv"])
#: The true target's motion (:mod:`hmapsearch.target`) on the map ``h``.
TargetParams = namedtuple("TargetParams", ["h", "dirs", "jx", "jy", "half", "jrad", "roads",
                                           "speed", "present", "motion"])
#: The clocks ``T`` may count on (``run.clock``): from step 0; from the first arrival of a
#: converging vehicle at the last-known position; or from the first step at which the nearest
#: converging vehicle *could* reach it, which no planner can move.
CLOCKS = ("arrival", "launch", "reach")
CLOCK_ARRIVAL, CLOCK_LAUNCH, CLOCK_REACH = range(3)

#: The clock: the last-known cell, the arrival radius, the clock kind, its start ``k0`` (the
#: reach clock), the horizon and the cap.
ClockParams = namedtuple("ClockParams",
                         ["lk_r", "lk_c", "arad", "kind", "k0", "stop", "max_steps", "cap"])
#: The planners: the converging planner's compiled parameters (its own named tuple,
#: :meth:`hmapsearch.planners.Planner.kernel_params`, or
#: :data:`hmapsearch.planners.compiled.PythonPlanned`), the drive-search vehicles' look-ahead
#: and flat threshold, the converging and drive-search vehicles, and how many steps ahead the
#: converging planner reads the predicted density (``npred``, 0: none).
PlannerParams = namedtuple("PlannerParams", ["kernel", "drive_h", "drive_tol", "conv_idx",
                                             "drive_idx", "npred"])
#: The start of every trial: vehicle cells and headings, the static prior ``Mp``, the static
#: target map ``Mt``, the initial search map and density.
StartParams = namedtuple("StartParams", ["pos", "head", "mp", "mt", "msm", "p0"])
#: Everything the compiled loop reads; never written. ``density`` is the density model's own
#: parameter tuple (:meth:`hmapsearch.density.model.DensityModel.bundle`).
TrialParams = namedtuple("TrialParams",
                         ["density", "sensing", "target", "clock", "planner", "start"])


#: The scalar fields of :class:`TrialSetup` that reach the compiled loop, by type, and its
#: float arrays (see :meth:`TrialSetup.__post_init__`).
_FLOATS = ("cx", "cy", "eps", "pd", "pfa", "start_half", "jrad", "speed")
_INTS = ("nsub", "footprint", "drive_lookahead", "motion", "k0", "arrival_radius", "max_steps",
         "cap")
_BOOLS = ("absorbing", "drive_detects", "roads", "stop_on_detection", "target_present")
_ARRAYS = ("p0", "prior", "static_mt")


@dataclass(frozen=True)
class PlannerFactory:
    """How a trial set gets its planner: ``make()`` builds one (each call may build a new
    one); ``cls`` is its class, which says its name and compiled form without building it.

    The planner is stateful (:meth:`~hmapsearch.planners.Planner.reset` each trial), so no
    setup holds one: the runner of a trial set calls the factory once and hands the planner
    to each :class:`~hmapsearch.sim.Trial`."""

    make: Callable[[], Planner]
    cls: type[Planner]
    name: str

    def __call__(self) -> Planner:
        return self.make()


def _same(planner: Planner) -> Planner:
    return planner


def given_planner(planner: Planner) -> PlannerFactory:
    """A factory handing out ``planner`` itself (a planner object given to the setup)."""
    from functools import partial

    return PlannerFactory(partial(_same, planner), type(planner), planner.name)


@dataclass(frozen=True, kw_only=True)
class TrialSetup:
    """Everything one trial needs, derived once from a (resolved) scenario; read only. The map
    is ``hmap_obj`` (:attr:`hmap` its values), the planner a :class:`PlannerFactory`."""

    scenario: Any
    hmap_obj: HospitabilityMap
    p0: np.ndarray
    model: DensityModel
    nsub: int
    cx: float
    cy: float
    absorbing: bool
    eps: float
    starts: tuple[VehicleStart, ...]
    converging: np.ndarray
    footprint: int
    pd: float
    pfa: float
    drive_detects: bool
    drive_lookahead: int
    dirs: np.ndarray
    junction: tuple[float, float]  # cell units (x, y)
    start_half: float
    jrad: float
    roads: bool
    road_angles: tuple[float, ...] | None
    speed: float
    motion: int  # the true target's motion (hmapsearch.target.ROAD / RANDOM_HEADING)
    last_known: tuple[float, float]  # world
    last_known_cell: tuple[int, int]
    prior: np.ndarray
    static_mt: np.ndarray
    clock: str
    k0: int
    stop_on_detection: bool
    arrival_radius: int
    max_steps: int
    cap: int
    planner_factory: PlannerFactory
    snapshots: tuple[int, ...] = field(default=())
    target_present: bool = True
    #: ``[comms]``: a belief per vehicle over a channel (:class:`hmapsearch.comms.CommsSetup`:
    #: its config and the trial class that runs it); ``None``: one shared belief.
    comms: Any = None

    def __post_init__(self) -> None:
        """Every value the compiled loop reads gets one type, however the file spelt it: a
        ``speed = 0`` or ``pd = 1`` read as an integer would otherwise compile the whole trial
        loop again for that type (minutes, in every worker, with no message)."""
        for names, kind in ((_FLOATS, float), (_INTS, int), (_BOOLS, bool)):
            for name in names:
                object.__setattr__(self, name, kind(getattr(self, name)))
        for name in _ARRAYS:
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name),
                                                                dtype=np.float64))
        for name in ("nsub", "max_steps", "cap"):  # each loop of the trial counts them down
            if getattr(self, name) < 1:
                from hmapsearch.errors import HmapsearchError

                raise HmapsearchError(f"a trial setup's {name} must be >= 1, got "
                                      f"{getattr(self, name)!r}")
        object.__setattr__(self, "junction", tuple(float(v) for v in self.junction))
        object.__setattr__(self, "last_known_cell", tuple(int(v) for v in self.last_known_cell))

    @property
    def hmap(self) -> np.ndarray:
        """The map's values ``H`` (the one copy, the map's own)."""
        return self.hmap_obj.values

    @property
    def grid(self) -> Grid:
        return self.hmap_obj.grid

    @property
    def planner_name(self) -> str:
        return self.planner_factory.name

    @property
    def planner_kind(self):
        """The planner's compiled form (:func:`~hmapsearch.planners.compiled_kind` of its
        class), without building one."""
        from hmapsearch.planners.base import compiled_kind

        return compiled_kind(self.planner_factory.cls)

    @property
    def n_vehicles(self) -> int:
        return len(self.starts)

    @property
    def launch_clock(self) -> bool:
        return self.clock == "launch"

    @property
    def modes(self) -> list[str]:
        return ["converging" if c else "drive" for c in self.converging]

    def initial_search_map(self) -> np.ndarray:
        """``M(0) = p(0) ⊙ H / c``, the start of eq. 12's mobile part."""
        with np.errstate(under="ignore"):
            return self.p0 * self.hmap / self.hmap_obj.c

    def start_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """The vehicles' start cells ``(m, 2)`` and headings ``(m,)``."""
        pos = np.array([(s.row, s.col) for s in self.starts], dtype=np.int64).reshape(-1, 2)
        head = np.array([s.heading for s in self.starts], dtype=np.int64)
        return pos, head

    @cached_property
    def _bundles(self) -> dict[bool, TrialParams]:
        return {}

    def params_for(self, compiled: bool, planner: Planner | None = None) -> TrialParams:
        """:func:`trial_params` of this setup, built once each with the converging planner
        ``compiled`` or planned in Python (the bundles are only read by the compiled loop),
        from ``planner`` (one of :attr:`planner_factory`'s) or, when not given, one the
        factory builds for them."""
        cache = self._bundles
        key = bool(compiled)
        if key not in cache:
            cache[key] = trial_params(self, key, planner if planner is not None
                                      else self.planner_factory())
        return cache[key]

    def density_params(self) -> tuple:
        """The density model's parameters (registered with its stepper)."""
        return self.model.bundle(self.hmap, cx=self.cx, cy=self.cy, nsub=self.nsub,
                                 absorbing=self.absorbing, eps=self.eps, c=self.hmap_obj.c,
                                 pd=self.pd, p0=self.p0)


def _prediction_steps(planner: Planner) -> int:
    """``planner.prediction_steps``, checked (the trial predicts that many steps, either
    engine)."""
    from hmapsearch.errors import HmapsearchError

    n = planner_method(planner, "prediction_steps", attribute=True)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= 64:
        raise HmapsearchError(f"planner {planner.name!r}: prediction_steps must be an integer "
                              f"0..64, got {n!r}")
    return int(n)


def _kernel_params(setup: TrialSetup, compiled: bool, planner: Planner) -> tuple:
    """The converging planner's compiled parameters, registered with its kernel
    (:data:`~hmapsearch.planners.compiled.PythonPlanned` when it is planned in Python)."""
    from hmapsearch.planners import compiled as pc
    from hmapsearch.planners.base import compiled_kind

    if not compiled:
        return pc.PythonPlanned()
    kp = planner_method(planner, "kernel_params", setup)
    pc.register_kernel(type(kp), compiled_kind(planner))
    return kp


def trial_params(setup: TrialSetup, compiled: bool, planner: Planner) -> TrialParams:
    """The bundles of ``setup`` for the compiled loop, the converging ``planner`` (one of the
    setup's) run compiled or (``compiled`` False) planned in Python."""
    conv = np.ascontiguousarray(setup.converging, dtype=np.bool_)
    lk_r, lk_c = setup.last_known_cell
    pos, head = setup.start_cells()
    return TrialParams(
        density=setup.density_params(),
        sensing=SensingParams(setup.footprint, setup.pd, setup.pfa, setup.drive_detects, conv),
        target=TargetParams(np.ascontiguousarray(setup.hmap, dtype=np.float64), setup.dirs,
                            setup.junction[0], setup.junction[1], setup.start_half, setup.jrad,
                            setup.roads, setup.speed, setup.target_present, setup.motion),
        clock=ClockParams(lk_r, lk_c, setup.arrival_radius, CLOCKS.index(setup.clock), setup.k0,
                          setup.stop_on_detection, setup.max_steps, setup.cap),
        planner=PlannerParams(_kernel_params(setup, compiled, planner), setup.drive_lookahead,
                              float(getattr(planner, "flat_tol", 1e-9)),
                              np.flatnonzero(conv).astype(np.int64),
                              np.flatnonzero(~conv).astype(np.int64),
                              _prediction_steps(planner)),
        start=StartParams(pos, head, setup.prior, setup.static_mt, setup.initial_search_map(),
                          setup.p0),
    )
