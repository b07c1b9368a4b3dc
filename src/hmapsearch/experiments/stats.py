r"""Paired comparisons of two variants that met the same targets.

Trial ``i`` of every variant of a scenario uses the same seed (:func:`hmapsearch.sim.trial_seed`),
so the target moves alike in both: a comparison trial by trial is fairer and sharper than one
of two independent summaries. For variants ``a`` and ``b`` over the trials both ran:

- found / not found, the exact McNemar test: of the discordant trials, ``b`` found by ``a``
  only and ``c`` found by ``b`` only; under "no difference" ``b ~ Binomial(b + c, 1/2)``
  (SciPy's ``binomtest``, two-sided). The difference ``P_a - P_b = (b - c) / n`` comes with
  Newcombe's interval for paired proportions (his method 10: the Wilson intervals of both
  ``P`` combined with the correlation of the pairs; Newcombe, Stat. Med. 17, 1998).
- ``T`` over the trials both found: the mean of the differences ``T_a - T_b`` with a t
  interval (SciPy), and their number.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

CONFIDENCE = 0.95


@dataclass(frozen=True, kw_only=True, slots=True)
class PairedComparison:
    """Variant ``a`` against variant ``b`` on the trials both ran.

    Attributes:
        variant_a: The first variant (the differences are ``a - b``).
        variant_b: The second variant.
        planner_a: Planner of ``a``.
        planner_b: Planner of ``b``.
        converging: Converging vehicles (equal in both).
        n: Trials both ran.
        b: Trials found by ``a`` only (McNemar's ``b``).
        c: Trials found by ``b`` only (McNemar's ``c``).
        p_mcnemar: Two-sided exact McNemar p-value (1 when ``b + c = 0``).
        dP: ``P_a - P_b = (b - c) / n``.
        dP_ci95: Newcombe's 95 % interval of ``dP``.
        dT_n: Trials found by both.
        dT_mean: Mean of ``T_a - T_b`` over them (``None`` when none).
        dT_ci95: Its 95 % t interval (``None`` with fewer than two; a point when all agree).
    """

    variant_a: str
    variant_b: str
    planner_a: str
    planner_b: str
    converging: int
    n: int
    b: int
    c: int
    p_mcnemar: float
    dP: float
    dP_ci95: tuple[float, float]
    dT_n: int
    dT_mean: float | None
    dT_ci95: tuple[float, float] | None

    def as_dict(self) -> dict[str, object]:
        return {"variant_a": self.variant_a, "variant_b": self.variant_b,
                "planner_a": self.planner_a, "planner_b": self.planner_b,
                "converging": self.converging, "n": self.n, "b": self.b, "c": self.c,
                "p_mcnemar": self.p_mcnemar, "dP": self.dP, "dP_ci95": list(self.dP_ci95),
                "dT_n": self.dT_n, "dT_mean": self.dT_mean,
                "dT_ci95": list(self.dT_ci95) if self.dT_ci95 is not None else None}


@functools.lru_cache(maxsize=65536)  # a pure function of two counts: the many pairs of a
def mcnemar_exact(b: int, c: int) -> float:  # scenario of many variants repeat them
    """The two-sided exact McNemar p-value of ``b`` and ``c`` discordant pairs."""
    from scipy import stats

    if b + c == 0:
        return 1.0
    return float(stats.binomtest(b, b + c, 0.5, alternative="two-sided").pvalue)


@functools.lru_cache(maxsize=65536)
def _wilson(k: int, n: int) -> tuple[float, float]:
    from scipy import stats

    ci = stats.binomtest(k, n).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def paired_proportion_ci(both: int, b: int, c: int, neither: int) -> tuple[float, float]:
    r"""Newcombe's interval (method 10) of ``P_a - P_b`` from the paired 2 x 2 table.

    Args:
        both: Trials found by both; ``b``: by ``a`` only; ``c``: by ``b`` only;
            ``neither``: by neither.

    With ``(l_1, u_1)``, ``(l_2, u_2)`` the Wilson intervals of ``P_a`` and ``P_b`` and
    ``φ`` their correlation (continuity-corrected as Newcombe does),

    .. math::
        Δ - \sqrt{(P_a - l_1)^2 - 2φ(P_a - l_1)(u_2 - P_b) + (u_2 - P_b)^2},\quad
        Δ + \sqrt{(P_b - l_2)^2 - 2φ(P_b - l_2)(u_1 - P_a) + (u_1 - P_a)^2}.
    """
    n = both + b + c + neither
    pa, pb = (both + b) / n, (both + c) / n
    la, ua = _wilson(both + b, n)
    lb, ub = _wilson(both + c, n)
    denom = (both + b) * (c + neither) * (both + c) * (b + neither)
    cross = both * neither - b * c
    if cross > n / 2:
        cross -= n / 2
    elif cross >= 0:
        cross = 0
    phi = cross / math.sqrt(denom) if denom > 0 else 0.0
    delta = pa - pb
    lo = delta - math.sqrt(max((pa - la) ** 2 - 2 * phi * (pa - la) * (ub - pb)
                               + (ub - pb) ** 2, 0.0))
    hi = delta + math.sqrt(max((pb - lb) ** 2 - 2 * phi * (pb - lb) * (ua - pa)
                               + (ua - pa) ** 2, 0.0))
    return max(lo, -1.0), min(hi, 1.0)


def mean_ci(values: list[float]) -> tuple[float | None, tuple[float, float] | None]:
    """The mean and its 95 % t interval (``None`` without values; no interval with one; a
    point when all values are equal)."""
    import numpy as np
    from scipy import stats

    if not values:
        return None, None
    arr = np.asarray(values, dtype=float)
    mean = float(arr.mean())
    if arr.size < 2:
        return mean, None
    if arr.std(ddof=1) == 0:
        return mean, (mean, mean)
    lo, hi = stats.t.interval(CONFIDENCE, arr.size - 1, loc=mean, scale=stats.sem(arr))
    return mean, (float(lo), float(hi))


def compare(records_a: Iterable[Mapping[str, object]], records_b: Iterable[Mapping[str, object]],
            *, variant_a: str, variant_b: str, planner_a: str = "", planner_b: str = "",
            converging: int = 0) -> PairedComparison:
    """Compare two variants trial by trial.

    Args:
        records_a: Per-trial records of ``a`` (``trial``, ``found``, ``T``), as the results
            store and :func:`hmapsearch.experiments.experiment.run_experiment` give them.
        records_b: The same for ``b``; only trials both hold are paired.

    Raises:
        ValueError: no trial index in common.
    """
    by_a = {int(r["trial"]): r for r in records_a}
    by_b = {int(r["trial"]): r for r in records_b}
    common = sorted(by_a.keys() & by_b.keys())
    if not common:
        raise ValueError(f"{variant_a!r} and {variant_b!r} share no trial index")
    counts = {(True, True): 0, (True, False): 0, (False, True): 0, (False, False): 0}
    diffs: list[float] = []
    for i in common:
        fa, fb = bool(by_a[i]["found"]), bool(by_b[i]["found"])
        counts[fa, fb] += 1
        if fa and fb:
            diffs.append(float(by_a[i]["T"]) - float(by_b[i]["T"]))
    b, c = counts[True, False], counts[False, True]
    n = len(common)
    mean, ci = mean_ci(diffs)
    return PairedComparison(
        variant_a=variant_a, variant_b=variant_b, planner_a=planner_a, planner_b=planner_b,
        converging=converging, n=n, b=b, c=c, p_mcnemar=mcnemar_exact(b, c), dP=(b - c) / n,
        dP_ci95=paired_proportion_ci(counts[True, True], b, c, counts[False, False]),
        dT_n=len(diffs), dT_mean=mean, dT_ci95=ci)
