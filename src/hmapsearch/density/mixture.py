r"""A multiple-model density (``density.model = "mixture"``): a weighted sum of density
models, each advanced by its own stepper, the weights updated by Bayes from the looks.

A mixture of components ``m_1 .. m_n`` with prior weights ``w_i`` is built as a chain of
two-component nodes, ``(m_1, (m_2, (... m_n)))``: a node's parameters
(``MixtureParams<level>``, fields :data:`PARAM_FIELDS`) hold its first component's
parameters and the rest's (another node's or the last component's), and its compiled
``advance`` and ``predict`` call the generic :func:`hmapsearch.density.model.advance` and
:func:`~hmapsearch.density.model.predict` on both, so that Numba specialises each node on
its components' parameter types (a chain of Bayes updates on two hypotheses is the Bayes
update on all ``n``).

Each step every component takes the step's looks as it does alone. A node's weight ``w`` of
its first component is then updated by Bayes from the probability each side gave to "not
found yet" by the step's looks, :math:`w' = w\,q_a / (w\,q_a + (1 - w)\,q_b)`:

- a particle cloud looks at the particles where they are before they move:
  :math:`q = 1 - P_d \sum_{\text{looked}} p(k)`;
- a diffusion multiplies the looked-at cells of its moved density by ``ε / H`` (eq. 13):
  :math:`q` is the mass the looks left, read from the normalised ``p(k+1)`` as
  :math:`1 / (1 + \sum_{\text{looked}} p(k+1)\,(H / ε - 1))`;
- a node: its own :math:`w\,q_a + (1 - w)\,q_b`.

The mixture's density is ``w p_a + (1 - w) p_b`` (the components' posteriors are normalised,
so this is the posterior of the mixture), smoothed at the top of the chain by ``smooth``
passes of the 3 × 3 binomial kernel (``[1, 2, 1] / 4`` along each axis: variance 1/2 cell²
per axis and pass) kept on ``H > 0`` and renormalised (:func:`smooth`): a kernel density
estimate of the particle components' histograms, which otherwise give the true cell no mass
wherever no particle happens to be (1000 particles on a few hundred cells). The weights'
update reads the components' own densities, not the smoothed one; so do their looks.

With ``bandwidth = b > 0`` each particle component's histogram (and each of its predicted
ones) is read through a kernel whose width follows the cloud: :func:`blur` of variance per
axis ``b · A / N`` cells² (:func:`kde_variance`), ``A`` the cells holding
particles and ``N`` the effective particle count (``1 / Σ w²``; the summary's count for a
prediction). A kernel then spans about ``2π b`` particles wherever the cloud is: a dense
early cloud is left as it is, a cloud thinned over a long road network is widened (the
histogram's noise otherwise leaves the true cell empty in a growing share of trials).

The mixture's search map follows eq. 12 with ``Mv = H``, the looks being in the posterior
already (as for the particles). A component that loses all its mass gets weight 0 and is
not advanced again. At most :data:`MAX_COMPONENTS` components.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit
from numba.core import errors
from numba.extending import overload

from hmapsearch.density import particles as pt
from hmapsearch.density.diffusion import BarrierParams, MultiplyParams
from hmapsearch.density.kde import blur, kde_variance, smooth
from hmapsearch.density.model import (
    DensityModel,
    Stepper,
    advance,
    look_normalise_accumulate,
    predict,
    start_density,
)
from hmapsearch.density.particle_model import ParticleParams
from hmapsearch.density.pfilter import ess

#: The most components a mixture takes (a chain of ``MAX_COMPONENTS - 1`` nodes).
MAX_COMPONENTS = 8
#: A node's parameters: its first component's ``a`` and the rest's ``b``, the prior weight
#: ``wa`` of ``a``, the map ``h``, ``cinv = 1 / c`` (the search map) and ``smooth`` the
#: passes of :func:`smooth` over the node's density (the top node's only; 0 below it),
#: ``bw`` the bandwidth of its particle sides' kernel (:func:`kde_variance`; 0: none).
PARAM_FIELDS = ("a", "b", "wa", "h", "cinv", "smooth", "bw")
#: A node's state: the grid (``buf``, ``cur``, no counters in ``stats``), its components'
#: states ``a`` and ``b``, ``w`` the weight of ``a`` now, ``q`` the node's "not found"
#: probability of the last step's looks, ``alive`` whether each side still has mass,
#: ``msm`` the components' scratch search map, ``kde`` its sides' smoothed densities.
STATE_FIELDS = ("buf", "cur", "stats", "a", "b", "w", "q", "alive", "msm", "kde")
_BEFORE = (ParticleParams,)  # looks on the density before it moves
_AFTER = (MultiplyParams, BarrierParams)  # looks (eq. 13) on the moved density


def looks_before(dp, ds, sensed, nsensed):
    """The "not found" probability of a model that looks before it moves (1 for others)."""
    raise NotImplementedError  # compiled only


def looks_after(dp, ds, sensed, nsensed, before):
    """The "not found" probability of the step just advanced (``before`` from
    :func:`looks_before`)."""
    raise NotImplementedError  # compiled only


def _kind(dp) -> type:
    cls = getattr(dp, "instance_class", None)
    if cls in _BEFORE or cls in _AFTER or cls in NODE_PARAMS:
        return cls
    raise errors.TypingError(f"a mixture component cannot be {dp}: its looks' probability of "
                             "no find is known for the particles and the diffusions")


@overload(looks_before, jit_options={"nogil": True})
def _looks_before(dp, ds, sensed, nsensed):
    if _kind(dp) in _BEFORE:
        def impl(dp, ds, sensed, nsensed):  # pragma: no cover - compiled
            p = ds.buf[ds.cur[0]]
            seen = 0.0
            for q in range(nsensed):
                seen += p[sensed[q, 0], sensed[q, 1]]
            return max(1.0 - dp.pd * seen, 0.0)
        return impl

    def one(dp, ds, sensed, nsensed):  # pragma: no cover - compiled
        return 1.0
    return one


@overload(looks_after, jit_options={"nogil": True})
def _looks_after(dp, ds, sensed, nsensed, before):
    kind = _kind(dp)
    if kind in _AFTER:
        def impl(dp, ds, sensed, nsensed, before):  # pragma: no cover - compiled
            p = ds.buf[ds.cur[0]]
            s = 1.0
            for q in range(nsensed):
                i, j = sensed[q, 0], sensed[q, 1]
                hv = dp.h[i, j]
                if hv > dp.eps:
                    s += p[i, j] * (hv / dp.eps - 1.0)
            return 1.0 / s
        return impl
    if kind in NODE_PARAMS:
        def node(dp, ds, sensed, nsensed, before):  # pragma: no cover - compiled
            return ds.q[0]
        return node

    def same(dp, ds, sensed, nsensed, before):  # pragma: no cover - compiled
        return before
    return same


@njit(cache=True, nogil=True)
def _blend(w, pa, pb, out):  # pragma: no cover - compiled
    """``out = w pa + (1 - w) pb``; one side only when the other has weight 0."""
    ny, nx = out.shape
    if w == 1.0:
        out[:] = pa
    elif w == 0.0:
        out[:] = pb
    else:
        for i in range(ny):
            for j in range(nx):
                out[i, j] = w * pa[i, j] + (1.0 - w) * pb[i, j]


def side_density(dp, ds, bw, h, out):
    """A side's density as the node blends it: a particle cloud's through its kernel (into
    ``out``), any other's as it is."""
    raise NotImplementedError  # compiled only


def smooth_predicted(dp, ds, bw, h, out, horizon):
    """A side's predicted densities ``out[:horizon]`` through its kernel (particles only)."""
    raise NotImplementedError  # compiled only


@overload(side_density, jit_options={"nogil": True})
def _side_density(dp, ds, bw, h, out):
    if _kind(dp) in _BEFORE:
        def impl(dp, ds, bw, h, out):  # pragma: no cover - compiled
            p = ds.buf[ds.cur[0]]
            var = kde_variance(p, ess(ds.weights), bw)
            if var < 0.25:  # no binomial pass
                return p
            out[:] = p
            blur(out, h, var)
            return out
        return impl

    def same(dp, ds, bw, h, out):  # pragma: no cover - compiled
        return ds.buf[ds.cur[0]]
    return same


@overload(smooth_predicted, jit_options={"nogil": True})
def _smooth_predicted(dp, ds, bw, h, out, horizon):
    if _kind(dp) in _BEFORE:
        def impl(dp, ds, bw, h, out, horizon):  # pragma: no cover - compiled
            m = int(dp.pparams[pt.P_PREDICT_N])
            neff = float(m) if 0 < m < ds.weights.shape[0] else ess(ds.weights)
            for k in range(horizon):
                blur(out[k], h, kde_variance(out[k], neff, bw))
        return impl

    def none(dp, ds, bw, h, out, horizon):  # pragma: no cover - compiled
        return
    return none


def _node(level: int):
    """The parameter and state classes and the stepper of the nodes at ``level`` of the chain.

    Each level has functions of its own (a node's ``advance`` calls the next level's through
    the generic :func:`~hmapsearch.density.model.advance`): a compiled function that called
    itself with other argument types would be a type recursion, which Numba's cache does not
    link. Each level's functions are cached (one cache index per function, an entry per
    level's parameter types), so a process that runs a mixture compiled before loads it.
    """
    params = namedtuple(f"MixtureParams{level}", PARAM_FIELDS)
    state = namedtuple(f"MixtureState{level}", STATE_FIELDS)
    for cls in (params, state):
        cls.__module__ = __name__
        globals()[cls.__name__] = cls

    @njit(cache=True, nogil=True)
    def start(dp, p0, rng):  # pragma: no cover - compiled
        """Both sides started from ``p0`` (``a`` first, then ``b``: their draws in that
        order)."""
        ny, nx = p0.shape
        a = start_density(dp.a, p0, rng)
        b = start_density(dp.b, p0, rng)
        ds = state(np.zeros((2, ny, nx)), np.zeros(1, dtype=np.int64),
                   np.zeros(0, dtype=np.int64), a, b, np.full(1, dp.wa), np.ones(1),
                   np.ones(2, dtype=np.bool_), np.zeros((ny, nx)), np.zeros((2, ny, nx)))
        _blend(dp.wa, side_density(dp.a, a, dp.bw, dp.h, ds.kde[0]),
               side_density(dp.b, b, dp.bw, dp.h, ds.kde[1]), ds.buf[0])
        smooth(ds.buf[0], dp.h, dp.smooth)
        return ds

    @njit(cache=True, nogil=True)
    def step(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
        """Each live side's step, the Bayes update of the weight, the blend and eq. 12."""
        qa = 0.0
        qb = 0.0
        if ds.alive[0]:
            pre = looks_before(dp.a, ds.a, sensed, nsensed)
            ds.alive[0] = advance(dp.a, ds.a, sensed, nsensed, ds.msm, rng)
            if ds.alive[0]:
                qa = looks_after(dp.a, ds.a, sensed, nsensed, pre)
        if ds.alive[1]:
            pre = looks_before(dp.b, ds.b, sensed, nsensed)
            ds.alive[1] = advance(dp.b, ds.b, sensed, nsensed, ds.msm, rng)
            if ds.alive[1]:
                qb = looks_after(dp.b, ds.b, sensed, nsensed, pre)
        return _update(dp, ds, qa, qb, sensed, nsensed, msm)

    @njit(cache=True, nogil=True)
    def ahead(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
        """Each side's prediction (those of weight > 0), blended with the weight now."""
        w = ds.w[0]
        if w > 0.0:
            predict(dp.a, ds.a, horizon, out, rng)
            smooth_predicted(dp.a, ds.a, dp.bw, dp.h, out, horizon)
        if w < 1.0:
            tmp = np.empty((horizon, out.shape[1], out.shape[2]))
            predict(dp.b, ds.b, horizon, tmp, rng)
            smooth_predicted(dp.b, ds.b, dp.bw, dp.h, tmp, horizon)
            for k in range(horizon):
                _blend(w, out[k], tmp[k], out[k])
        for k in range(horizon):
            smooth(out[k], dp.h, dp.smooth)

    return params, state, Stepper(start, step, ahead)


@njit(cache=True, nogil=True)
def _update(dp, ds, qa, qb, sensed, nsensed, msm):  # pragma: no cover - compiled
    """The Bayes update of a node's weight from its sides' "not found" probabilities, the
    blend into the node's other buffer and eq. 12 (``Mv = H``). False when no mass is left."""
    w = ds.w[0]
    za = w * qa
    z = za + (1.0 - w) * qb
    ds.q[0] = z
    if not z > 0.0:
        return False
    w = za / z
    ds.w[0] = w
    cur = 1 - ds.cur[0]
    ds.cur[0] = cur
    pa = side_density(dp.a, ds.a, dp.bw, dp.h, ds.kde[0]) if w > 0.0 else ds.a.buf[ds.a.cur[0]]
    pb = side_density(dp.b, ds.b, dp.bw, dp.h, ds.kde[1]) if w < 1.0 else ds.b.buf[ds.b.cur[0]]
    _blend(w, pa, pb, ds.buf[cur])
    smooth(ds.buf[cur], dp.h, dp.smooth)
    return look_normalise_accumulate(ds.buf[cur], 1.0, dp.h, np.inf, dp.cinv, sensed, nsensed,
                                     msm)


_LEVELS = [_node(level) for level in range(MAX_COMPONENTS - 1)]
NODE_PARAMS = tuple(p for p, _, _ in _LEVELS)
NODE_STATES = tuple(s for _, s, _ in _LEVELS)


class Mixture(DensityModel):
    """A weighted sum of density models (see the module docstring).

    Args:
        components: The component models.
        weights: Their prior weights (at least 0, not all 0; normalised here). A component
            of weight 0 keeps weight 0: the mixture is then the others'.
        smooth: Passes of :func:`smooth` over the mixture's density and its predictions
            (0: the blend as it is; a one-component mixture is its component, unsmoothed).
        bandwidth: The particle components' kernel (:func:`kde_variance`; 0: their histograms
            as they are).
    """

    name = "mixture"

    def __init__(self, components, weights, smooth: int = 0, bandwidth: float = 0.0) -> None:
        from hmapsearch.errors import HmapsearchError

        self.components = tuple(components)
        w = np.asarray(weights, dtype=np.float64)
        n = len(self.components)
        if not 0 < n <= MAX_COMPONENTS or w.shape != (n,) or not (
                np.all(np.isfinite(w)) and np.all(w >= 0) and w.max() > 0):
            raise HmapsearchError(f"a mixture needs 1 to {MAX_COMPONENTS} components with "
                                  f"weights >= 0, not all 0, got {list(w)!r}")
        if w.max() > np.finfo(np.float64).max / n:  # near the largest float: the sum would
            # overflow; scaled down first
            w = w / w.max()
        self.weights = w / w.sum()
        if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 0:
            raise HmapsearchError(f"a mixture's smooth must be an integer >= 0, got {smooth!r}")
        self.smooth = int(smooth)
        if isinstance(bandwidth, bool) or not isinstance(bandwidth, (int, float, np.number)) \
                or not 0.0 <= float(bandwidth) < np.inf:
            raise HmapsearchError(f"a mixture's bandwidth must be a number >= 0, got "
                                  f"{bandwidth!r}")
        self.bandwidth = float(bandwidth)

    def params(self, h, **context):
        """A chain of nodes over the components' own parameters (one component: its own)."""
        h = np.ascontiguousarray(h, dtype=np.float64)
        parts = [m.bundle(h, **context) for m in self.components]
        dp = parts[-1]
        rest = self.weights[-1]
        for i in range(len(parts) - 2, -1, -1):
            rest += self.weights[i]
            wa = float(self.weights[i] / rest) if rest > 0 else 1.0
            dp = NODE_PARAMS[i](parts[i], dp, wa, h, 1.0 / float(context["c"]),
                                np.int64(self.smooth if i == 0 else 0),
                                np.float64(self.bandwidth))
        return dp

    def bundle(self, h, **context):
        from hmapsearch.density.model import register_stepper

        dp = self.params(h, **context)
        for params, _, stepper in _LEVELS[:len(self.components) - 1]:
            register_stepper(params, stepper)
        return dp

    def stepper(self) -> Stepper:
        if len(self.components) == 1:
            return self.components[0].stepper()
        return _LEVELS[0][2]

    def component_weights(self, ds) -> np.ndarray:
        """The components' weights now, from a trial's state (the priors' order)."""
        out = []
        rest = 1.0
        while isinstance(ds, NODE_STATES):
            w = float(ds.w[0])
            out.append(rest * w)
            rest *= 1.0 - w
            ds = ds.b
        out.append(rest)
        return np.array(out)

    def labels(self) -> tuple[str, ...]:
        """A short name per component (the priors' order): ``road particles``,
        ``random-heading particles``, ``barrier`` ..."""
        out = []
        for m in self.components:
            settings = getattr(m, "settings", None)
            out.append(f"{settings.motion} particles" if settings is not None else m.name)
        return tuple(out)

    def cloud(self, ds):
        """The first particle component's cloud (``None`` if none has one)."""
        node = ds
        for m in self.components:
            sub = node.a if isinstance(node, NODE_STATES) else node
            got = m.cloud(sub)
            if got is not None:
                return got
            if not isinstance(node, NODE_STATES):
                break
            node = node.b
        return None

    def __repr__(self) -> str:
        return (f"Mixture({list(self.components)!r}, weights={list(self.weights)!r}, "
                f"smooth={self.smooth}, bandwidth={self.bandwidth})")
