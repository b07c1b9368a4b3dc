"""The paper's five conclusions (section V), checked against our tables: each a line "holds" or
"does not hold" with the figures behind it.

1. The wider the roads, the longer the search (Table II against Table I).
2. The more converging UAVs, the shorter the search.
3. The slower the target against the UAVs, the shorter the search (a speed sweep).
4. With one converging UAV, PPP takes less time than exhaustive search and finds the target
   more often (the paper: 33 % less time, twice the probability).
5. With two or three converging UAVs, PPP takes less time and finds more often (the paper:
   about 30 % less time, 10 % more probability).

Orderings of ``T`` between configurations (1-3) compare mean ``T`` over the found trials.
PPP against exhaustive search (4-5) is paired — trial ``i`` of both meets the same target —
and takes the better of the exhaustive readings on ``P`` in each row: ``P`` must be higher with
the exact McNemar ``p < 0.05`` and ``T`` lower with the paired 95 % interval of the difference
below zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

EXHAUSTIVE = ("exhaustive-road", "exhaustive-expanding")
ALPHA = 0.05


@dataclass(frozen=True, kw_only=True, slots=True)
class Trend:
    """One conclusion, checked for one target reading."""

    number: int
    claim: str
    reading: str
    holds: bool
    figures: str

    def line(self) -> str:
        return (f"{self.number}. {self.claim} [{self.reading}]: "
                f"{'holds' if self.holds else 'does not hold'} — {self.figures}")


def _t(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def _find(rows, **key):
    for r in rows:
        if all(r.get(k) == v for k, v in key.items()):
            return r
    return None


def _series(rows, planner: str, table: str, reading: str) -> list:
    return [(_find(rows, planner=planner, table=table, reading=reading, converging=c) or {})
            .get("T") for c in (1, 2, 3)]


def _decreasing(ts: Sequence) -> bool:
    return all(a is not None for a in ts) and all(a > b for a, b in pairwise(ts))


def wider_roads(rows, reading: str, planners: Sequence[str]) -> Trend:
    pairs, parts = [], []
    for p in planners:
        a, b = _series(rows, p, "table1", reading), _series(rows, p, "table2", reading)
        pairs += [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
        parts.append(f"{p} {'/'.join(map(_t, a))} → {'/'.join(map(_t, b))}")
    ok = bool(pairs) and all(y > x for x, y in pairs)
    return Trend(number=1, claim="wider roads take longer (mean T, Table I → II, 1/2/3 UAVs)",
                 reading=reading, holds=ok, figures="; ".join(parts))


def more_uavs(rows, reading: str, planners: Sequence[str]) -> Trend:
    ok, parts = True, []
    for t in ("table1", "table2"):
        for p in planners:
            ts = _series(rows, p, t, reading)
            ok &= _decreasing(ts)
            parts.append(f"{t} {p} {'/'.join(map(_t, ts))}")
    return Trend(number=2, claim="more converging UAVs find it sooner (mean T, 1/2/3 UAVs)",
                 reading=reading, holds=ok, figures="; ".join(parts))


def slower_target(speed_rows, reading: str, speeds: Sequence[float]) -> Trend:
    ok, parts = bool(speed_rows), []
    keys = sorted({(r["table"], r["planner"], r["converging"]) for r in speed_rows
                   if r["reading"] == reading})
    for t, p, c in keys:
        ts = [(_find(speed_rows, table=t, planner=p, converging=c, reading=reading,
                     speed=s) or {}).get("T") for s in speeds]
        ok &= all(x is not None for x in ts) and all(a < b for a, b in pairwise(ts))
        parts.append(f"{t} {p}/{c} {'/'.join(map(_t, ts))}")
    sp = "/".join(f"{s:g}" for s in speeds)
    return Trend(number=3, claim=f"a slower target is found sooner (mean T at speeds {sp})",
                 reading=reading, holds=ok, figures="; ".join(parts))


def _best_exhaustive(rows, table, reading, conv):
    cands = [r for r in rows if r["table"] == table and r["reading"] == reading
             and r["converging"] == conv and r["planner"] in EXHAUSTIVE]
    return max(cands, key=lambda r: r["P"]) if cands else None


def _paired(comparisons, table, reading, conv, planner_b):
    for c in comparisons:
        if (c["table"], c["reading"], c["converging"]) != (table, reading, conv):
            continue
        if c["planner_a"] == "ppp" and c["planner_b"] == planner_b:
            return c, 1
        if c["planner_b"] == "ppp" and c["planner_a"] == planner_b:
            return c, -1
    return None, 1


def ppp_beats_exhaustive(rows, comparisons, reading: str, convs: Sequence[int],
                         number: int, claim: str) -> Trend:
    ok, parts = True, []
    for t in ("table1", "table2"):
        for conv in convs:
            ppp = _find(rows, planner="ppp", table=t, reading=reading, converging=conv)
            ex = _best_exhaustive(rows, t, reading, conv)
            if ppp is None or ex is None:
                ok = False
                continue
            c, sign = _paired(comparisons, t, reading, conv, ex["planner"])
            p_ok = c is not None and ppp["P"] > ex["P"] and c["p_mcnemar"] < ALPHA
            ci = None if c is None or c["dT_ci95"] is None else [sign * v for v in c["dT_ci95"]]
            t_ok = ci is not None and max(ci) < 0
            ok &= p_ok and t_ok
            pv = "-" if c is None else f"{c['p_mcnemar']:.2g}"
            dt = "-" if ci is None else f"{min(ci):+.1f} to {max(ci):+.1f}"
            parts.append(f"{t}/{conv}: P {ppp['P']:.0%} vs {ex['planner']} {ex['P']:.0%} "
                         f"(McNemar p {pv}), T {_t(ppp['T'])} vs {_t(ex['T'])} "
                         f"(paired ΔT {dt})")
    return Trend(number=number, claim=claim, reading=reading, holds=ok, figures="; ".join(parts))


def evaluate(rows, comparisons, speed_rows, speeds: Sequence[float],
             readings: Sequence[str]) -> list[Trend]:
    """Every conclusion for every target reading.

    Args:
        rows: Summary rows (``table``, ``reading``, ``planner``, ``converging``, ``T``, ``P``).
        comparisons: Paired comparisons as dicts with ``table`` and ``reading`` added.
        speed_rows: Summary rows of the speed sweep, with ``speed``.
        speeds: The swept speeds, slowest first.
        readings: The target readings, e.g. ``("random-heading", "road")``.
    """
    planners = ("ppp", *EXHAUSTIVE)
    out = []
    for rd in readings:
        out += [
            wider_roads(rows, rd, planners),
            more_uavs(rows, rd, planners),
            slower_target(speed_rows, rd, speeds),
            ppp_beats_exhaustive(rows, comparisons, rd, (1,), 4,
                                 "with 1 converging UAV PPP finds more often and sooner than "
                                 "the better exhaustive search"),
            ppp_beats_exhaustive(rows, comparisons, rd, (2, 3), 5,
                                 "with 2 and 3 converging UAVs PPP finds more often and sooner"),
        ]
    return out
