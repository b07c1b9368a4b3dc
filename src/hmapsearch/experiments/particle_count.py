"""Choose the particle density's default count ``density.particles`` from the figures of
``scenarios/particles/count.toml``, by a stated rule, and print them as a Markdown table.

    hmapsearch mc scenarios/particles/count.toml --trials 1000 --workers 2 --json > count.json
    python -m hmapsearch.experiments.particle_count count.json

The variants are named ``<table>/<reading>/<N>``; a *group* is one table and one reading (the
counts of a group met the same targets, trial by trial). The rule: in each group the *best*
count is the one with the highest ``P`` (the smallest such count on a tie). A count ``N`` is
*adequate* in a group when it is the best, or when

- its ``P`` is not significantly below the best's: the exact McNemar test of the two, paired
  trial by trial, gives ``p >= 0.05`` (or ``N``'s ``P`` is not lower), and
- its ``T`` is not significantly above the best's: the 95 % interval of the mean paired
  difference ``T_N - T_best`` (the trials both found) reaches down to zero or below.

The chosen default is the smallest ``N`` adequate in every group.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ALPHA = 0.05


@dataclass(frozen=True, kw_only=True, slots=True)
class Row:
    """One count of one group, against the group's best count."""

    group: str
    count: int
    summary: Mapping[str, Any]
    vs_best: Mapping[str, Any] | None  # the paired comparison with the best (None: the best)
    adequate: bool


def _split(variant: str) -> tuple[str, int]:
    group, _, count = variant.rpartition("/")
    if not group or not count.isdigit():
        raise ValueError(f"variant {variant!r}: expected '<table>/<reading>/<N>'")
    return group, int(count)


def _pair(comparisons: Sequence[Mapping[str, Any]], a: str, b: str) -> Mapping[str, Any]:
    """The comparison of ``a`` against ``b`` (differences ``a - b``), whichever way stored."""
    for c in comparisons:
        if (c["variant_a"], c["variant_b"]) == (a, b):
            return c
        if (c["variant_a"], c["variant_b"]) == (b, a):
            def neg(x: float | None) -> float | None:
                return None if x is None else 0.0 - x  # 0.0 - 0.0 is 0.0, -0.0 is not

            lo, hi = c["dP_ci95"]
            t_ci = c["dT_ci95"]
            return {**c, "variant_a": a, "variant_b": b, "b": c["c"], "c": c["b"],
                    "dP": neg(c["dP"]), "dP_ci95": [neg(hi), neg(lo)],
                    "dT_mean": neg(c["dT_mean"]),
                    "dT_ci95": None if t_ci is None else [neg(t_ci[1]), neg(t_ci[0])]}
    raise ValueError(f"no paired comparison of {a!r} and {b!r} in the figures")


def adequate(vs_best: Mapping[str, Any]) -> bool:
    """The rule for one count against its group's best (``vs_best``: count minus best)."""
    p_ok = vs_best["dP"] >= 0 or vs_best["p_mcnemar"] >= ALPHA
    t_ci = vs_best["dT_ci95"]
    t_ok = t_ci is None or t_ci[0] <= 0
    return p_ok and t_ok


def rows(figures: Mapping[str, Any]) -> list[Row]:
    """Every count of every group with its verdict, in the order of the figures."""
    groups: dict[str, dict[int, Mapping[str, Any]]] = {}
    for v in figures["variants"]:
        group, count = _split(v["variant"])
        groups.setdefault(group, {})[count] = v
    out = []
    for group, by_count in groups.items():
        best = max(sorted(by_count), key=lambda n: by_count[n]["P"])
        for count, v in by_count.items():
            vs = None if count == best else _pair(figures["comparisons"], v["variant"],
                                                  by_count[best]["variant"])
            out.append(Row(group=group, count=count, summary=v, vs_best=vs,
                           adequate=vs is None or adequate(vs)))
    return out


def choose(table: Sequence[Row]) -> int | None:
    """The smallest count adequate in every group (``None`` when there is none)."""
    counts = sorted({r.count for r in table})
    ok = [n for n in counts if all(r.adequate for r in table if r.count == n)]
    return ok[0] if ok else None


def markdown(table: Sequence[Row]) -> str:
    """The figures: ``P`` with its Wilson interval, mean ``T``, the paired tests against the
    group's best, milliseconds of wall time per trial."""
    lines = ["| group | N | P (95 % CI) | mean T (95 % CI) | vs best: McNemar p | "
             "T − T_best (95 % CI) | ms / trial | adequate |",
             "|---|---:|---|---|---:|---|---:|---|"]
    for r in table:
        s = r.summary
        t = "–" if s["T_mean"] is None else (
            f"{s['T_mean']:.1f}" + ("" if s["T_ci95"] is None else
                                   f" ({s['T_ci95'][0]:.1f}–{s['T_ci95'][1]:.1f})"))
        if r.vs_best is None:
            p, dt = "best", "–"
        else:
            c = r.vs_best
            p = f"{c['p_mcnemar']:.2g}"
            dt = "–" if c["dT_mean"] is None else (
                f"{c['dT_mean']:+.1f}" + ("" if c["dT_ci95"] is None else
                                          f" ({c['dT_ci95'][0]:+.1f} to {c['dT_ci95'][1]:+.1f})"))
        ms = 1e3 * s["wall_s"] / s["trials"]
        lines.append(f"| {r.group} | {r.count} | {s['P']:.3f} ({s['P_ci95'][0]:.3f}–"
                     f"{s['P_ci95'][1]:.3f}) | {t} | {p} | {dt} | {ms:.1f} | "
                     f"{'yes' if r.adequate else 'no'} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("figures", help="the JSON of `hmapsearch mc ... --json` ('-': stdin)")
    args = ap.parse_args(argv)
    try:
        text = sys.stdin.read() if args.figures == "-" else Path(args.figures).read_text()
        table = rows(json.loads(text))
    except (OSError, ValueError, KeyError) as exc:
        print(f"hmapsearch: error: {exc}", file=sys.stderr)
        return 2
    print(markdown(table))
    n = choose(table)
    print()
    print("no count is adequate in every group" if n is None else
          f"chosen: density.particles = {n} (the smallest count adequate in every group)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
