r"""The density-model seam: how a trial advances the target density, one step at a time.

A density model is a :class:`DensityModel` subclass that brings its own compiled stepper
(:meth:`DensityModel.stepper`, a :class:`Stepper` of three compiled functions) and its own
parameter tuple (:meth:`DensityModel.params`, a named tuple of its own class). The trial loop
calls the generic :func:`start_density`, :func:`advance` and :func:`predict`; each resolves,
when the loop is compiled, to the stepper of the model whose parameter class it is given, so
the loop is compiled once per model and no model reads another's parameters.

The stepper's functions (all compiled; ``dp`` the model's parameters, ``ds`` its state):

- ``start(dp, p0, rng) -> ds``: a trial's fresh state from the initial density ``p0``. A
  state is a named tuple of the model's own with at least ``buf`` (``(2, ny, nx)``, the
  current density is ``buf[cur[0]]``, the other buffer scratch that ``advance`` and
  ``predict`` may overwrite), ``cur`` (``(1,)`` int64) and ``stats`` (int64 counters: slots
  :data:`RESAMPLES` and :data:`RESEEDS`, if it has them, go into the trial's record).
  :func:`grid_state` is the state of a model that keeps only the grid, and
  :func:`grid_stepper` makes such a model's whole stepper from its move.
- ``advance(dp, ds, sensed, nsensed, msm, rng) -> bool``: one step. Every model does the same
  three things: it moves the density one vehicle step forward (its own motion model); applies
  the step's looks ``sensed[:nsensed]`` (the ``(row, col)`` cells looked at without a find):
  they are multiplied by ``min(ε, H) / H`` (eq. 13's ``Mv(k)``); normalises, and updates the
  mobile-target search map ``msm`` by eq. 12,
  :math:`M \leftarrow M \odot M_s + \tfrac1c\, p(k+1) \odot M_v(k)`. The last two are
  :func:`look_normalise_accumulate`, shared by every model. Returns False when no mass is
  left. ``rng`` is the trial's sensor/planner stream, for models that draw.
- ``predict(dp, ds, horizon, out, rng)``: the densities predicted ``1 .. horizon`` steps
  ahead *without looks*, normalised, into ``out[j - 1]``; the model's state stays as it is
  (only scratch is written). Planners that score a path step by step on the future
  (time-indexed PPP, the beam) read them, at most once per step.

The models of the paper's diffusion are
:class:`~hmapsearch.density.diffusion.MultiplyDiffusion` (FTCS, then eq. 7's ``p ⊙ H``) and
:class:`~hmapsearch.density.diffusion.BarrierDiffusion` (the mass-conserving walk);
:class:`~hmapsearch.density.particle_model.ParticleCloud` is a cloud of hypothetical targets
that move by the true target's motion models
(:mod:`hmapsearch.density.particles`). The particles do the first two things the other way
round and on the weights, not on the grid: the step's looks first lower the weight of every
particle in a looked-at cell by ``1 - Pd`` (then re-seed / resample as
:func:`hmapsearch.density.particles.update` does), then the particles move one step and are
binned into ``buf[cur]``. The looks are not applied a second time to the binned density (no
eq. 13 factor ``min(ε, H) / H``): for the particles eq. 12 reads
:math:`M \leftarrow M \odot M_s + \tfrac1c\, p(k+1) \odot H`, the looked-at cells reset
(``Ms = 0``) and then gathering the binned density like every other cell, the look's negative
information being in ``p(k+1)`` already.

A new model is one subclass: its parameter class, its three compiled functions, ``params``
and ``stepper``; the trial loop, the engines and the environment take it as it is. A model
made of other models (a mixture) keeps their parameters (built with
:meth:`DensityModel.bundle`) and states in its own, and calls the generic functions on them.
"""

from __future__ import annotations

from collections import namedtuple
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from numba import njit
from numba.core.dispatcher import Dispatcher
from numba.extending import overload

from hmapsearch.common import jitcache

#: The slots of a state's ``stats`` that a trial's record reports (resamplings and re-seeds;
#: a model with fewer counters reports none).
RESAMPLES = 1
RESEEDS = 2

#: A model's compiled functions (see the module docstring).
Stepper = namedtuple("Stepper", ["start", "advance", "predict"])

_STEPPERS: dict[type, Stepper] = {}
_NAMED: dict[str, type[DensityModel]] = {}
_GRID_STEPPERS: dict[Any, Stepper] = {}  # by move: see grid_stepper


def registered_models() -> MappingProxyType[str, type[DensityModel]]:
    """The density models registered by name (``class M(DensityModel, name=...)``;
    read-only)."""
    return MappingProxyType(_NAMED)


def _is_named_tuple_class(cls: Any) -> bool:
    return isinstance(cls, type) and issubclass(cls, tuple) and hasattr(cls, "_fields")


def register_stepper(params_class: type, stepper: Stepper) -> None:
    """Make ``stepper`` the one the generic functions call for parameters of
    ``params_class`` (done by :meth:`DensityModel.bundle`).

    Raises:
        TypeError: ``params_class`` is no named tuple class, or is another stepper's already.
    """
    if not _is_named_tuple_class(params_class):
        raise TypeError(f"a density model's parameters must be a named tuple of its own, got "
                        f"{params_class.__name__}")
    if not isinstance(stepper, Stepper):
        raise TypeError(f"a density model's stepper must be a Stepper, got {stepper!r}")
    old = _STEPPERS.setdefault(params_class, stepper)
    if old != stepper:
        raise TypeError(f"parameters {params_class.__name__} belong to another density model's "
                        "stepper already; give each model a parameter class of its own")


def stepper_of(params_class: type) -> Stepper:
    """The stepper registered for ``params_class``.

    Raises:
        TypeError: none is (build parameters with :meth:`DensityModel.bundle`).
    """
    try:
        return _STEPPERS[params_class]
    except KeyError:
        raise TypeError(f"no density model's stepper takes parameters "
                        f"{params_class.__name__}: build them with DensityModel.bundle") from None


def _stepper_for(dp_type) -> Stepper:
    """The stepper of a compiled parameter type (a Numba named tuple type)."""
    from numba.core import errors

    cls = getattr(dp_type, "instance_class", None)
    if cls not in _STEPPERS:
        raise errors.TypingError(f"no density model's stepper takes parameters {dp_type}")
    return _STEPPERS[cls]


def start_density(dp, p0, rng):
    """A trial's fresh state for the model of ``dp`` (its stepper's ``start``)."""
    return stepper_of(type(dp)).start(dp, p0, rng)


def advance(dp, ds, sensed, nsensed, msm, rng):
    """One step of the model of ``dp`` (its stepper's ``advance``). Returns False when no mass
    is left."""
    return stepper_of(type(dp)).advance(dp, ds, sensed, nsensed, msm, rng)


def predict(dp, ds, horizon, out, rng):
    """The densities ``1 .. horizon`` steps ahead of ``ds`` without looks into ``out`` (the
    stepper's ``predict``)."""
    stepper_of(type(dp)).predict(dp, ds, horizon, out, rng)


@overload(start_density, jit_options={"nogil": True})
def _start_density(dp, p0, rng):
    fn = _stepper_for(dp).start

    def impl(dp, p0, rng):  # pragma: no cover - compiled
        return fn(dp, p0, rng)

    return impl


@overload(advance, jit_options={"nogil": True})
def _advance(dp, ds, sensed, nsensed, msm, rng):
    fn = _stepper_for(dp).advance

    def impl(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
        return fn(dp, ds, sensed, nsensed, msm, rng)

    return impl


@overload(predict, jit_options={"nogil": True})
def _predict(dp, ds, horizon, out, rng):
    fn = _stepper_for(dp).predict

    def impl(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
        fn(dp, ds, horizon, out, rng)

    return impl


#: The state of a model that keeps only the grid (:func:`grid_state`).
GridState = namedtuple("GridState", ["buf", "cur", "stats"])


@njit(cache=True, nogil=True)
def grid_state(p0):  # pragma: no cover - compiled
    """A fresh :class:`GridState` holding a copy of ``p0`` (no counters)."""
    ny, nx = p0.shape
    buf = np.empty((2, ny, nx))
    for i in range(ny):
        for j in range(nx):
            buf[0, i, j] = p0[i, j]
    return GridState(buf, np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64))


@njit(cache=True, nogil=True)
def start_grid(dp, p0, rng):  # pragma: no cover - compiled
    """The ``start`` of a model that keeps only the grid: :func:`grid_state` (no draw)."""
    return grid_state(p0)


def grid_stepper(move) -> Stepper:
    """The :class:`Stepper` of a model that keeps only the grid and moves it by ``move``, a
    compiled ``move(dp, src, out)`` that writes the moved density of ``src`` into ``out`` and
    returns its total mass: :func:`start_grid`; an ``advance`` that moves the grid into the
    other buffer and then applies the looks (:func:`look_normalise_accumulate`, with the
    parameters' ``h``, ``eps`` and ``cinv``); a ``predict`` that moves it ``1 .. horizon``
    steps without looks, each normalised. A model of your own then needs only ``move`` and its
    parameters (compiled once per process: closures are not cached). The same ``move`` gives
    the same stepper, so that :meth:`DensityModel.stepper` may call this each time."""
    if move in _GRID_STEPPERS:
        return _GRID_STEPPERS[move]

    @njit(nogil=True)
    def advance_grid(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
        cur = ds.cur[0]
        total = move(dp, ds.buf[cur], ds.buf[1 - cur])
        ds.cur[0] = 1 - cur
        return look_normalise_accumulate(ds.buf[1 - cur], total, dp.h, dp.eps, dp.cinv,
                                         sensed, nsensed, msm)

    @njit(nogil=True)
    def predict_grid(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
        for k in range(horizon):
            out[k] /= move(dp, ds.buf[ds.cur[0]] if k == 0 else out[k - 1], out[k])

    return _GRID_STEPPERS.setdefault(move, Stepper(start_grid, advance_grid, predict_grid))


@njit(cache=True, nogil=True)
def look_normalise_accumulate(p, total, h, eps, cinv, sensed, nsensed, msm
                              ):  # pragma: no cover - compiled
    """The looks, normalising and the search map of every model: eqs. 13 and 12.

    ``total`` is the mass of ``p`` before the looks. Returns False when no mass is left.
    ``Ms`` is 0 on the cells looked at without a find and 1 elsewhere, so a look resets a cell
    of ``msm``, which then gathers density again step by step (PPP's *past*).
    """
    for q in range(nsensed):
        i, j = sensed[q, 0], sensed[q, 1]
        hv = h[i, j]
        if hv > eps:  # Mv = min(ε, H) on the cells looked at (eq. 13)
            old = p[i, j]
            p[i, j] = old * (eps / hv)
            total -= old - p[i, j]
    if not total > 0.0:
        return False
    inv = 1.0 / total
    ny, nx = p.shape
    for i in range(ny):
        pr = p[i]
        hr = h[i]
        mr = msm[i]
        for j in range(nx):
            v = pr[j] * inv
            pr[j] = v
            mr[j] += v * hr[j] * cinv
    for q in range(nsensed):
        i, j = sensed[q, 0], sensed[q, 1]
        msm[i, j] = p[i, j] * min(eps, h[i, j]) * cinv
    return True


class DensityModel:
    """A density model as the trial sees it: its parameters and its compiled stepper.

    A subclass gives :meth:`params` (a named tuple of a class of its own) and
    :meth:`stepper`; everything else (the trial loop, both engines, the environment,
    :func:`hmapsearch.experiments.checks.check_propagator`) takes it as it is. A subclass that gives
    ``name=`` is registered by that name, and a scenario's ``density.model = "<name>"`` runs
    it (built with no arguments)::

        class Spread(DensityModel, name="spread"):
            ...

    Attributes:
        name: The model's name (``density.hmap_mode`` for the diffusions).
    """

    name: ClassVar[str] = ""

    def __init_subclass__(cls, name: str | None = None, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if name is not None:
            if name in _NAMED:
                raise ValueError(f"a density model named {name!r} is registered already")
            cls.name = name
            _NAMED[name] = cls

    def params(self, h: np.ndarray, *, cx: float, cy: float, nsub: int, absorbing: bool,
               eps: float, c: float, pd: float = 1.0, p0: np.ndarray | None = None) -> tuple:
        """The compiled parameters for map ``h``, an FTCS step plan, the ε of eq. 13, the
        normaliser ``c``, the sensors' ``pd`` and the initial density ``p0``; a model reads
        what it needs."""
        raise NotImplementedError

    def stepper(self) -> Stepper:
        """The model's compiled ``start``, ``advance`` and ``predict``."""
        raise NotImplementedError

    def bundle(self, h: np.ndarray, **context) -> tuple:
        """:meth:`params`, its class registered with :meth:`stepper` (so that the trial's
        compiled loop finds the stepper): what a trial's bundles hold."""
        from hmapsearch.common.usercode import model_error, model_method

        dp = model_method(self, "params", h, **context)
        if not _is_named_tuple_class(type(dp)):
            raise model_error(self, "params", returned=dp, why="a density model's parameters "
                              "must be a named tuple of its own")
        stepper = model_method(self, "stepper")
        if not isinstance(stepper, Stepper):
            raise model_error(self, "stepper", returned=stepper, why="a density model's "
                              "stepper must be a Stepper (its compiled start, advance, predict)")
        plain = [f for f, fn in zip(Stepper._fields, stepper, strict=True)
                 if not isinstance(fn, Dispatcher)]
        if plain:  # the trial loop is compiled: it cannot call them
            raise model_error(self, "stepper", returned=stepper, why=f"its {', '.join(plain)} "
                              "must be compiled (numba.njit): the trial loop calls them")
        try:
            register_stepper(type(dp), stepper)
        except TypeError as exc:  # a parameter class that another model's stepper has
            raise model_error(self, "params", exc) from None
        return dp

    def cloud(self, ds) -> tuple[np.ndarray, np.ndarray] | None:
        """A trial state's particles ``(positions, weights)`` (copies), or ``None`` for a
        model that keeps none (see :attr:`hmapsearch.sim.Trial.particles`)."""
        return None

    def start(self, dp: tuple, p: np.ndarray, rng: np.random.Generator | None = None):
        """A fresh state from ``p`` (the stepper's ``start``; a cloud is drawn with ``rng``)."""
        return self._compiled("start", dp, np.ascontiguousarray(p, dtype=np.float64),
                              np.random.default_rng(0) if rng is None else rng)

    def _compiled(self, part: str, *args):
        """The stepper's ``part`` called with ``args``; what it raises of a model of the user's
        own, one line (:func:`~hmapsearch.common.usercode.own_model_raised`)."""
        from hmapsearch.common.usercode import own_model_raised

        try:
            return getattr(self.stepper(), part)(*args)
        except Exception as exc:
            own_model_raised(self, exc)
            raise

    def step(self, dp: tuple, p: np.ndarray, sensed: np.ndarray | None = None,
             search_map: np.ndarray | None = None,
             rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One step from ``p`` outside a trial: ``(p(k+1), search map)`` (inputs unchanged).

        Raises:
            ZeroMassError: no mass is left.
        """
        from hmapsearch.errors import ZeroMassError

        rng = np.random.default_rng(0) if rng is None else rng
        ds = self.start(dp, p, rng)
        looks = np.zeros((0, 2), np.int64) if sensed is None else np.asarray(sensed, np.int64)
        msm = (np.zeros_like(ds.buf[0]) if search_map is None
               else np.array(search_map, dtype=np.float64))
        if not self._compiled("advance", dp, ds, looks.reshape(-1, 2), looks.size // 2, msm,
                              rng):
            raise ZeroMassError("the density lost all its mass on hospitable cells")
        return ds.buf[ds.cur[0]].copy(), msm

    def predict(self, dp: tuple, p: np.ndarray, horizon: int,
                rng: np.random.Generator | None = None) -> np.ndarray:
        """``(horizon, ny, nx)``: the densities predicted ``1 .. horizon`` steps ahead of
        ``p`` without looks (the stepper's ``predict`` outside a trial; ``p`` unchanged)."""
        rng = np.random.default_rng(0) if rng is None else rng
        ds = self.start(dp, p, rng)
        out = np.empty((int(horizon), *ds.buf.shape[1:]))
        self._compiled("predict", dp, ds, int(horizon), out, rng)
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


jitcache.package_only(globals())  # a model or planner of the user's is compiled, not cached
