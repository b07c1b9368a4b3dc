"""Monte Carlo experiments: a scenario, its variants and a trial count to tidy records.

Trial ``i`` of every variant uses the seed :func:`hmapsearch.sim.trial_seed` ``(root, i)``, one
child of one ``SeedSequence``: a trial's result depends only on the scenario, the variant and
its index, never on the number of workers or the order in which they finish. Trials run in
chunks, each chunk one compiled call (:func:`hmapsearch.sim.run_trials`), spread over a local
process pool (one Numba thread per worker, so pools do not fight over the cores) or a Dask
cluster. Every finished chunk is written to the results store at once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np

from hmapsearch.common.guards import cores
from hmapsearch.config.scenario import Scenario, digest
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.backends import DaskBackend, InlineBackend, LocalBackend, wait_any
from hmapsearch.experiments.stats import PairedComparison, compare
from hmapsearch.experiments.store import Store

CHUNK = 8  # trials per task: small enough that an interruption loses little


# ---------------------------------------------------------------------------- worker side
_SETUPS: dict[tuple[str, str | None], object] = {}


def run_chunk(scenario: Scenario, variant: str | None, indices: list[int],
              digest: str | None = None, allow_code: bool = False
              ) -> list[dict[str, object]]:
    """Run trials ``indices`` of one variant; the records, one per trial.

    Args:
        digest: The scenario's :func:`store_digest` (computed here when not given).
        allow_code: The user's consent to import the scenario's planner module (given in the
            process that started the run).
    """
    from hmapsearch.common import jitcache
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.planners.registry import consent
    from hmapsearch.sim import run_trials, trial_seed

    key = (digest or store_digest(scenario), variant)
    with consent(allow_code), jitcache.guard():
        setup = _SETUPS.get(key)
        if setup is None:
            _SETUPS.clear()  # one scenario at a time per worker
            setup = build_setup(scenario.resolve(variant))
            _SETUPS[key] = setup
        t0 = time.perf_counter()
        results = run_trials(setup, [trial_seed(scenario.run.seed, i) for i in indices])
    each = (time.perf_counter() - t0) / max(len(indices), 1)
    name = variant_label(variant)
    return [{"variant": name, "trial": i, **r.record(), "seconds": each}
            for i, r in zip(indices, results, strict=True)]


def variant_label(variant: str | None) -> str:
    """The name a variant is stored under (``default`` for a scenario without variants)."""
    return variant if variant is not None else "default"


# ---------------------------------------------------------------------------- the runner
@dataclass(frozen=True, kw_only=True)
class VariantSummary:
    """Per-variant figures: ``P`` with its Wilson 95 % interval, ``T`` over found trials."""

    variant: str
    planner: str
    converging: int
    trials: int
    found: int
    P: float
    P_ci95: tuple[float, float]
    T_mean: float | None
    T_median: float | None
    T_ci95: tuple[float, float] | None
    wall_s: float

    def as_dict(self) -> dict[str, object]:
        return {"variant": self.variant, "planner": self.planner,
                "converging": self.converging, "trials": self.trials, "found": self.found,
                "P": self.P, "P_ci95": list(self.P_ci95), "T_mean": self.T_mean,
                "T_median": self.T_median,
                "T_ci95": list(self.T_ci95) if self.T_ci95 is not None else None,
                "wall_s": self.wall_s}


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` returns.

    Attributes:
        scenario: The scenario, variants unresolved.
        variants: One summary per variant, in the scenario's order.
        comparisons: Paired comparisons of the variants that differ in the planner only
            (:func:`paired_comparisons`).
        records: The per-trial records of each variant (by variant label), in trial order.
        notes: What the summary left out, one line each (the paired comparisons of more than
            :data:`MAX_PAIRS` pairs).
    """

    scenario: Scenario
    variants: list[VariantSummary] = field(default_factory=list)
    comparisons: list[PairedComparison] = field(default_factory=list)
    records: dict[str, list[dict[str, object]]] = field(default_factory=dict)
    wall_s: float = 0.0
    ran: int = 0
    skipped: int = 0
    notes: list[str] = field(default_factory=list)


def _pair_key(scenario: Scenario) -> str:
    """The :func:`~hmapsearch.config.scenario.digest` of a resolved variant for ``"pairing"``: equal
    keys, comparable variants."""
    return digest(scenario, "pairing")


def paired_comparisons(summaries: list[VariantSummary],
                       records: dict[str, list[dict[str, object]]],
                       keys: dict[str, str]) -> list[PairedComparison]:
    """Compare, trial by trial, every two variants whose parameters differ only in the
    planner (in the paper's tables: each pair of planners at one converging count).

    Args:
        summaries: The variants, in the scenario's order.
        records: Per-trial records by variant label.
        keys: Variants with equal keys are compared (:func:`_pair_key`).

    Returns:
        For every such pair, the later variant in the scenario's order as ``a``, the earlier as
        ``b`` (the differences are later minus earlier).
    """
    out: list[PairedComparison] = []
    if too_many_pairs(summaries, keys) is not None:
        return out
    for j, va in enumerate(summaries):
        for vb in summaries[:j]:
            if keys[va.variant] != keys[vb.variant]:
                continue
            out.append(compare(records[va.variant], records[vb.variant],
                               variant_a=va.variant, variant_b=vb.variant,
                               planner_a=va.planner, planner_b=vb.planner,
                               converging=va.converging))
    out.sort(key=lambda c: c.converging)  # stable: the scenario's order within a count
    return out


#: The most pairs :func:`paired_comparisons` compares (every two variants of a pairing group:
#: a group of 200 variants has 19 900); a scenario with more is summarised without them.
MAX_PAIRS = 20_000


def too_many_pairs(summaries: list[VariantSummary], keys: dict[str, str]) -> str | None:
    """Why the variants are not compared pair by pair (more than :data:`MAX_PAIRS` pairs of
    equal pairing keys), or ``None``."""
    from collections import Counter

    pairs = sum(g * (g - 1) // 2 for g in Counter(keys[v.variant] for v in summaries).values())
    if pairs <= MAX_PAIRS:
        return None
    return (f"no paired comparisons: the variants make {pairs} comparable pairs, more than "
            f"{MAX_PAIRS}; run fewer variants at once (--variant)")


def store_digest(scenario: Scenario) -> str:
    """The digest a store is keyed by: :func:`~hmapsearch.config.scenario.digest` for ``"store"``
    (every parameter, the seed, the variants, the contents of every file the scenario and its
    variants read, and the package's version: all that determines a trial's result)."""
    return digest(scenario, "store")


def summarise(values_found: list[bool], t_values: list[int], *, variant: str, planner: str,
              converging: int, wall_s: float) -> VariantSummary:
    """``P`` with SciPy's Wilson interval; mean ``T`` with a t interval (cut at 0), median."""
    from scipy import stats

    n = len(values_found)
    k = int(sum(values_found))
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    t_mean = t_med = None
    t_ci = None
    if t_values:
        arr = np.asarray(t_values, dtype=float)
        t_mean = float(arr.mean())
        t_med = float(np.median(arr))
        if arr.size > 1 and arr.std(ddof=1) > 0:
            lo, hi = stats.t.interval(0.95, arr.size - 1, loc=t_mean, scale=stats.sem(arr))
            t_ci = (max(float(lo), 0.0), float(hi))  # T >= 0: the interval cut at zero
        else:
            t_ci = (t_mean, t_mean)
    return VariantSummary(variant=variant, planner=planner, converging=converging, trials=n,
                          found=k, P=k / n if n else math.nan,
                          P_ci95=(float(ci.low), float(ci.high)), T_mean=t_mean,
                          T_median=t_med, T_ci95=t_ci, wall_s=round(wall_s, 3))


def _chunks(indices: Iterator[int], size: int) -> Iterator[list[int]]:
    chunk: list[int] = []
    for i in indices:
        chunk.append(i)
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def _variant_names(scenario: Scenario, variants: list[str] | None) -> list[str | None]:
    """The variants to run, in order, each once (all by default); an unknown one is an error."""
    known = scenario.variant_names()
    if not variants:
        return list(known) or [None]
    if not known:  # its one run, stored and tabled as "default"
        for v in variants:
            scenario.resolve(v)
        return [None]
    index = set(known)
    for v in variants:
        if v not in index:
            raise HmapsearchError(f"--variant: unknown variant {v!r}; known: "
                                  + (", ".join(repr(n) for n in known) or "none"))
    return list(dict.fromkeys(variants))


def _resolve(scenario: Scenario, names: list[str | None]) -> dict[str | None, Scenario]:
    if names == [None]:
        return {None: scenario.resolve(None)}
    index = {v.name: v for v in scenario.variants}
    return {n: scenario.apply_variant(index[n]) for n in names}


def _per_worker_bytes(resolved: dict[str | None, Scenario]) -> int:
    """The largest trial of the variants, by map size and vehicle count."""
    from hmapsearch.common import guards
    from hmapsearch.config.mapkinds import map_kind

    sizes = {}
    for sc in resolved.values():
        v = sc.vehicles
        beliefs = sc.comms.belief_cell_bytes(v.count, v.converging)
        key = (sc.map.kind, sc.map.n, sc.map.file, v.count, beliefs)
        if key not in sizes:
            shape = map_kind(sc.map.kind).shape(sc.map, sc.base_dir)
            sizes[key] = 0 if shape is None else (guards.trial_bytes(*shape, v.count)
                                                  + shape[0] * shape[1] * beliefs)
    return max(sizes.values(), default=0)


def _backend(dask: str | None, workers: int, tasks: int, per_worker: int):
    from hmapsearch.common import guards

    if dask is not None:
        if dask == "local":
            workers = guards.check_workers(workers, tasks, per_worker, "--workers (Dask local)")
        return DaskBackend(dask, workers)
    workers = guards.check_workers(workers, tasks, per_worker)
    return InlineBackend() if workers == 1 else LocalBackend(workers)


def _todo(db: Store, names: list[str | None], trials: int) -> dict[str | None, set[int]]:
    """The trials already stored, per variant (those below ``trials``)."""
    return {v: {i for i in db.done(variant_label(v)) if i < trials} for v in names}


def run_experiment(scenario: Scenario, *, trials: int, variants: list[str] | None = None,
                   workers: int | None = None, store: str | None = None,
                   dask: str | None = None, progress: bool = True,
                   chunk: int = CHUNK) -> ExperimentResult:
    """Run ``trials`` trials of each variant (all by default) and summarise them.

    Args:
        scenario: The scenario, variants unresolved.
        trials: Trials per variant, ``>= 1``.
        variants: Names of the variants to run (each once); default all (or the scenario).
        workers: Local worker processes (default: all cores), never more than there are
            chunks of trials to run.
        store: SQLite file to write each finished trial to; finished trials in it are skipped.
            A store being written by another run is refused, unless nothing is left to run.
        dask: ``"local"`` for a LocalCluster on loopback, or a scheduler address.
        progress: Show a progress bar on stderr.

    Raises:
        HmapsearchError: an unknown variant, ``trials < 1``, a store of another scenario, in
            use or read-only with trials left to run, an unreachable scheduler, a run that
            would not fit in memory. Nothing is written to the store then.
    """
    from hmapsearch.common import guards
    from hmapsearch.planners.registry import code_allowed

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise HmapsearchError(f"--trials must be an integer >= 1, got {trials!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise HmapsearchError(f"--workers must be an integer >= 1, got {workers!r}")
    names = _variant_names(scenario, variants)
    guards.check_runs(trials, len(names))
    resolved = _resolve(scenario, names)
    for name, sc in resolved.items():  # an unknown planner, a bad value or code without
        try:  # consent fails here (the planner: its trial set's), naming the variant
            sc.planner.check(sc.base_dir, load=True)
            if sc.density.module is not None:  # and a density model's module, likewise
                from hmapsearch.config.assemble import own_model_class

                own_model_class(sc.density, sc.base_dir)
        except HmapsearchError as exc:
            if name is None:
                raise
            raise HmapsearchError(f"variant {name!r}: {exc}") from None
    digest = store_digest(scenario)
    db = Store(store, digest, scenario.name)
    try:
        result = _run(scenario, db, names, resolved, trials=trials, workers=workers,
                      dask=dask, progress=progress, chunk=chunk, digest=digest,
                      allow=code_allowed())
    finally:
        db.close()
    return result


def _run(scenario: Scenario, db: Store, names: list[str | None],
         resolved: dict[str | None, Scenario], *, trials: int, workers: int | None,
         dask: str | None, progress: bool, chunk: int, digest: str, allow: bool
         ) -> ExperimentResult:
    result = ExperimentResult(scenario=scenario)
    t_start = time.perf_counter()
    done = _todo(db, names, trials)
    if any(len(d) < trials for d in done.values()):
        if db.readonly:
            left = sum(trials - len(d) for d in done.values())
            raise HmapsearchError(f"--store {str(db.path)!r} is read-only, and {left} trial(s) "
                                  "are still to run: make it writable, or use another store")
        if not db.lock():
            raise HmapsearchError(f"--store {str(db.path)!r} is in use by another run: wait "
                                  "for it to finish (then this command resumes), or use "
                                  "another store file")
        done = _todo(db, names, trials)  # what that run may have added meanwhile
    result.skipped = sum(len(d) for d in done.values())
    total = len(names) * trials - result.skipped
    tasks = ((v, c) for v in names
             for c in _chunks((i for i in range(trials) if i not in done[v]), chunk))
    if total:
        ntasks = sum(math.ceil((trials - len(d)) / chunk) for d in done.values())
        backend = _backend(dask, cores(workers), ntasks,
                           _per_worker_bytes(resolved))
        _drive(backend, tasks, db, result, scenario, total=total, progress=progress,
               digest=digest, allow=allow)
    _summarise_into(result, {variant_label(v): db.rows(variant_label(v), trials)
                             for v in names}, names, resolved)
    result.wall_s = time.perf_counter() - t_start
    return result


def summarise_records(scenario: Scenario, records: Mapping[str, list[dict[str, object]]],
                      variants: list[str] | None = None) -> ExperimentResult:
    """:func:`run_experiment`'s result for these records (by variant label, in trial order)."""
    result, names = ExperimentResult(scenario=scenario), _variant_names(scenario, variants)
    _summarise_into(result, records, names, _resolve(scenario, names))
    return result


def _summarise_into(result: ExperimentResult, records: Mapping[str, Iterable[dict[str, object]]],
                    names: list[str | None], resolved: dict[str | None, Scenario]) -> None:
    """Every variant's records and summary, and the paired comparisons."""
    for v in names:
        sc = resolved[v]
        rows = list(records[variant_label(v)])
        result.records[variant_label(v)] = rows
        result.variants.append(summarise(
            [bool(r["found"]) for r in rows], [int(r["T"]) for r in rows if r["found"]],
            variant=variant_label(v), planner=sc.planner.name, converging=sc.vehicles.converging,
            wall_s=sum(float(r.get("seconds", 0.0)) for r in rows)))
    keys = {variant_label(v): _pair_key(resolved[v]) for v in names}
    result.comparisons = paired_comparisons(result.variants, result.records, keys)
    result.notes = [n for n in (too_many_pairs(result.variants, keys),) if n is not None]


def _drive(backend, tasks: Iterator[tuple[str | None, list[int]]], db: Store,
           result: ExperimentResult, scenario: Scenario, *, total: int, progress: bool,
           digest: str, allow: bool) -> None:
    """Keep the backend busy with chunks; store each finished chunk at once."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="trial", desc=scenario.name, leave=False, smoothing=0.1)
    window = max(2 * backend.workers, 2)
    pending: set = set()
    chunks = 0
    dask_mode = isinstance(backend, DaskBackend)
    try:
        while True:
            while len(pending) < window:
                nxt = next(tasks, None)
                if nxt is None:
                    break
                pending.add(backend.submit(run_chunk, scenario, nxt[0], nxt[1], digest,
                                           allow))
            if not pending:
                break
            done_set, pending = wait_any(pending, dask_mode)
            for fut in done_set:
                rows = fut.result()
                db.add(rows)
                result.ran += len(rows)
                chunks += 1
                if bar is not None:
                    bar.update(len(rows))
                    if chunks == backend.workers:
                        restart_rate(bar)  # each worker's first chunk compiled or loaded kernels
    except BaseException as exc:
        backend.close(cancel=True)
        if bar is not None:
            bar.close()
        if isinstance(exc, BrokenProcessPool):  # met by a submit or by a result
            raise HmapsearchError(
                "a worker process died (killed, or out of memory); the trials finished before "
                "stay in the store: the same command resumes") from None
        raise
    backend.close()
    if bar is not None:
        bar.close()


def restart_rate(bar) -> None:
    """Count a tqdm bar's rate, and so its ETA, from now on, keeping its count: the time of
    the first chunks (kernels compiled or loaded in each worker) says nothing about the rest."""
    done = bar.n
    bar.refresh = lambda *args, **kwargs: None  # reset() would show a count of 0 for a moment
    try:
        bar.reset(total=bar.total)
    finally:
        del bar.refresh
    bar.initial = bar.n = bar.last_print_n = done
    bar.refresh()


def format_table(result: ExperimentResult) -> str:
    """The summary as a plain-text table."""
    wv = max([22, *(len(v.variant) for v in result.variants)])
    wp = max([16, *(len(v.planner) for v in result.variants)])
    head = (f"{'variant':<{wv}} {'planner':<{wp}} {'conv':>4} {'trials':>6} {'found':>5} "
            f"{'P':>6} {'P 95% CI':>15} {'T mean':>7} {'T med':>6} {'T 95% CI':>15} "
            f"{'wall s':>7}")
    lines = [f"{result.scenario.name}: {len(result.variants)} variant(s), seed "
             f"{result.scenario.run.seed}", head, "-" * len(head)]

    def f(x, w, d=1):
        return f"{'-':>{w}}" if x is None else f"{x:>{w}.{d}f}"

    for v in result.variants:
        pci = f"[{v.P_ci95[0]:.2f}, {v.P_ci95[1]:.2f}]"
        tci = "-" if v.T_ci95 is None else f"[{v.T_ci95[0]:.1f}, {v.T_ci95[1]:.1f}]"
        lines.append(f"{v.variant:<{wv}} {v.planner:<{wp}} {v.converging:>4} {v.trials:>6} "
                     f"{v.found:>5} {v.P:>6.2f} {pci:>15} {f(v.T_mean, 7)} {f(v.T_median, 6)} "
                     f"{tci:>15} {v.wall_s:>7.2f}")
    if result.comparisons:
        lines += ["", format_comparisons(result.comparisons)]
    lines += [f"note: {n}" for n in result.notes]
    return "\n".join(lines)


def format_comparisons(comparisons: list[PairedComparison]) -> str:
    """The paired comparisons as a plain-text table (differences ``a - b``)."""
    wv = max([18, *(len(c.variant_a) for c in comparisons),
              *(len(c.variant_b) for c in comparisons)])
    head = (f"{'a':<{wv}} {'b':<{wv}} {'pairs':>5} {'a only':>6} {'b only':>6} "
            f"{'McNemar p':>9} {'P a-b':>6} {'95% CI':>15} {'both':>5} {'T a-b':>7} "
            f"{'95% CI':>15}")
    lines = ["paired comparisons (trial i of every variant meets the same target; "
             "T over the trials both found):", head, "-" * len(head)]
    for c in comparisons:
        pci = f"[{c.dP_ci95[0]:+.2f}, {c.dP_ci95[1]:+.2f}]"
        dt = "-" if c.dT_mean is None else f"{c.dT_mean:+.1f}"
        tci = "-" if c.dT_ci95 is None else f"[{c.dT_ci95[0]:+.1f}, {c.dT_ci95[1]:+.1f}]"
        lines.append(f"{c.variant_a:<{wv}} {c.variant_b:<{wv}} {c.n:>5} {c.b:>6} {c.c:>6} "
                     f"{c.p_mcnemar:>9.3g} {c.dP:>+6.2f} {pci:>15} {c.dT_n:>5} {dt:>7} "
                     f"{tci:>15}")
    return "\n".join(lines)
