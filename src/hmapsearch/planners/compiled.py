"""The compiled-planner seam: a planner that runs inside the compiled trial loop brings its
kernel and its own typed parameters.

A planner class declares ``compiled = PlannerKernel(start, plan)`` (two compiled functions)
and gives :meth:`hmapsearch.planners.Planner.kernel_params`, a named tuple of a class of its
own. The trial loop calls the generic :func:`start_planner` and :func:`plan`; each resolves,
when the loop is compiled, to the kernel of the planner whose parameter class it is given,
so the loop is compiled once per planner and no planner reads another's parameters.

The kernel's functions (``kp`` the planner's parameters, ``P`` the trial's bundles,
:class:`hmapsearch.sim.setup.TrialParams`, ``S`` its state,
:class:`hmapsearch.sim.steps.TrialState`):

- ``start(kp, P) -> ks``: the planner's own state for a trial (scratch it keeps between
  steps; :func:`no_state` when it keeps none).
- ``plan(kp, ks, P, S, rng, out)``: one turn ``-3..3`` per vehicle of
  ``P.planner.conv_idx`` into ``out``, admissible (no move off the map). It reads the trial
  state (``S.pos``, ``S.head``, the density ``S.ds.buf[S.ds.cur[0]]``, the search map
  ``S.msm``, the ``P.planner.npred`` predicted densities ``S.ahead``, which it may overwrite)
  and may use ``S.blocked``, ``S.seen`` and ``S.stamp`` as stamped scratch
  (:func:`hmapsearch.planners.kernels.plan_lookahead`); ``rng`` is the trial's
  sensor/planner stream.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit
from numba.extending import overload

from hmapsearch.common import jitcache
from hmapsearch.planners import kernels as pk
from hmapsearch.planners.base import PlannerKernel

_KERNELS: dict[type, PlannerKernel] = {}


def register_kernel(params_class: type, kernel: PlannerKernel) -> None:
    """Make ``kernel`` the one the generic functions call for parameters of
    ``params_class`` (the trial's bundles do it).

    Raises:
        TypeError: ``params_class`` is no named tuple class, or is another kernel's already.
    """
    if not (isinstance(params_class, type) and issubclass(params_class, tuple)
            and hasattr(params_class, "_fields")):
        raise TypeError(f"a compiled planner's parameters must be a named tuple of its own, got "
                        f"{params_class.__name__}")
    if not isinstance(kernel, PlannerKernel):
        raise TypeError(f"a planner's compiled form must be a PlannerKernel, got {kernel!r}")
    if _KERNELS.setdefault(params_class, kernel) != kernel:
        raise TypeError(f"parameters {params_class.__name__} belong to another planner's kernel "
                        "already; give each compiled planner a parameter class of its own")


def kernel_of(params_class: type) -> PlannerKernel:
    """The kernel registered for ``params_class``.

    Raises:
        TypeError: none is.
    """
    try:
        return _KERNELS[params_class]
    except KeyError:
        raise TypeError(f"no compiled planner takes parameters {params_class.__name__}") from None


def _kernel_for(kp_type) -> PlannerKernel:
    from numba.core import errors

    cls = getattr(kp_type, "instance_class", None)
    if cls not in _KERNELS:
        raise errors.TypingError(f"no compiled planner takes parameters {kp_type}")
    return _KERNELS[cls]


def start_planner(kp, P):
    """The planner's state for a trial (its kernel's ``start``)."""
    return kernel_of(type(kp)).start(kp, P)


def plan(kp, ks, P, S, rng, out):
    """The converging vehicles' turns into ``out`` (the kernel's ``plan``)."""
    kernel_of(type(kp)).plan(kp, ks, P, S, rng, out)


@overload(start_planner, jit_options={"nogil": True})
def _start_planner(kp, P):
    fn = _kernel_for(kp).start

    def impl(kp, P):  # pragma: no cover - compiled
        return fn(kp, P)

    return impl


@overload(plan, jit_options={"nogil": True})
def _plan(kp, ks, P, S, rng, out):
    fn = _kernel_for(kp).plan

    def impl(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
        fn(kp, ks, P, S, rng, out)

    return impl


@njit(cache=True, nogil=True)
def no_state(kp, P):  # pragma: no cover - compiled
    """The ``start`` of a planner that keeps no state of its own."""
    return ()


@njit(cache=True, nogil=True)
def _no_plan(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
    """The converging vehicles are planned in Python (never called in the compiled loop)."""


#: The parameters of a trial whose converging vehicles are planned in Python.
PythonPlanned = namedtuple("PythonPlanned", [])
register_kernel(PythonPlanned, PlannerKernel(no_state, _no_plan))


# ---------------------------------------------------------------------------- the built-ins
#: PPP and greedy (:func:`hmapsearch.planners.kernels.plan_lookahead`): the map planned on
#: (0 the search map, 1 the density), the look-ahead, the flat threshold, whether later
#: vehicles avoid earlier ones' paths, and the map ``h`` and ``1 / c`` (eq. 12's search map
#: advanced on the predictions).
LookaheadParams = namedtuple("LookaheadParams", ["plan_map", "lookahead", "flat_tol",
                                                 "share_future", "h", "cinv"])
#: The beam (:func:`hmapsearch.planners.kernels.plan_beam`): as :data:`LookaheadParams`, and
#: the beam's width.
BeamParams = namedtuple("BeamParams", ["plan_map", "lookahead", "beam_width", "flat_tol",
                                       "share_future", "h", "cinv"])
#: The random floor (:func:`hmapsearch.planners.kernels.plan_random`): nothing.
RandomParams = namedtuple("RandomParams", [])
#: The goal followers (:func:`hmapsearch.planners.kernels.plan_goals`): vehicle ``v``'s goals
#: are ``goals[offsets[v]:offsets[v + 1]]``.
GoalParams = namedtuple("GoalParams", ["goals", "offsets"])
#: A goal follower's state: each vehicle's place in its list and what it has sensed itself.
GoalState = namedtuple("GoalState", ["cursor", "own_seen"])


@njit(cache=True, nogil=True, inline="always")
def _maps(kp, P, S):  # pragma: no cover - compiled
    """Today's map (search map or density) and the maps ahead: on the search map, eq. 12
    advanced on the predicted densities, in place."""
    m = S.msm if kp.plan_map == 0 else S.ds.buf[S.ds.cur[0]]
    n = P.planner.npred
    if n > 0 and kp.plan_map == 0:
        pk.search_ahead(S.msm, kp.h, kp.cinv, S.ahead, n, S.ahead)
    return m


@njit(cache=True, nogil=True)
def plan_lookahead(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
    m = _maps(kp, P, S)
    pk.plan_lookahead(m, S.ahead, S.pos, S.head, P.planner.conv_idx, kp.lookahead, P.sensing.r,
                      kp.flat_tol, kp.share_future, S.blocked, S.seen, S.stamp, out)


@njit(cache=True, nogil=True)
def plan_beam(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
    m = _maps(kp, P, S)
    pk.plan_beam(m, S.ahead, S.pos, S.head, P.planner.conv_idx, kp.lookahead, kp.beam_width,
                 P.sensing.r, kp.flat_tol, kp.share_future, S.blocked, S.stamp, out)


@njit(cache=True, nogil=True)
def plan_random(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
    ny, nx = S.mp.shape
    pk.plan_random(S.pos, S.head, P.planner.conv_idx, ny, nx, rng, out)


@njit(cache=True, nogil=True)
def start_goals(kp, P):  # pragma: no cover - compiled
    ny, nx = P.start.p0.shape
    m = P.start.pos.shape[0]
    return GoalState(kp.offsets[:-1].copy(), np.zeros((m, ny, nx), dtype=np.bool_))


@njit(cache=True, nogil=True)
def plan_goals(kp, ks, P, S, rng, out):  # pragma: no cover - compiled
    ny, nx = S.mp.shape
    pk.plan_goals(S.pos, S.head, P.planner.conv_idx, kp.goals, kp.offsets, ks.cursor,
                  ks.own_seen, P.sensing.r, ny, nx, out)


LOOKAHEAD = PlannerKernel(no_state, plan_lookahead)
BEAM = PlannerKernel(no_state, plan_beam)
RANDOM = PlannerKernel(no_state, plan_random)
GOALS = PlannerKernel(start_goals, plan_goals)


jitcache.package_only(globals())  # a model or planner of the user's is compiled, not cached
