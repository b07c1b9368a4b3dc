"""A small scenario with a channel, and the shared density rebuilt from a chosen set of looks."""

from __future__ import annotations

import numpy as np

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import scenario_from_dict
from hmapsearch.density.model import stepper_of


def small(comms: dict | None = None, **sections) -> dict:
    """A 24 x 24 map of three roads 2 cells wide, 3 vehicles, 2 converging, PPP."""
    data = {"name": "small", "map": {"kind": "three_roads", "n": 24, "width": 2},
            "density": {"sigma": 1.0, "dt": 1.0, "hmap_mode": "barrier"},
            "vehicles": {"count": 3, "converging": 2},
            "target": {"motion": "random-heading"},
            "planner": {"name": "ppp", "lookahead": 3},
            "run": {"max_steps": 40, "clock": "reach", "stop_on_detection": False, "seed": 7}}
    for k, v in sections.items():
        merged = {**data.get(k, {}), **v}
        data[k] = {key: val for key, val in merged.items() if val is not None}  # None: drop
    if comms is not None:
        data["comms"] = comms
    return data


def setup_of(comms: dict | None = None, **sections):
    return build_setup(scenario_from_dict(small(comms, **sections)))


def rebuilt(setup, looks_log: dict, upto: int, keep) -> tuple[np.ndarray, np.ndarray]:
    """The density and search map after steps ``0 .. upto - 1`` from ``p(0)``, each step with
    the looks ``(vehicle, cells, mobile)`` of ``looks_log`` that ``keep(step, vehicle)`` keeps,
    listed as the shared loop lists them (by vehicle, first occurrence)."""
    P = setup.params_for(False)
    step = stepper_of(type(P.density))
    rng = np.random.default_rng(0)  # the diffusion draws nothing
    ds = step.start(P.density, P.start.p0, rng)
    msm = P.start.msm.copy()
    for j in range(upto):
        cells, seen = [], set()
        for v, cs, mobile in looks_log[j]:
            if mobile and keep(j, v):
                for c in map(tuple, cs.tolist()):
                    if c not in seen:
                        seen.add(c)
                        cells.append(c)
        arr = np.array(cells, dtype=np.int64).reshape(-1, 2)
        assert step.advance(P.density, ds, arr, arr.shape[0], msm, rng)
    return ds.buf[ds.cur[0]].copy(), msm
