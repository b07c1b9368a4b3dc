"""``hmapsearch plan --check N``: the plan's predicted success against ``N`` simulated
targets of the mission's motion model, the planned tracks flown open-loop over them
(:func:`check`); the forecast it is set against is :func:`hmapsearch.field.reach.forecast`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.reach import CHUNK, ring_starts, walk_targets


def quarter_steps(steps: int) -> list[int]:
    """The steps that end each quarter of the search leg."""
    return sorted({max(0, math.ceil(f * steps) - 1) for f in (0.25, 0.5, 0.75, 1.0)})


@dataclass(frozen=True, kw_only=True)
class Check:
    """Predicted against simulated success at the end of each quarter of the search leg."""

    n: int
    seed: int
    steps: list[int]
    predicted: list[float]
    simulated: list[float]
    stderr: list[float]
    on_map: list[float] | None = None


def check_count(value, name: str = "--check") -> int:
    """``value`` as a count of simulated targets (1 to 10^7).

    Raises:
        HmapsearchError: anything else (the message names ``name`` and the value).
    """
    try:
        n = int(value)
    except (TypeError, ValueError):
        n = None
    if n is None or isinstance(value, bool) or str(n) != str(value).strip() or not (
            1 <= n <= 10_000_000):
        raise HmapsearchError(f"{name} must be a whole number of targets from 1 to 10000000, "
                              f"got {value!r}")
    return n


def check(plan, n: int, seed: int = 0) -> Check:
    """Simulate ``n`` targets of the mission's motion model under the plan (open loop),
    :data:`CHUNK` at a time from one generator of ``seed``; for a re-plan, over the tracks
    flown before as well, counting the targets those did not find."""
    n = check_count(n)
    rng = np.random.default_rng(seed)
    lead = plan.lead
    t, paths = (plan.timing, plan.paths) if plan.walk_paths is None else (
        plan.walk_timing, plan.walk_paths)
    ks = quarter_steps(plan.paths.shape[0])
    found = np.zeros(len(ks))
    left = 0
    rings = ring_starts(plan.mission, plan.fmap)
    for a in range(0, n, CHUNK):
        w = walk_targets(plan.mission, plan.fmap, t, paths, min(CHUNK, n - a), rng, total=n,
                         rings=rings)
        hit = np.logical_or.accumulate(w.seen & (rng.random(w.seen.shape) < plan.mission.uavs.pd),
                                       axis=0)
        alive = ~hit[lead - 1] if lead else np.ones(hit.shape[1], dtype=bool)
        left += int(alive.sum())
        found += hit[lead:][ks][:, alive].sum(axis=1)
    sim = [float(f / max(left, 1)) for f in found]
    on_map = None
    if plan.q_map is not None:
        s = 1.0 - np.cumprod(1.0 - plan.q_map)
        on_map = [float(s[k]) for k in ks]
    return Check(n=left, seed=seed, steps=ks, predicted=[float(plan.success[k]) for k in ks],
                 simulated=sim, stderr=[math.sqrt(p * (1 - p) / max(left, 1)) for p in sim],
                 on_map=on_map)


def check_table(c: Check, step_s: float) -> str:
    """The check's lines: each quarter's predicted and simulated success."""
    lines = [f"check: {c.n} targets of the mission's motion model (seed {c.seed}), the planned "
             "tracks flown open-loop; minutes into the search leg"]
    on_map = c.on_map or [None] * len(c.steps)
    for k, p, s, se, d in zip(c.steps, c.predicted, c.simulated, c.stderr, on_map,
                              strict=True):
        lines.append(f"  +{(k + 1) * step_s / 60:6.1f} min: predicted {100 * p:5.1f} %, "
                     f"simulated {100 * s:5.1f} % +- {100 * se:.1f} (difference "
                     f"{100 * (p - s):+.1f} points)"
                     + ("" if d is None else f"; the diffusion on the map {100 * d:5.1f} %"))
    return "\n".join(lines)
