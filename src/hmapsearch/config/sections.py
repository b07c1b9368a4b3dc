"""The sections of a scenario (SPEC): frozen, validated configs, one per TOML table.

Every parameter of the model is a field with its default; each validates itself in
``__post_init__`` with a message that names the field and the bad value. The lists of allowed
values belong to the modules that implement them (density, planners, sim, target).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from hmapsearch.common.names import clean_text
from hmapsearch.common.usercode import planner_error
from hmapsearch.common.validate import boolean, choice, integer, number, pair
from hmapsearch.config.mapkinds import kind_only, map_kind
from hmapsearch.density.cloud import ParticleModel
from hmapsearch.density.defaults import DEFAULT_BANDWIDTH, DEFAULT_COMPONENTS, DEFAULT_SMOOTH
from hmapsearch.density.ftcs import BOUNDARIES, HMAP_MODES
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import registry
from hmapsearch.planners.registry import get_planner, import_planners, is_builtin, planner_class
from hmapsearch.searchmap import StaticTarget
from hmapsearch.sim.setup import CLOCKS
from hmapsearch.target import MOTIONS as TARGET_MOTIONS

DENSITY_MODELS = ("diffusion", "particles", "mixture")
#: The keys of a ``[[density.components]]`` table of a mixture: its model, its prior weight
#: and that model's own keys (a diffusion component uses the scenario's ``density.sigma``,
#: ``dt`` and ``eps_rel``).
COMPONENT_KEYS = ("model", "weight", "hmap_mode")
#: The ``density.*`` keys of the particle model (:class:`ParticleModel`'s fields).
PARTICLE_KEYS = ("particles", "motion", "speed", "turn_prob", "road_share", "ess", "resampler",
                 "regulariser", "jitter", "speed_jitter", "reseed_below", "reseed_from",
                 "predict_particles")
_PARTICLE_DEFAULTS = ParticleModel()
#: Particle keys added after results were stored: absent from a digest at their defaults, so
#: the digests of older scenarios stay.
LATER_PARTICLE_DEFAULTS = {"resampler": _PARTICLE_DEFAULTS.resampler,
                           "regulariser": _PARTICLE_DEFAULTS.regulariser,
                           "reseed_from": _PARTICLE_DEFAULTS.reseed_from,
                           "predict_particles": _PARTICLE_DEFAULTS.predict_particles}
#: Keys that only some map kinds read (every other key applies to every kind), from the map
#: kinds (:mod:`hmapsearch.config.mapkinds`). A scenario file that gives one for another kind is
#: refused, not ignored.
KIND_ONLY: dict[str, tuple[str, ...]] = kind_only()


#: Planners built by :meth:`PlannerConfig.check`, by configuration, until :meth:`make` takes
#: them (a few at most: a run checks its variants, then builds each one's trial set).
_CHECKED: dict[str, Any] = {}
_CHECKED_MAX = 16


# ---------------------------------------------------------------------------- sections
@dataclass(frozen=True, kw_only=True, slots=True)
class MapConfig:
    """The hospitability map.

    Attributes:
        kind: ``cross`` (Fig. 1a), ``three_roads`` (Fig. 1b), ``road_network`` (Fig. 1b's
            roads every 56 cells), ``array`` (``.npy``) or ``terrain`` (GIS layers, geo extra).
        n: Map size in cells (synthetic maps).
        width: Road width in cells (synthetic maps).
        c: Hospitability on the roads (eq. 11).
        angles: Road directions in degrees (``three_roads``, ``road_network``).
        file: Path of the ``.npy`` array (``array``), relative to the scenario file.
        layers: Path of the layers TOML file (``terrain``, see :mod:`hmapsearch.terrain`).
        last_known_lonlat: ``terrain``: the last sighting as longitude, latitude (WGS 84).
        last_known_xy: ``terrain``: the last sighting in the grid's CRS.
        start_time: ``terrain``: ISO 8601 time of step 0, for the timestamps of the outputs.
        step_seconds: ``terrain``: seconds per step, for the timestamps of the outputs.
    """

    kind: str = "three_roads"
    n: int = 56
    width: float = 1.0
    c: float = 1.0
    angles: tuple[float, ...] = (0.0, 60.0, 120.0)
    file: str | None = None
    layers: str | None = None
    last_known_lonlat: tuple[float, float] | None = None
    last_known_xy: tuple[float, float] | None = None
    start_time: str = "2004-06-30T12:00:00Z"
    step_seconds: float = 1.0

    def __post_init__(self) -> None:
        kind = map_kind(self.kind)
        integer(self.n, "map.n", lo=3, hi=100_000)
        number(self.width, "map.width", lo=0, lo_open=True, hi=self.n)
        number(self.c, "map.c", lo=0, lo_open=True)
        kind.check(self)
        if self.last_known_lonlat is not None:
            lon, lat = pair(self.last_known_lonlat, "map.last_known_lonlat")
            if not (-180 <= lon <= 180 and -90 <= lat <= 90):
                raise HmapsearchError(f"map.last_known_lonlat must be [lon, lat] in degrees, got "
                                      f"{list(self.last_known_lonlat)!r}")
        if self.last_known_xy is not None:
            pair(self.last_known_xy, "map.last_known_xy")
            if self.last_known_lonlat is not None:
                raise HmapsearchError("map.last_known_lonlat and map.last_known_xy both give the "
                                      "last sighting: give one of them")
        for key in ("last_known_lonlat", "last_known_xy"):
            if getattr(self, key) is not None and f"map.{key}" not in kind.keys:
                readers = " or ".join(repr(k) for k in KIND_ONLY.get(f"map.{key}", ()))
                raise HmapsearchError(
                    f"map.{key} is for map.kind = {readers}, not {self.kind!r}: on this map "
                    "give the last sighting as density.last_known = [x, y] in cells")
        if not isinstance(self.start_time, str):
            raise HmapsearchError(f"map.start_time must be a string, got {self.start_time!r}")
        number(self.step_seconds, "map.step_seconds", lo=0, lo_open=True)


@dataclass(frozen=True, kw_only=True, slots=True)
class DensityConfig:
    """The target density (SPEC §3-4).

    Attributes:
        sigma: ``σ`` or ``(σx, σy)`` in cells per unit time.
        dt: Density time per vehicle step.
        sigma0: Standard deviation of the last sighting, in cells.
        eps_rel: ``ε`` of eq. 13 as a fraction of ``c``.
        boundary: ``reflect`` or ``absorb``.
        hmap_mode: ``multiply`` (the paper's eq. 7 after every step) or ``barrier`` (a
            mass-conserving walk that refuses moves into a cell with probability
            ``1 - H / max H``; see :func:`hmapsearch.density.propagate`).
        strict: Refuse an unstable ``dt`` instead of splitting it into sub-steps.
        last_known: World ``(x, y)`` of the last sighting; default the junction (or centre).
        model: ``diffusion`` (the Fokker-Planck density of ``hmap_mode``), ``particles``
            (a cloud of hypothetical targets that move by a motion model; the keys below),
            ``mixture`` (a weighted sum of the models of ``components``), or the name of a
            :class:`hmapsearch.density.model.DensityModel` of your own.
        module: Your own density model: a module (dotted name) or a ``.py`` file (relative
            to the scenario) that registers it, imported with your consent (``--allow-code``).
        components: ``mixture``: the ``[[density.components]]`` tables, each a model
            (``diffusion`` or ``particles``) with its prior ``weight`` and its own keys
            (``hmap_mode`` or the particle keys); none: :data:`DEFAULT_COMPONENTS`.
        smooth: ``mixture``: passes of the 3 × 3 binomial kernel over the mixture's density
            and its predictions, on ``H > 0`` (each pass adds variance 1/2 cell² per axis;
            0: none, the default :data:`DEFAULT_SMOOTH`).
        bandwidth: ``mixture``: the particle components' kernel, a variance per axis of
            ``bandwidth · A / N`` cells² over a cloud of ``N`` effective particles on ``A``
            cells (:func:`hmapsearch.density.kde.kde_variance`; 0: none; the default
            :data:`DEFAULT_BANDWIDTH`).
        particles: ``particles``: the number of particles ``N`` (the default chosen by
            ``scenarios/particles/count.toml``).
        motion: ``particles``: their motion, ``road``, ``random-heading`` or ``mixed``.
        speed: ``particles``: the speed prior ``[lo, hi]`` (cells per step), drawn once per
            particle.
        turn_prob: ``particles``: per-step probability of a random turn.
        road_share: ``particles``, ``mixed``: the share of road drivers.
        ess: ``particles``: resample when the effective sample size falls below ``ess · N``.
        resampler: ``particles``: ``systematic``, ``stratified`` or ``multinomial``.
        regulariser: ``particles``: how a resampled copy moves, ``jitter`` (onto any cell
            with ``H > 0``, also one a look has cleared) or ``cell`` (only within its own cell:
            the binned posterior stays as the resampler drew it).
        jitter: ``particles``: half-width (cells) of a resampled copy's position jitter.
        speed_jitter: ``particles``: half-width of a resampled copy's speed jitter, as a share
            of ``hi - lo``.
        reseed_below: ``particles``: re-seed the cloud when a look leaves at most this share
            of the weight.
        reseed_from: ``particles``: what a re-seed draws from, ``prior`` (the motion model
            alone) or ``looks`` (the motion model conditioned on the looks so far).
        predict_particles: ``particles``: the planners' predicted densities come from a
            summary of this many particles drawn from the cloud (0: the whole cloud).
    """

    sigma: tuple[float, float] = (1.0, 1.0)
    dt: float = 1.0
    sigma0: float = 1.0
    eps_rel: float = 1e-3
    boundary: str = "reflect"
    hmap_mode: str = "multiply"
    strict: bool = False
    last_known: tuple[float, float] | None = None
    model: str = "diffusion"
    module: str | None = None
    # the particle model's keys, with ParticleModel's own defaults
    particles: int = _PARTICLE_DEFAULTS.particles
    motion: str = _PARTICLE_DEFAULTS.motion
    speed: tuple[float, float] = _PARTICLE_DEFAULTS.speed
    turn_prob: float = _PARTICLE_DEFAULTS.turn_prob
    road_share: float = _PARTICLE_DEFAULTS.road_share
    ess: float = _PARTICLE_DEFAULTS.ess
    resampler: str = _PARTICLE_DEFAULTS.resampler
    regulariser: str = _PARTICLE_DEFAULTS.regulariser
    jitter: float = _PARTICLE_DEFAULTS.jitter
    speed_jitter: float = _PARTICLE_DEFAULTS.speed_jitter
    reseed_below: float = _PARTICLE_DEFAULTS.reseed_below
    reseed_from: str = _PARTICLE_DEFAULTS.reseed_from
    predict_particles: int = _PARTICLE_DEFAULTS.predict_particles
    components: tuple[tuple[tuple[str, Any], ...], ...] = ()
    smooth: int = DEFAULT_SMOOTH
    bandwidth: float = DEFAULT_BANDWIDTH

    def component_configs(self) -> list[tuple[float, DensityConfig]]:
        """``(weight, settings)`` of each component of a mixture (the default ones when the
        scenario lists none)."""
        out = []
        for table in self.components or DEFAULT_COMPONENTS:
            keys = dict(table)
            weight = keys.pop("weight", 1.0)
            out.append((weight, replace(self, model=keys.pop("model", "diffusion"),
                                        components=(), **keys)))
        return out

    def particle_model(self) -> ParticleModel:
        """The particle density's settings (validated)."""
        return ParticleModel(**{k: getattr(self, k) for k in PARTICLE_KEYS})

    def __post_init__(self) -> None:
        pair(self.sigma, "density.sigma", lo=0, lo_open=True)
        number(self.dt, "density.dt", lo=0, lo_open=True)
        number(self.sigma0, "density.sigma0", lo=0, lo_open=True)
        number(self.eps_rel, "density.eps_rel", lo=0, lo_open=True, hi=1.0)
        choice(self.boundary, "density.boundary", BOUNDARIES)
        choice(self.hmap_mode, "density.hmap_mode", HMAP_MODES)
        boolean(self.strict, "density.strict")
        if self.last_known is not None:
            pair(self.last_known, "density.last_known")
        registry.check_module(self.module, "density.module")
        if self.model not in DENSITY_MODELS and self.module is None:  # one of your own, by
            from hmapsearch.density.model import registered_models  # name (module: when built)

            choice(self.model, "density.model", (*DENSITY_MODELS, *registered_models()))
        self.particle_model()
        integer(self.smooth, "density.smooth", lo=0, hi=50)
        number(self.bandwidth, "density.bandwidth", lo=0, hi=100.0)
        if len(self.components) > 8:  # hmapsearch.density.mixture.MAX_COMPONENTS
            raise HmapsearchError(f"density.components: at most 8 components, got "
                                  f"{len(self.components)}")
        for i, table in enumerate(self.components):
            _check_component(self, i, table)


def _check_component(d: DensityConfig, i: int, table: Any) -> None:
    """One ``[[density.components]]`` table, its errors naming ``density.components[i]``."""
    name = f"density.components[{i}]"
    if not isinstance(table, (dict, tuple)):
        raise HmapsearchError(f"{name} must be a table, got {table!r}")
    keys = dict(table)
    known = (*COMPONENT_KEYS, *PARTICLE_KEYS)
    for key in keys:
        if key not in known:
            raise HmapsearchError(f"{name}: unknown key {key!r}; known: {', '.join(known)}")
    if "weight" in keys:
        number(keys["weight"], f"{name}.weight", lo=0, lo_open=True)
    choice(keys.get("model", "diffusion"), f"{name}.model", ("diffusion", "particles"))
    rest = {k: v for k, v in keys.items() if k != "weight"}
    try:
        replace(d, components=(), **rest)
    except HmapsearchError as exc:
        raise HmapsearchError(str(exc).replace("density.", f"{name}.", 1)) from None


@dataclass(frozen=True, kw_only=True, slots=True)
class VehiclesConfig:
    """The vehicles and their sensors (SPEC §6).

    Attributes:
        count: Number of vehicles.
        converging: How many of them converge on the mobile target (the nearest to the last
            sighting); the others drive-search for static targets.
        starts: ``[row, col, heading]`` per vehicle (heading 0..7, 45° steps); default the
            four corners, heading toward the centre.
        footprint: Side ``r`` (odd) of the square sensor footprint, in cells.
        pd: Probability of detection of a look at the target.
        pfa: Probability that a look at an empty footprint reports a target (false alarm); a
            false alarm is counted and that look does not lower the density.
        drive_detects_mobile: Whether drive-search vehicles' looks can detect the mobile target
            (the paper: they do not contribute).
        drive_lookahead: Look-ahead ``h`` of the drive-search vehicles' PPP on the prior.
    """

    count: int = 4
    converging: int = 1
    starts: tuple[tuple[int, int, int], ...] | None = None
    footprint: int = 1
    pd: float = 1.0
    pfa: float = 0.0
    drive_detects_mobile: bool = False
    drive_lookahead: int = 3

    def __post_init__(self) -> None:
        integer(self.count, "vehicles.count", lo=1, hi=64)
        integer(self.converging, "vehicles.converging", lo=0, hi=self.count)
        integer(self.footprint, "vehicles.footprint", lo=1, hi=99)
        if self.footprint % 2 == 0:
            raise HmapsearchError(f"vehicles.footprint must be odd, got {self.footprint!r}")
        number(self.pd, "vehicles.pd", lo=0, lo_open=True, hi=1)
        number(self.pfa, "vehicles.pfa", lo=0, hi=1)
        boolean(self.drive_detects_mobile, "vehicles.drive_detects_mobile")
        integer(self.drive_lookahead, "vehicles.drive_lookahead", lo=1, hi=6)
        if self.starts is not None:
            if len(self.starts) != self.count:
                raise HmapsearchError(
                    f"vehicles.starts lists {len(self.starts)} starts for "
                    f"vehicles.count = {self.count}"
                )
            for i, s in enumerate(self.starts):
                if not (isinstance(s, (list, tuple)) and len(s) == 3):
                    raise HmapsearchError(f"vehicles.starts[{i}] must be [row, col, heading], "
                                          f"got {s!r}")
                for k, part in enumerate(("row", "col", "heading")):
                    integer(s[k], f"vehicles.starts[{i}].{part}", lo=0)


@dataclass(frozen=True, kw_only=True, slots=True)
class TargetConfig:
    """The true targets (SPEC §7).

    Attributes:
        speed: Mobile target speed in cells per step (the paper: 1/10 of the UAVs').
        motion: ``road`` (drives along a road, a new road at the junction, never straight
            back) or ``random-heading`` (a uniform heading, a new one whenever the next
            position would leave ``H > 0``); see :mod:`hmapsearch.target`.
        start_radius: On maps without a road network, the radius (cells) of the start disc
            around the last sighting.
        static: World ``(x, y)`` of the true static targets (eq. 10).
        prior: Peaks of the static prior (eq. 9) the drive-search vehicles plan on.
    """

    speed: float = 0.1
    motion: str = "road"
    start_radius: float = 1.0
    static: tuple[tuple[float, float], ...] = ()
    prior: tuple[StaticTarget, ...] = ()

    def __post_init__(self) -> None:
        number(self.speed, "target.speed", lo=0, hi=1.0)
        choice(self.motion, "target.motion", TARGET_MOTIONS)
        number(self.start_radius, "target.start_radius", lo=0, lo_open=True)
        for i, s in enumerate(self.static):
            pair(s, f"target.static[{i}]")


@dataclass(frozen=True, kw_only=True, slots=True)
class PlannerConfig:
    """The planner of the converging vehicles. Its parameters are checked by the planner class
    itself (:mod:`hmapsearch.planners`), once, when the class is known.

    Attributes:
        name: A registered planner (``ppp``, ``greedy``, ``exhaustive-road``,
            ``exhaustive-expanding``, ``lawnmower``, ``random``, or one of your own).
        lookahead: PPP look-ahead ``h`` (1..6; the beam 1..8).
        flat_tol: PPP/greedy: a best score at most this fraction of the map's highest value
            counts as flat, and the vehicle steers toward the highest cell.
        map: PPP/greedy: plan on the ``search`` map of eq. 12 or on the current ``density``.
        time_indexed: PPP/beam: score step ``j`` of a look-ahead path on the map predicted for
            that step (the density model advanced without looks) instead of today's
            (``None``: the planner's default, off for PPP, on for the beam).
        beam_width: The beam's width (``None``: the planner's default).
        module: Your own planners: a module (dotted name) or a ``.py`` file (relative to the
            scenario) imported before the planner is looked up, so that it can register them.
        params: Further keyword arguments of the planner class (``[planner.params]``), for
            planners of your own.
    """

    name: str = "ppp"
    lookahead: int = 3
    flat_tol: float = 1e-9
    map: str = "search"
    time_indexed: bool | None = None
    beam_width: int | None = None
    module: str | None = None
    params: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise HmapsearchError(f"planner.name must be a planner's name, got {self.name!r}")
        registry.check_module(self.module, "planner.module")
        cls = planner_class(self.name)
        if cls is not None:  # a known class's signature must take these parameters (their
            self._bind(cls)  # values are the class's to check, when a planner is built)

    def check(self, base_dir: str = ".", *, load: bool = False) -> None:
        """Build the planner now, so that its class checks the values: a known class, or with
        ``load`` any (``module`` imported first, as :meth:`make` does). The next :meth:`make`
        of an equal configuration hands out this planner: checking first does not build a
        second one."""
        cls = self.planner_class(base_dir) if load else planner_class(self.name)
        key = self._key(base_dir)
        if cls is not None and key not in _CHECKED:
            _CHECKED[key] = self._instantiate(cls)
            while len(_CHECKED) > _CHECKED_MAX:
                del _CHECKED[next(iter(_CHECKED))]

    def planner_class(self, base_dir: str = ".") -> type:
        """The registered class by ``name``, ``module`` imported first unless built-in (it
        runs code: :func:`hmapsearch.planners.registry.allow_code`); builds no planner."""
        if self.module is not None and not is_builtin(self.name):
            import_planners(self.module, base_dir)
        cls = planner_class(self.name)
        if cls is None:
            get_planner(self.name)  # the error that lists the known names
        return cls

    def make(self, base_dir: str = "."):
        """A new planner of :meth:`planner_class`, or the one :meth:`check` built."""
        cls, held = self.planner_class(base_dir), _CHECKED.pop(self._key(base_dir), None)
        return held if type(held) is cls else self._instantiate(cls)

    def _key(self, base_dir: str) -> str:
        return f"{self!r} in {base_dir}"

    def kwargs(self, cls: type) -> dict[str, Any]:
        """Keyword arguments for planner class ``cls``: the fields its signature takes, then
        ``params``."""
        import inspect

        sig = inspect.signature(cls.__init__).parameters
        registry.check_unused_fields(self, sig)
        out = {k: getattr(self, k) for k in ("lookahead", "flat_tol", "map") if k in sig}
        for k in ("time_indexed", "beam_width"):  # unset: the class's default
            if getattr(self, k) is not None and k in sig:
                out[k] = getattr(self, k)
        out.update(dict(self.params))
        return out

    def _instantiate(self, cls: type):
        try:
            return cls(**self.kwargs(cls))
        except HmapsearchError:
            raise
        except (Exception, SystemExit) as exc:  # the class's own refusal, whatever its type
            raise planner_error(cls, self.name, "__init__", exc,
                                after=f" (planner.params {dict(self.params)!r})") from None

    def _bind(self, cls: type) -> None:
        """Refuse parameters the class's signature does not take, without building it."""
        import inspect

        try:
            inspect.signature(cls).bind(**self.kwargs(cls))
        except TypeError as exc:
            raise HmapsearchError(f"planner {self.name!r}: {exc} (planner.params "
                                  f"{dict(self.params)!r})") from None


#: The most steps ``run.snapshots`` may list: each is a density copy kept by ``run`` and a panel
#: of Fig. 3.
MAX_SNAPSHOTS = 1000


def snapshot_count(n: int) -> None:
    """Refuse a ``run.snapshots`` list of more than :data:`MAX_SNAPSHOTS` steps."""
    if n > MAX_SNAPSHOTS:
        raise HmapsearchError(f"run.snapshots lists {n} steps, more than {MAX_SNAPSHOTS}: each is "
                              "a copy of the density that run keeps and a panel of Fig. 3")


@dataclass(frozen=True, kw_only=True, slots=True)
class RunConfig:
    """One trial.

    Attributes:
        max_steps: The horizon: steps on the clock before the trial ends unfound.
        clock: ``arrival`` counts ``T`` from the first arrival of a converging vehicle at the
            last-known position; ``launch`` from step 0; ``reach`` from the first step at
            which the nearest converging vehicle could reach it (its Chebyshev distance, less
            the footprint's half-width and the arrival radius): the same step for every
            planner, and so is the horizon.
        arrival_radius: A converging vehicle has arrived when the last-known cell lies within
            this many cells (Chebyshev) of its footprint.
        stop_on_detection: End the trial at the first detection (``false`` keeps searching,
            for figures; the record still gives the first detection).
        seed: Root seed.
        snapshots: Steps at which ``run`` records the density (Fig. 3).
    """

    max_steps: int = 300
    clock: str = "arrival"
    arrival_radius: int = 1
    stop_on_detection: bool = True
    seed: int = 0
    snapshots: tuple[int, ...] = (20, 40, 60, 80)

    def __post_init__(self) -> None:
        integer(self.max_steps, "run.max_steps", lo=1, hi=10_000_000)
        choice(self.clock, "run.clock", CLOCKS)
        integer(self.arrival_radius, "run.arrival_radius", lo=0, hi=1000)
        boolean(self.stop_on_detection, "run.stop_on_detection")
        integer(self.seed, "run.seed", lo=0)
        snapshot_count(len(self.snapshots))
        for i, s in enumerate(self.snapshots):
            integer(s, f"run.snapshots[{i}]", lo=0)


@dataclass(frozen=True, kw_only=True, slots=True)
class Variant:
    """A named change of the scenario: planner, converging count and dotted-key overrides."""

    name: str
    planner: str | None = None
    converging: int | None = None
    set: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", clean_text(self.name))  # once, for every writer
