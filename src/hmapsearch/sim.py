"""One simulated search (SPEC §4, §6-9).

The step order within step ``k``:

1. every vehicle looks at its footprint (a detecting vehicle finds the target there with
   probability ``Pd``); the clock starts when a converging vehicle first covers the last-known
   position;
2. the density advances, ``p(k+1) = normalise(FP(p(k)) ⊙ Mv(k))``, ``Mv(k)`` lowered to ``ε``
   on the cells looked at without a detection (eq. 13); the static search map takes eq. 12;
3. the planners choose a turn for each vehicle (converging vehicles: the scenario's planner on
   the density; drive-search vehicles: PPP on the static prior);
4. the vehicles move one cell; the target moves on.

Built-in planners run the whole trial in one compiled loop (:func:`_trial_kernel`); any other
planner runs the Python loop, which calls the same compiled pieces in the same order and so
gives the same result for the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from hmapsearch import guards
from hmapsearch import target as tgt
from hmapsearch.density import gaussian_initial, plan_step
from hmapsearch.density.ftcs import barrier_weights
from hmapsearch.density.kernels import barrier_step, ftcs_step
from hmapsearch.errors import HmapsearchError, ZeroMassError
from hmapsearch.grid import Grid
from hmapsearch.hmap import HospitabilityMap, cross, three_roads, validate_hmap_array
from hmapsearch.planners import kernels as pk
from hmapsearch.planners.base import Planner, SimState
from hmapsearch.scenario import Scenario
from hmapsearch.searchmap import static_prior, target_map
from hmapsearch.vehicle import VehicleStart, corner_starts, footprint_bounds, next_cell

# counters layout
C_KARR, C_FALSE, C_STATIC, C_CUR = range(4)


# ---------------------------------------------------------------------------- setup
@dataclass(frozen=True, kw_only=True)
class TrialSetup:
    """Everything one trial needs, derived once from a (resolved) scenario."""

    scenario: Scenario
    hmap_obj: HospitabilityMap
    hmap: np.ndarray
    p0: np.ndarray
    nsub: int
    barrier: bool
    weights: np.ndarray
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
    last_known: tuple[float, float]  # world
    last_known_cell: tuple[int, int]
    prior: np.ndarray
    static_mt: np.ndarray
    launch_clock: bool
    stop_on_detection: bool
    arrival_radius: int
    max_steps: int
    cap: int
    planner: Planner
    snapshots: tuple[int, ...] = field(default=())

    @property
    def grid(self) -> Grid:
        return self.hmap_obj.grid

    @property
    def n_vehicles(self) -> int:
        return len(self.starts)

    @property
    def modes(self) -> list[str]:
        return ["converging" if c else "drive" for c in self.converging]


def build_map(scenario: Scenario) -> HospitabilityMap:
    """The scenario's hospitability map."""
    guards.check_map(scenario)  # before anything is allocated
    m = scenario.map
    if m.kind == "cross":
        return cross(m.n, m.width, c=m.c)
    if m.kind == "three_roads":
        return three_roads(m.n, m.width, angles=tuple(m.angles), c=m.c)
    from pathlib import Path

    if m.kind == "terrain":
        return build_terrain_map(scenario).hmap
    path = Path(scenario.base_dir) / str(m.file)
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise HmapsearchError(f"map.file {str(path)!r}: cannot read a .npy array: {exc}") from None
    return HospitabilityMap(values=validate_hmap_array(arr, name=f"map.file {path.name!r}"))


def build_terrain_map(scenario: Scenario):
    """The :class:`hmapsearch.terrain.build.TerrainMap` of a ``terrain`` scenario (cached)."""
    from pathlib import Path

    from hmapsearch.terrain import require_geo

    require_geo("map.kind = 'terrain'")
    from hmapsearch.terrain.build import build_terrain_file

    return build_terrain_file(Path(scenario.base_dir) / str(scenario.map.layers))


def _terrain_last_known(scenario: Scenario, grid: Grid) -> tuple[float, float] | None:
    m = scenario.map
    if m.kind != "terrain" or (m.last_known_lonlat is None and m.last_known_xy is None):
        return None
    tm = build_terrain_map(scenario)
    if m.last_known_lonlat is not None:
        col, row = tm.lonlat_to_cell(*m.last_known_lonlat)
        given = f"map.last_known_lonlat {list(m.last_known_lonlat)!r}"
    else:
        col, row = tm.xy_to_cell(*m.last_known_xy)
        given = f"map.last_known_xy {list(m.last_known_xy)!r}"
    if not grid.contains(col, row):
        e = [round(v, 1) for v in tm.extent]
        raise HmapsearchError(f"{given} lies outside the map's extent {e} (grid CRS)")
    return (col, row)


def build_setup(scenario: Scenario, planner: Planner | None = None) -> TrialSetup:
    """Derive a :class:`TrialSetup` from a scenario with its variant resolved.

    Raises:
        HmapsearchError: a value that only the assembled model can check (a start off the map,
            a last sighting off the map or far from any hospitable cell, an unknown planner).
    """
    sc = scenario
    h = build_map(sc)
    grid = h.grid
    d = sc.density
    step = plan_step(d.dt, d.sigma, grid.spacing, strict=d.strict, warn=False)
    terrain_lk = _terrain_last_known(sc, grid)
    if terrain_lk is not None:
        lk = terrain_lk
    elif d.last_known is not None:
        lk = (float(d.last_known[0]), float(d.last_known[1]))
        if not grid.contains(*lk):
            raise HmapsearchError(
                f"density.last_known {list(lk)!r} lies off the map (x in [0, "
                f"{grid.extent[1]:g}), y in [0, {grid.extent[3]:g}))"
            )
    elif h.roads is not None:
        lk = h.roads.junction
    else:
        lk = (grid.extent[1] / 2, grid.extent[3] / 2)
    lk_cell = grid.cell_of(*lk)
    if h.roads is not None and d.last_known is not None:
        guards.check_last_known(h.values, lk_cell, lk, "density.last_known")
    p0 = gaussian_initial(grid, lk, d.sigma0 * grid.dx, h)
    v = sc.vehicles
    if v.starts is None:
        starts = tuple(corner_starts(grid, v.count))
    else:
        starts = tuple(VehicleStart(row=s[0], col=s[1], heading=s[2]) for s in v.starts)
    for i, s in enumerate(starts):
        s.check(grid, f"vehicles.starts[{i}]")
    # the converging vehicles are the ones nearest to the last sighting (ties: lower index)
    dist = [max(abs(s.row - lk_cell[0]), abs(s.col - lk_cell[1])) for s in starts]
    order = sorted(range(len(starts)), key=lambda i: (dist[i], i))
    conv = np.zeros(len(starts), dtype=np.bool_)
    conv[order[: v.converging]] = True
    t = sc.target
    jx, jy = lk[0] / grid.dx, lk[1] / grid.dy
    if h.roads is not None:
        half, roads = max(h.roads.width, 1.0) / 2, True
        angles = h.roads.angles
        jrad = max(h.roads.width, 1.0) / 2 + 0.5
    else:
        half, roads, angles, jrad = t.start_radius, False, None, 0.0
        x, y = grid.centres()
        near = np.hypot(x / grid.dx - jx, y / grid.dy - jy) <= half + 0.5
        if not (h.values[near] > 0).any():
            raise HmapsearchError(
                f"target.start_radius = {half:g}: no hospitable cell lies within it of the last "
                f"sighting {[round(v, 2) for v in lk]}; the target could not start there"
            )
    prior = static_prior(grid, list(t.prior))
    mt = target_map(grid, list(t.static))
    if planner is None:
        planner = sc.planner.make(sc.base_dir)
    launch = sc.run.clock == "launch"
    cap = sc.run.max_steps if launch else sc.run.max_steps + grid.nx + grid.ny
    return TrialSetup(
        scenario=sc, hmap_obj=h, hmap=np.ascontiguousarray(h.values), p0=p0, nsub=step.nsub,
        barrier=d.hmap_mode == "barrier", weights=barrier_weights(h.values),
        cx=step.cx, cy=step.cy, absorbing=d.boundary == "absorb", eps=d.eps_rel * h.c,
        starts=starts, converging=conv, footprint=v.footprint, pd=v.pd, pfa=v.pfa,
        drive_detects=v.drive_detects_mobile, drive_lookahead=v.drive_lookahead,
        dirs=tgt.directions(angles), junction=(jx, jy), start_half=half,
        jrad=jrad, roads=roads, road_angles=angles, speed=t.speed, last_known=lk,
        last_known_cell=lk_cell, prior=prior, static_mt=mt, launch_clock=launch,
        stop_on_detection=sc.run.stop_on_detection, arrival_radius=sc.run.arrival_radius,
        max_steps=sc.run.max_steps, cap=cap, planner=planner, snapshots=sc.run.snapshots,
    )


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True, kw_only=True)
class TrialResult:
    """The record of one trial.

    Attributes:
        found: Whether the mobile target was detected.
        T: Steps to detection on the scenario's clock (``None`` when not found).
        k_detect: Step of the detection (``None`` when not found).
        k_arrival: Step at which a converging vehicle first covered the last-known position
            (``None`` if none did).
        steps: Steps simulated.
        false_alarms: Looks that reported a target where there was none.
        static_found: Static targets found by any vehicle.
        paths: ``(steps + 1, m, 2)`` vehicle cells, when recorded.
        target_path: ``(steps + 1, 2)`` world ``(x, y)`` of the target, when recorded.
        snapshots: ``{step: density}`` at the scenario's snapshot steps, when recorded.
    """

    found: bool
    T: int | None
    k_detect: int | None
    k_arrival: int | None
    steps: int
    false_alarms: int
    static_found: int
    paths: np.ndarray | None = None
    target_path: np.ndarray | None = None
    snapshots: dict[int, np.ndarray] | None = None

    def record(self) -> dict[str, object]:
        """The scalar fields, as plain data."""
        return {"found": self.found, "T": self.T, "k_detect": self.k_detect,
                "k_arrival": self.k_arrival, "steps": self.steps,
                "false_alarms": self.false_alarms, "static_found": self.static_found}


# ---------------------------------------------------------------------------- compiled pieces
@njit(cache=True, nogil=True)
def _sense(k, pos, conv, r, pd, pfa, drive_detects, tstate, lk_r, lk_c, arad, mp, mt, sensed,
           sstamp, counters, rng):  # pragma: no cover - compiled
    """Step 1: the looks. Returns ``(detected, number of cells looked at without a find)``."""
    ny, nx = mp.shape
    ty = int(tstate[tgt.Y])
    tx = int(tstate[tgt.X])
    detected = False
    n = 0
    for v in range(pos.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[v, 0], pos[v, 1], r, ny, nx)
        # static targets (eq. 12: M ← M ⊙ Ms): every vehicle's sensor sees them
        for i in range(r0, r1):
            for j in range(c0, c1):
                if mt[i, j] > 0.0:
                    counters[C_STATIC] += 1
                    mt[i, j] = 0.0
                mp[i, j] = 0.0
        if (conv[v] and counters[C_KARR] < 0 and r0 - arad <= lk_r < r1 + arad
                and c0 - arad <= lk_c < c1 + arad):
            counters[C_KARR] = k
        if not (conv[v] or drive_detects):
            continue
        covers = r0 <= ty < r1 and c0 <= tx < c1
        inconclusive = False
        if covers:
            if pd >= 1.0 or rng.random() < pd:
                detected = True
        elif pfa > 0.0 and rng.random() < pfa:
            counters[C_FALSE] += 1
            inconclusive = True
        if inconclusive:
            continue
        for i in range(r0, r1):
            for j in range(c0, c1):
                if sstamp[i, j] != k + 1:
                    sstamp[i, j] = k + 1
                    sensed[n, 0] = i
                    sensed[n, 1] = j
                    n += 1
    return detected, n


@njit(cache=True, nogil=True)
def _advance_density(buf, h, w, barrier, ones, cx, cy, nsub, absorbing, eps, sensed, nsensed,
                     counters, msm, cinv):  # pragma: no cover - compiled
    """Step 2: ``p ← normalise(FP(p) ⊙ Mv)``; returns False when no mass is left.

    In barrier mode ``FP`` is the walk of :func:`barrier_step` and only the looks multiply.
    The normalising pass also updates the mobile-target search map of eq. 12,
    ``M ← M ⊙ Ms + (1/c) p(k+1) ⊙ Mv(k)``: ``Ms`` is 0 on the cells looked at without a find
    and 1 elsewhere, so a look resets a cell, which then gathers density again step by step;
    cells long unvisited hold the most (PPP's *past*).
    """
    cur = counters[C_CUR]
    if barrier:
        total = 0.0
        for _ in range(nsub):
            total = barrier_step(buf[cur], w, buf[1 - cur], cx, cy, absorbing)
            cur = 1 - cur
    else:
        for _ in range(nsub - 1):
            ftcs_step(buf[cur], ones, buf[1 - cur], cx, cy, 1.0, absorbing, False)
            cur = 1 - cur
        total = ftcs_step(buf[cur], h, buf[1 - cur], cx, cy, 1.0, absorbing, True)
        cur = 1 - cur
    p = buf[cur]
    for q in range(nsensed):
        i, j = sensed[q, 0], sensed[q, 1]
        hv = h[i, j]
        if hv > eps:  # Mv = min(ε, H) on the cells looked at (eq. 13)
            old = p[i, j]
            p[i, j] = old * (eps / hv)
            total -= old - p[i, j]
    counters[C_CUR] = cur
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


@njit(cache=True, nogil=True)
def _move(pos, head, turns, ny, nx):  # pragma: no cover - compiled
    """Step 4 for the vehicles. Returns the index of a vehicle whose turn is not admissible
    (then nobody moves), or -1."""
    for v in range(pos.shape[0]):
        t = turns[v]
        if t < -3 or t > 3 or not next_cell(pos[v, 0], pos[v, 1], head[v], t, ny, nx)[3]:
            return v
    for v in range(pos.shape[0]):
        r, c, hh, _ = next_cell(pos[v, 0], pos[v, 1], head[v], turns[v], ny, nx)
        pos[v, 0] = r
        pos[v, 1] = c
        head[v] = hh
    return -1


@njit(cache=True, nogil=True)
def _new_state(p0, m, r):  # pragma: no cover - compiled
    """The per-trial work arrays: density buffers (``p0`` in the first), counters, the list
    and stamps of looked-at cells, and the planners' scratch arrays."""
    ny, nx = p0.shape
    buf = np.empty((2, ny, nx))
    for i in range(ny):
        for j in range(nx):
            buf[0, i, j] = p0[i, j]
    counters = np.zeros(4, dtype=np.int64)
    counters[C_KARR] = -1
    sensed = np.empty((m * r * r, 2), dtype=np.int64)
    sstamp = np.zeros((ny, nx), dtype=np.int64)
    blocked = np.zeros((ny, nx), dtype=np.int64)
    seen = np.zeros((ny, nx), dtype=np.int64)
    stamp = np.zeros(1, dtype=np.int64)
    return buf, np.ones((1, 1)), counters, sensed, sstamp, blocked, seen, stamp


@njit(cache=True, nogil=True)
def _trial_kernel(code, h, w, barrier, p0, cx, cy, nsub, absorbing, eps, pos, head, conv, r,
                  pd, pfa, drive_detects, drive_h, dirs, jx, jy, half, jrad, roads, speed,
                  lk_r, lk_c, arad, mp, mt, msm, cinv, plan_map, launch, stop, max_steps, cap,
                  lookahead, flat_tol, share_future, goals, offsets, record, paths, tpath,
                  snap_steps, snaps, trng, rng
                  ):  # pragma: no cover - compiled
    """A whole trial with a built-in planner (``code``); see the module docstring.

    Returns ``[found, k_detect, k_arrival, steps, false_alarms, static_found, status]``
    (status 0 ok, 1 no mass left, 2 bad move).
    """
    ny, nx = h.shape
    m = pos.shape[0]
    pos = pos.copy()  # the caller's start state is never changed
    head = head.copy()
    mp = mp.copy()
    mt = mt.copy()
    msm = msm.copy()
    buf, ones, counters, sensed, sstamp, blocked, seen, stamp = _new_state(p0, m, r)
    cursor = offsets[:-1].copy()
    own_seen = np.zeros((m if code >= 3 else 1, ny, nx), dtype=np.bool_)
    conv_idx = np.flatnonzero(conv)
    drive_idx = np.flatnonzero(~conv)
    conv_out = np.zeros(conv_idx.shape[0], dtype=np.int64)
    drive_out = np.zeros(drive_idx.shape[0], dtype=np.int64)
    turns = np.zeros(m, dtype=np.int64)
    tstate = np.zeros(tgt.N_STATE)
    tgt.target_start(tstate, h, dirs, jx, jy, half, roads, speed, trng)  # a square on roads
    res = np.zeros(7, dtype=np.int64)
    res[1] = -1
    nsnap = 0
    k = 0
    while True:
        if record:
            for v in range(m):
                paths[k, v, 0] = pos[v, 0]
                paths[k, v, 1] = pos[v, 1]
            tpath[k, 0] = tstate[tgt.X]
            tpath[k, 1] = tstate[tgt.Y]
            while nsnap < snap_steps.shape[0] and snap_steps[nsnap] < k:
                nsnap += 1
            if nsnap < snap_steps.shape[0] and snap_steps[nsnap] == k:
                cur = counters[C_CUR]
                for i in range(ny):
                    for j in range(nx):
                        snaps[nsnap, i, j] = buf[cur, i, j]
                nsnap += 1
        detected, nsensed = _sense(k, pos, conv, r, pd, pfa, drive_detects, tstate, lk_r, lk_c,
                                   arad, mp, mt, sensed, sstamp, counters, rng)
        if detected and res[0] == 0:
            res[0] = 1
            res[1] = k
            if stop:
                break
        if not _advance_density(buf, h, w, barrier, ones, cx, cy, nsub, absorbing, eps, sensed,
                                nsensed, counters, msm, cinv):
            res[6] = 1
            break
        clock = k if launch else (k - counters[C_KARR] if counters[C_KARR] >= 0 else -1)
        if clock >= max_steps - 1 or k >= cap - 1:
            break
        # step 3: plans
        p = msm if plan_map == 0 else buf[counters[C_CUR]]
        pk.plan_lookahead(mp, pos, head, drive_idx, drive_h, r, flat_tol, True, blocked, seen,
                          stamp, drive_out)
        if code == 0 or code == 1:
            pk.plan_lookahead(p, pos, head, conv_idx, lookahead, r, flat_tol, share_future,
                              blocked, seen, stamp, conv_out)
        elif code == 2:
            pk.plan_random(pos, head, conv_idx, ny, nx, rng, conv_out)
        else:
            pk.plan_goals(pos, head, conv_idx, goals, offsets, cursor, own_seen, r, ny, nx,
                          conv_out)
        for q in range(drive_idx.shape[0]):
            turns[drive_idx[q]] = drive_out[q]
        for q in range(conv_idx.shape[0]):
            turns[conv_idx[q]] = conv_out[q]
        # step 4: moves
        if _move(pos, head, turns, ny, nx) >= 0:
            res[6] = 2
            break
        tgt.target_step(tstate, h, dirs, jx, jy, jrad, roads, speed, trng)
        k += 1
    res[2] = counters[C_KARR]
    res[3] = k + 1
    res[4] = counters[C_FALSE]
    res[5] = counters[C_STATIC]
    return res


@njit(cache=True, nogil=True)
def _trial_batch_kernel(code, h, w, barrier, p0, cx, cy, nsub, absorbing, eps, pos, head, conv,
                        r, pd, pfa, drive_detects, drive_h, dirs, jx, jy, half, jrad, roads,
                        speed, lk_r, lk_c, arad, mp, mt, msm, cinv, plan_map, launch, stop,
                        max_steps, cap, lookahead, flat_tol, share_future, goals, offsets,
                        record, paths, tpath, snap_steps, snaps, trngs, rngs
                        ):  # pragma: no cover - compiled
    """:func:`_trial_kernel` for a batch of trials in one call, one generator pair each."""
    out = np.empty((len(trngs), 7), dtype=np.int64)
    for b in range(len(trngs)):
        out[b] = _trial_kernel(code, h, w, barrier, p0, cx, cy, nsub, absorbing, eps, pos, head,
                               conv, r, pd, pfa, drive_detects, drive_h, dirs, jx, jy, half,
                               jrad, roads, speed, lk_r, lk_c, arad, mp, mt, msm, cinv, plan_map,
                               launch, stop, max_steps, cap, lookahead, flat_tol, share_future,
                               goals, offsets, record, paths, tpath, snap_steps, snaps,
                               trngs[b], rngs[b])
    return out


# ---------------------------------------------------------------------------- trackers
class Tracker:
    """Observes a trial, in the manner of py-pde's trackers and Mesa's DataCollector.

    Give trackers to :func:`run_trial`; after the trial they are called in step order with what
    the trial recorded, the same whichever engine ran it: :meth:`start`, then :meth:`step` for
    every step ``k`` (with the density ``p(k)`` at the steps listed in ``density_steps``, else
    ``None``), :meth:`detection` at the first detection, and :meth:`finish`.

    Attributes:
        density_steps: The steps at which the tracker wants the density.
    """

    density_steps: tuple[int, ...] = ()

    def start(self, setup: TrialSetup) -> None:
        """Before the first step."""

    def step(self, k: int, positions: np.ndarray, target: np.ndarray,
             density: np.ndarray | None) -> None:
        """Step ``k``: vehicle cells ``(m, 2)``, target world ``(x, y)``, density or ``None``."""

    def detection(self, k: int, target: np.ndarray) -> None:
        """The target was first detected at step ``k``, at world ``target``."""

    def finish(self, result: TrialResult) -> None:
        """After the last step."""


class PathTracker(Tracker):
    """Vehicle cells and target positions at every step (``paths``, ``target_path``)."""

    def start(self, setup: TrialSetup) -> None:
        self._p: list[np.ndarray] = []
        self._t: list[np.ndarray] = []

    def step(self, k, positions, target, density) -> None:
        self._p.append(positions.copy())
        self._t.append(target.copy())

    def finish(self, result: TrialResult) -> None:
        self.paths = np.array(self._p, dtype=np.int64)
        self.target_path = np.array(self._t, dtype=np.float64)


class DensityTracker(Tracker):
    """The density at the given steps (``snapshots``: step -> array)."""

    def __init__(self, steps) -> None:
        self.density_steps = tuple(sorted({int(s) for s in steps}))
        self.snapshots: dict[int, np.ndarray] = {}

    def start(self, setup: TrialSetup) -> None:
        self.snapshots = {}

    def step(self, k, positions, target, density) -> None:
        if density is not None:
            self.snapshots[k] = density


class DetectionTracker(Tracker):
    """The detection event: its step, the target's position and the vehicles' cells then."""

    def start(self, setup: TrialSetup) -> None:
        self.k: int | None = None
        self.position: np.ndarray | None = None
        self.vehicles: np.ndarray | None = None
        self._at: dict[int, np.ndarray] = {}

    def step(self, k, positions, target, density) -> None:
        self._at[k] = positions.copy()

    def detection(self, k, target) -> None:
        self.k, self.position, self.vehicles = k, target.copy(), self._at.get(k)


# ---------------------------------------------------------------------------- drivers
@dataclass
class _Recording:
    paths: np.ndarray
    tpath: np.ndarray
    snap_steps: np.ndarray
    snaps: np.ndarray

    @classmethod
    def make(cls, setup: TrialSetup, record: bool, extra_steps=()) -> _Recording:
        m = setup.n_vehicles
        ny, nx = setup.hmap.shape
        if not record:
            return cls(np.zeros((1, m, 2), np.int64), np.zeros((1, 2)),
                       np.zeros(0, np.int64), np.zeros((0, ny, nx)))
        steps = np.array(sorted(s for s in set(setup.snapshots) | set(extra_steps)
                                if s <= setup.cap), dtype=np.int64)  # later ones never come
        guards.check_recording(ny, nx, m, setup.cap, steps.size)
        return cls(np.zeros((setup.cap + 1, m, 2), np.int64), np.zeros((setup.cap + 1, 2)),
                   steps, np.zeros((steps.size, ny, nx)))


def _initial_search_map(setup: TrialSetup) -> np.ndarray:
    """``M(0) = p(0) ⊙ H / c``, the start of eq. 12's mobile part."""
    with np.errstate(under="ignore"):
        return setup.p0 * setup.hmap / setup.hmap_obj.c


def _initial_state(setup: TrialSetup) -> tuple[np.ndarray, np.ndarray]:
    pos = np.array([(s.row, s.col) for s in setup.starts], dtype=np.int64).reshape(-1, 2)
    head = np.array([s.heading for s in setup.starts], dtype=np.int64)
    return pos, head


def _finish(setup: TrialSetup, res: np.ndarray, rec: _Recording, record: bool,
            trackers=()) -> TrialResult:
    if res[6] == 1:
        raise ZeroMassError("the density lost all its mass on hospitable cells during the trial")
    if res[6] == 2:
        raise HmapsearchError(f"planner {setup.planner.name!r} returned a move off the map")
    found = bool(res[0])
    k_det = int(res[1]) if found else None
    k_arr = int(res[2]) if res[2] >= 0 else None
    T = None
    if found:
        if setup.launch_clock:
            T = k_det
        else:
            T = max(k_det - (k_arr if k_arr is not None else k_det), 0)
    steps = int(res[3])
    out = TrialResult(found=found, T=T, k_detect=k_det, k_arrival=k_arr, steps=steps,
                      false_alarms=int(res[4]), static_found=int(res[5]))
    if not record:
        return out
    g = setup.grid
    tp = rec.tpath[:steps].copy()
    tp[:, 0] *= g.dx
    tp[:, 1] *= g.dy
    snaps = {int(s): rec.snaps[i] for i, s in enumerate(rec.snap_steps) if s < steps}
    wanted = set(setup.snapshots)
    out = TrialResult(**{**out.record(), "paths": rec.paths[:steps].copy(), "target_path": tp,
                         "snapshots": {k: v.copy() for k, v in snaps.items() if k in wanted}})
    for t in trackers:  # replay what was recorded, in step order
        t.start(setup)
    for k in range(steps):
        for t in trackers:
            t.step(k, rec.paths[k], tp[k], snaps.get(k) if k in t.density_steps else None)
        if k_det == k:
            for t in trackers:
                t.detection(k, tp[k])
    for t in trackers:
        t.finish(out)
    return out


def _kernel_args(setup: TrialSetup, pos, head, trng, rng, rec: _Recording, record: bool,
                 code: int):
    kw = setup.planner.kernel_args(setup)
    goals = np.asarray(kw.get("goals", np.zeros((0, 2), np.int64)), dtype=np.int64)
    offsets = np.asarray(kw.get("offsets", np.zeros(setup.n_vehicles + 1, np.int64)),
                         dtype=np.int64)
    lk_r, lk_c = setup.last_known_cell
    return (code, setup.hmap, setup.weights, setup.barrier, setup.p0, setup.cx, setup.cy,
            setup.nsub, setup.absorbing, setup.eps, pos, head, setup.converging,
            setup.footprint, setup.pd, setup.pfa,
            setup.drive_detects, setup.drive_lookahead, setup.dirs, setup.junction[0],
            setup.junction[1], setup.start_half, setup.jrad, setup.roads,
            setup.speed, lk_r, lk_c, setup.arrival_radius, setup.prior,
            setup.static_mt, _initial_search_map(setup), 1.0 / setup.hmap_obj.c,
            int(kw.get("plan_map", 0)), setup.launch_clock, setup.stop_on_detection,
            setup.max_steps, setup.cap, int(kw.get("lookahead", 1)),
            float(kw.get("flat_tol", 1e-9)), bool(kw.get("share_future", True)), goals, offsets,
            record, rec.paths, rec.tpath, rec.snap_steps, rec.snaps, trng, rng)


def trial_seed(root: int, index: int) -> np.random.SeedSequence:
    """The seed of trial ``index`` under root seed ``root``: one child of one SeedSequence.

    It depends on nothing else, so trial 17 is the same on one core or forty, and the same
    for every variant of a scenario (the variants are compared on the same targets).
    """
    return np.random.SeedSequence(root, spawn_key=(index,))


def _generators(seed) -> tuple[np.random.Generator, np.random.Generator]:
    """Two independent streams: the true target's, and the sensors' and planners'."""
    if isinstance(seed, np.random.SeedSequence):
        # the children by key, not by spawn(): spawn() counts, so a reused seed would drift
        a, b = (np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, k),
                                       pool_size=seed.pool_size) for k in (0, 1))
        return np.random.default_rng(a), np.random.default_rng(b)
    g = np.random.default_rng(seed)
    a, b = g.spawn(2)
    return a, b


def run_trial(setup: TrialSetup, seed: np.random.SeedSequence | np.random.Generator | int |
              None = None, *, record: bool = False, engine: str = "auto",
              trackers: Sequence[Tracker] = ()) -> TrialResult:
    """Run one trial.

    Args:
        setup: From :func:`build_setup`.
        seed: The trial's seed (see :func:`trial_seed`), or a generator. It is split into two
            streams: one moves the true target, the other serves the sensors and planners, so
            that every planner meets the same target motion for the same seed.
        record: Keep paths, the target's path and the density at the scenario's snapshot steps
            in the result (given trackers, the trial records too).
        trackers: :class:`Tracker` objects to call with what the trial recorded.
        engine: ``compiled`` (built-in planners only), ``python``, or ``auto`` (compiled when
            the planner has a compiled form).
    """
    trng, rng = _generators(seed)
    code = setup.planner.code
    if engine not in ("auto", "compiled", "python"):
        raise HmapsearchError(f"engine must be auto, compiled or python; got {engine!r}")
    if engine == "compiled" and code is None:
        raise HmapsearchError(f"planner {setup.planner.name!r} has no compiled form")
    record = record or bool(trackers)
    extra = sorted({s for t in trackers for s in t.density_steps})
    if engine == "python" or code is None:
        return _run_python(setup, trng, rng, record, trackers, extra)
    pos, head = _initial_state(setup)
    rec = _Recording.make(setup, record, extra)
    res = _trial_kernel(*_kernel_args(setup, pos, head, trng, rng, rec, record, code))
    return _finish(setup, res, rec, record, trackers)


def run_trials(setup: TrialSetup, seeds: list[np.random.SeedSequence]) -> list[TrialResult]:
    """Run several trials (no recording); with a compiled planner in one compiled call.

    The results equal ``[run_trial(setup, s) for s in seeds]``.
    """
    code = setup.planner.code
    if code is None:
        return [run_trial(setup, s) for s in seeds]
    pairs = [_generators(s) for s in seeds]
    if not pairs:
        return []
    pos, head = _initial_state(setup)
    rec = _Recording.make(setup, False)
    args = _kernel_args(setup, pos, head, None, None, rec, False, code)[:-2]
    res = _trial_batch_kernel(*args, [a for a, _ in pairs], [b for _, b in pairs])
    return [_finish(setup, row, rec, False) for row in res]


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _run_python(setup: TrialSetup, trng: np.random.Generator, rng: np.random.Generator,
                record: bool, trackers=(), extra_steps=()) -> TrialResult:
    """The step loop in Python around the compiled pieces, for any planner."""
    h = setup.hmap
    ny, nx = h.shape
    m = setup.n_vehicles
    r = setup.footprint
    pos, head = _initial_state(setup)
    rec = _Recording.make(setup, record, extra_steps)
    buf, ones, counters, sensed, sstamp, blocked, seen, stamp = _new_state(setup.p0, m, r)
    mp = setup.prior.copy()
    cinv = 1.0 / setup.hmap_obj.c
    msm = _initial_search_map(setup)
    mt = setup.static_mt.copy()
    conv = setup.converging
    conv_ids = tuple(int(v) for v in np.flatnonzero(conv))
    drive_idx = np.flatnonzero(~conv).astype(np.int64)
    drive_out = np.zeros(drive_idx.size, dtype=np.int64)
    flat_tol = float(getattr(setup.planner, "flat_tol", 1e-9))
    tstate = np.zeros(tgt.N_STATE)
    tgt.target_start(tstate, h, setup.dirs, setup.junction[0], setup.junction[1],
                     setup.start_half, setup.roads, setup.speed, trng)
    setup.planner.reset(setup, rng)
    lk_r, lk_c = setup.last_known_cell
    snap_index = {int(s): i for i, s in enumerate(rec.snap_steps)}
    res = np.zeros(7, dtype=np.int64)
    k = 0
    turns = np.zeros(m, dtype=np.int64)
    while True:
        if record:
            rec.paths[k] = pos
            rec.tpath[k] = tstate[:2]
            if k in snap_index:
                rec.snaps[snap_index[k]] = buf[counters[C_CUR]]
        detected, nsensed = _sense(k, pos, conv, r, setup.pd, setup.pfa, setup.drive_detects,
                                   tstate, lk_r, lk_c, setup.arrival_radius, mp, mt, sensed,
                                   sstamp, counters, rng)
        if detected and res[0] == 0:
            res[0], res[1] = 1, k
            if setup.stop_on_detection:
                break
        if not _advance_density(buf, h, setup.weights, setup.barrier, ones, setup.cx, setup.cy,
                                setup.nsub, setup.absorbing, setup.eps, sensed, nsensed,
                                counters, msm, cinv):
            res[6] = 1
            break
        karr = counters[C_KARR]
        clock = k if setup.launch_clock else (k - karr if karr >= 0 else -1)
        if clock >= setup.max_steps - 1 or k >= setup.cap - 1:
            break
        pk.plan_lookahead(mp, pos, head, drive_idx, setup.drive_lookahead, r, flat_tol, True,
                          blocked, seen, stamp, drive_out)
        turns[:] = 0
        turns[drive_idx] = drive_out
        state = SimState(k=k, density=_readonly(buf[counters[C_CUR]]),
                         search_map=_readonly(msm), hmap=_readonly(h),
                         prior=_readonly(mp), positions=_readonly(pos), headings=_readonly(head),
                         converging=_readonly(conv), controlled=conv_ids,
                         last_known=(lk_r, lk_c), footprint=r, rng=rng)
        moves = guards.call_planner(setup.planner, state)
        for v, t in guards.planner_turns(setup.planner.name, moves, conv_ids, pos, head, ny,
                                         nx).items():
            turns[v] = t
        _move(pos, head, turns, ny, nx)
        tgt.target_step(tstate, h, setup.dirs, setup.junction[0], setup.junction[1], setup.jrad,
                        setup.roads, setup.speed, trng)
        k += 1
    res[2] = counters[C_KARR]
    res[3] = k + 1
    res[4] = counters[C_FALSE]
    res[5] = counters[C_STATIC]
    return _finish(setup, res, rec, record, trackers)


def first_arrival_share_on_roads(setup: TrialSetup, result: TrialResult, vehicle: int) -> float:
    """Share of the cells a vehicle visits after it first reaches the last-known position that
    lie on ``H > 0`` (the paper's Fig. 4 behaviour)."""
    if result.paths is None:
        raise HmapsearchError("the trial was run without record=True")
    path = result.paths[:, vehicle]
    lr, lc = setup.last_known_cell
    half = setup.footprint // 2
    hit = np.flatnonzero((np.abs(path[:, 0] - lr) <= half) & (np.abs(path[:, 1] - lc) <= half))
    if hit.size == 0:
        return math.nan
    after = path[hit[0]:]
    return float((setup.hmap[after[:, 0], after[:, 1]] > 0).mean())
