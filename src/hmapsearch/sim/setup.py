"""What one trial needs, derived once from a scenario
(:func:`hmapsearch.config.assemble.build_setup`, which builds the bundles): a read-only view
over the map, the density model, a factory of the planner (the stateful planner is built by
whoever runs a trial set, once per set) and the named parameter bundles the compiled loop
takes; every value is held once, in its bundle."""

from __future__ import annotations

import dataclasses
from collections import namedtuple
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from hmapsearch.common.usercode import planner_method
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


#: The density model's step as the configuration sets it: ``nsub`` FTCS substeps of Courant
#: numbers ``cx``, ``cy``, the boundary and the floor ε (what the model's own parameter tuple,
#: :meth:`~hmapsearch.density.model.DensityModel.bundle`, is built from besides the map).
DensityStep = namedtuple("DensityStep", ["nsub", "cx", "cy", "absorbing", "eps"])


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


def _flags(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.bool_)


def _as_is(a):
    return a


#: Each bundle field's one type: every value the compiled loop reads gets it, however the file
#: spelt it (a ``speed = 0`` or ``pd = 1`` read as an integer would otherwise compile the whole
#: trial loop again for that type: minutes, in every worker, with no message).
_TYPES = {
    DensityStep: (int, float, float, bool, float),
    SensingParams: (int, float, float, bool, _flags),
    TargetParams: (_f64, _as_is, float, float, float, float, bool, float, bool, int),
    ClockParams: (int, int, int, int, int, bool, int, int),
    PlannerParams: (_as_is, int, float, _i64, _i64, int),
    StartParams: (_i64, _i64, _f64, _f64, _f64, _f64),
}


def typed(bundle: tuple) -> tuple:
    """``bundle`` (one of the named bundles above) with each field of its one type."""
    kinds = _TYPES[type(bundle)]
    return type(bundle)(*(kind(v) for kind, v in zip(kinds, bundle, strict=True)))


#: What the view reads by name: ``(bundle, field)``, the bundle ``step`` (:class:`DensityStep`)
#: or one of :class:`TrialParams`'s. :meth:`TrialSetup.replace` takes the same names.
VIEW = {
    "nsub": ("step", "nsub"), "cx": ("step", "cx"), "cy": ("step", "cy"),
    "absorbing": ("step", "absorbing"), "eps": ("step", "eps"),
    "footprint": ("sensing", "r"), "pd": ("sensing", "pd"), "pfa": ("sensing", "pfa"),
    "drive_detects": ("sensing", "drive_detects"), "converging": ("sensing", "conv"),
    "dirs": ("target", "dirs"), "start_half": ("target", "half"), "jrad": ("target", "jrad"),
    "roads": ("target", "roads"), "speed": ("target", "speed"),
    "target_present": ("target", "present"), "motion": ("target", "motion"),
    "arrival_radius": ("clock", "arad"), "k0": ("clock", "k0"),
    "stop_on_detection": ("clock", "stop"), "max_steps": ("clock", "max_steps"),
    "cap": ("clock", "cap"), "drive_lookahead": ("planner", "drive_h"),
    "prior": ("start", "mp"), "static_mt": ("start", "mt"), "p0": ("start", "p0"),
}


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
    """Everything one trial needs, derived once from a (resolved) scenario; read only: the map
    ``hmap_obj``, the density model, a :class:`PlannerFactory` and the bundles (``step``, the
    density model's step, and ``params``, what the compiled loop reads).

    ``params.density`` (the model's own tuple) and ``params.start.msm`` (``M(0)``) are derived
    here from the rest (give ``None``); the converging planner's part of ``params.planner``
    (``kernel``, ``drive_tol``, ``npred``) is filled for a planner by :meth:`params_for`. Every
    other value is read from the bundles by name (:data:`VIEW`: ``setup.footprint`` is
    ``setup.params.sensing.r``); :meth:`replace` changes them by the same names."""

    scenario: Any
    hmap_obj: HospitabilityMap
    model: DensityModel
    planner_factory: PlannerFactory
    step: DensityStep
    params: TrialParams
    last_known: tuple[float, float]  # world
    road_angles: tuple[float, ...] | None
    snapshots: tuple[int, ...] = field(default=())
    #: ``[comms]``: a belief per vehicle over a channel (:class:`hmapsearch.comms.CommsSetup`:
    #: its config and the trial class that runs it); ``None``: one shared belief.
    comms: Any = None

    def __post_init__(self) -> None:
        step, p, m = typed(self.step), self.params, self.hmap_obj
        p0 = _f64(p.start.p0)
        with np.errstate(under="ignore"):  # M(0) = p(0) ⊙ H / c, eq. 12's mobile part
            p = p._replace(start=p.start._replace(msm=p0 * m.values / m.c))
        p = p._replace(**{k: typed(getattr(p, k)) for k in p._fields if k != "density"})
        for name, v in (("nsub", step.nsub), ("max_steps", p.clock.max_steps),
                        ("cap", p.clock.cap)):  # each loop of the trial counts them down
            if v < 1:
                from hmapsearch.errors import HmapsearchError

                raise HmapsearchError(f"a trial setup's {name} must be >= 1, got {v!r}")
        density = self.model.bundle(m.values, **step._asdict(), c=m.c, pd=p.sensing.pd,
                                    p0=p.start.p0)
        object.__setattr__(self, "step", step)
        object.__setattr__(self, "params", p._replace(density=density))
        object.__setattr__(self, "snapshots", tuple(self.snapshots))

    def replace(self, **changes) -> TrialSetup:
        """This setup with values changed: its own fields, or a bundle's by the name the view
        reads it by (:data:`VIEW`: ``speed``, ``pd``, ``p0``, ``cap`` ...); what depends on
        them (the model's tuple, ``M(0)``) is derived again."""
        own = {k: changes.pop(k) for k in list(changes) if k in _FIELDS}
        unknown = sorted(set(changes) - set(VIEW))
        if unknown:
            raise TypeError(f"TrialSetup.replace: no value named {', '.join(unknown)}")
        by: dict[str, dict] = {}
        for name, v in changes.items():
            bundle, key = VIEW[name]
            by.setdefault(bundle, {})[key] = v
        step = own.pop("step", self.step)._replace(**by.pop("step", {}))
        p = own.pop("params", self.params)
        p = p._replace(**{b: getattr(p, b)._replace(**kv) for b, kv in by.items()})
        return dataclasses.replace(self, step=step, params=p._replace(density=None), **own)

    @property
    def hmap(self) -> np.ndarray:
        """The map's values ``H`` (the one copy, the map's own)."""
        return self.hmap_obj.values

    @property
    def grid(self) -> Grid:
        return self.hmap_obj.grid

    @property
    def junction(self) -> tuple[float, float]:
        """The last sighting (where road drivers start) in cell units ``(x, y)``."""
        return self.params.target.jx, self.params.target.jy

    @property
    def last_known_cell(self) -> tuple[int, int]:
        return self.params.clock.lk_r, self.params.clock.lk_c

    @property
    def clock(self) -> str:
        """The clock ``T`` counts on (one of :data:`CLOCKS`)."""
        return CLOCKS[self.params.clock.kind]

    @cached_property
    def starts(self) -> tuple[VehicleStart, ...]:
        """The vehicles' starts (cells and headings of ``params.start``)."""
        s = self.params.start
        return tuple(VehicleStart(row=int(r), col=int(c), heading=int(h))
                     for (r, c), h in zip(s.pos, s.head, strict=True))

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
        return len(self.params.start.head)

    @property
    def launch_clock(self) -> bool:
        return self.clock == "launch"

    @property
    def modes(self) -> list[str]:
        return ["converging" if c else "drive" for c in self.params.sensing.conv]

    def initial_search_map(self) -> np.ndarray:
        """``M(0) = p(0) ⊙ H / c``, the start of eq. 12's mobile part."""
        return self.params.start.msm

    def start_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """The vehicles' start cells ``(m, 2)`` and headings ``(m,)``."""
        return self.params.start.pos, self.params.start.head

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
        return self.params.density


def _view(bundle: str, key: str) -> property:
    if bundle == "step":
        return property(lambda s: getattr(s.step, key), doc=f"``step.{key}``")
    return property(lambda s: getattr(getattr(s.params, bundle), key),
                    doc=f"``params.{bundle}.{key}``")


for _name, (_bundle, _key) in VIEW.items():
    setattr(TrialSetup, _name, _view(_bundle, _key))
_FIELDS = frozenset(f.name for f in dataclasses.fields(TrialSetup))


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
    """The bundles of ``setup`` for the compiled loop with the converging ``planner`` (one of
    the setup's) run compiled or (``compiled`` False) planned in Python: the setup's own, the
    converging planner's part of its planner bundle filled in."""
    p = setup.params
    return p._replace(planner=p.planner._replace(
        kernel=_kernel_params(setup, compiled, planner),
        drive_tol=float(getattr(planner, "flat_tol", 1e-9)), npred=_prediction_steps(planner)))
