"""``hmapsearch reproduce particles``: the particle density against the paper's diffusion.

The studies are the shipped scenarios ``particles/table1`` and ``particles/table2``
(``scenarios/particles/``): the paper's Tables I and II with every variant named
``group/method/converging``. The groups are the target readings with particles of the same
motion (``heading``, ``road``) and the mismatches (``road-vs-heading``: a road driver searched
with random-heading particles; ``fast``: a target at twice the speed prior's top speed). The
methods are :data:`METHODS`.

Each group's table gives ``P`` and ``T`` per method and row, and every particle method paired
against the diffusion PPP and exhaustive-road of the same target (:data:`BASELINE_GROUP`).
:func:`claims` checks the issue's claims — "beats" means ``P`` higher with the exact McNemar
``p < 0.05`` and, for ``T``, the paired 95 % interval of ``T_a - T_b`` over the trials both
found below zero — and says "holds" or "does not hold" with the figures.
"""

from __future__ import annotations

import dataclasses

from hmapsearch.experiments.stats import PairedComparison, compare
from hmapsearch.experiments.trends import Trend as Claim

#: The studies, by the shipped scenario's name; ``reproduce mixture`` runs the mixture's.
STUDIES = ("particles/table1", "particles/table2")
MIXTURE_STUDY = "mixture/table2"
MIXTURE_STUDIES = (MIXTURE_STUDY,)
TITLES = {"particles/table1": "Table I: roads 1 footprint wide",
          "particles/table2": "Table II: roads 4 footprints wide",
          MIXTURE_STUDY: "Table II: the mixture density against the particles"}
#: The seeds on which each study's own settings were chosen (by a ``"..."`` study), beside
#: the seed it reports on (its ``run.seed``): a study reports on a held-out seed when its
#: seed is none of them.
TUNED_ON = {"particles/table1": ((2004, "the particle count, particles/count, and the "
                                        "scoring, particles/scoring"),),
            "particles/table2": ((2004, "the particle count, particles/count, and the "
                                        "scoring, particles/scoring"),),
            MIXTURE_STUDY: ((3141, "the mixture's components, particle counts and kernel, "
                                   "by the forecast scores; how many particles its clouds "
                                   "hold and its planners read, by P"),
                            (2718, "the same, by the forecast scores"))}
#: Where a study that is not held out is compared on a held-out seed, if anywhere.
HELD_OUT_ELSEWHERE = {
    "particles/table1": "The shipped scenario reports on seed 5119, which no choice used "
                        "(`make results`)",
    "particles/table2": "Its time-indexed particle, diffusion and exhaustive-road rows are "
                        "re-run on the report seed 5119 in the mixture block "
                        "(`hmapsearch reproduce mixture`), and the shipped scenario reports on "
                        "5119"}
#: The search methods of a group, in the tables' order.
METHODS = ("ppp-diffusion", "ppp-particles", "ppp-ti-particles", "beam-particles",
           "exhaustive-road", "exhaustive-expanding")
PARTICLE_METHODS = ("ppp-particles", "ppp-ti-particles", "beam-particles")
#: What every particle method is paired against: the issue's two, the issue's claims are
#: checked on them; and the other exhaustive reading, shown beside them.
BASELINES = ("ppp-diffusion", "exhaustive-road")
SHOWN = (*BASELINES, "exhaustive-expanding")
#: Groups: (true target, particles' motion, where the baselines of this target live).
GROUPS = {"heading": ("random-heading", "random-heading", "heading"),
          "road": ("road", "road", "road"),
          "road-vs-heading": ("road", "random-heading", "road"),
          "fast": ("random-heading at 0.3 cells per step", "random-heading, speed prior "
                   "0.05-0.15", "fast")}
ROWS = (1, 2, 3)
ALPHA = 0.05


def variant(group: str, method: str, converging: int) -> str:
    return f"{group}/{method}/{converging}"


def pair(result, a: str, b: str) -> PairedComparison | None:
    """Variant ``a`` against ``b`` trial by trial (``None`` when either is not in ``result``)."""
    ra, rb = result.records.get(a), result.records.get(b)
    if not ra or not rb:
        return None
    conv = int(a.rsplit("/", 1)[1])
    return compare(ra, rb, variant_a=a, variant_b=b, converging=conv)


def beats_p(c: PairedComparison | None) -> bool:
    return c is not None and c.dP > 0 and c.p_mcnemar < ALPHA


def beats_t(c: PairedComparison | None) -> bool:
    return c is not None and c.dT_ci95 is not None and c.dT_ci95[1] < 0


def _pct(x: float) -> str:
    return f"{x:.0%}"


def _p_t(v) -> str:
    """``P (95 % CI) | T (95 % CI)`` of one variant's summary."""
    t = "—" if v.T_mean is None else f"{v.T_mean:.1f}"
    if v.T_ci95 is not None:
        t += f" ({v.T_ci95[0]:.1f}-{v.T_ci95[1]:.1f})"
    return f"{_pct(v.P)} ({_pct(v.P_ci95[0])}-{_pct(v.P_ci95[1])}) | {t}"


def _summaries(result) -> dict[str, object]:
    return {v.variant: v for v in result.variants}


def versus(c: PairedComparison | None) -> str:
    """A paired comparison in a table cell: ΔP, McNemar p, ΔT and its 95 % interval."""
    if c is None:
        return "—"
    dt = "—" if c.dT_mean is None else f"{c.dT_mean:+.1f}"
    if c.dT_ci95 is not None:
        dt += f" ({c.dT_ci95[0]:+.1f} to {c.dT_ci95[1]:+.1f})"
    return f"{c.dP:+.0%}, p {c.p_mcnemar:.2g}; ΔT {dt}"


def seeds_line(name: str, seed: int) -> str:
    """The sentence that says which seeds chose a study's settings and which it reports on."""
    tuned = TUNED_ON.get(name, ())
    which = "; ".join(f"{s} ({why})" for s, why in tuned) or "none"
    held = ("a seed that no choice used" if all(s != seed for s, _ in tuned)
            else "**not held out**: a setting was chosen on this seed")
    line = f"Report seed {seed}, {held}. Tuning seeds: {which}."
    if name in HELD_OUT_ELSEWHERE and held.startswith("**"):
        line += f" {HELD_OUT_ELSEWHERE[name]}."
    return line


def markdown(name: str, result, clock: str, seed: int) -> str:
    """One study's tables as Markdown: a table per group, rows by converging count."""
    if name == MIXTURE_STUDY:
        return mixture_markdown(name, result, clock, seed)
    out = [f"### Particles — {TITLES[name]}", "", seeds_line(name, seed), "",
           f"T in steps on the `{clock}` clock, over the trials that found the target. Each "
           "particle method is paired trial by trial against the diffusion PPP and both "
           "exhaustive readings that met the same target: ΔP (exact McNemar p) and the mean "
           "ΔT over the trials both found (95 % CI); negative ΔT is faster.", ""]
    by = _summaries(result)
    for group, (truth, motion, base) in GROUPS.items():
        present = [m for m in METHODS if variant(group, m, 1) in by]
        if not present:
            continue
        out += [f"#### Target {truth}; particles {motion} (`{group}/...`)", ""]
        out += _method_table(result, by, group, present, PARTICLE_METHODS, base, SHOWN)
    return "\n".join(out)


def _method_table(result, by: dict, group: str, methods, compared, base: str,
                  shown) -> list[str]:
    """One target group's table: a row per converging count and method of ``methods``; those
    in ``compared`` paired against the methods ``shown`` of group ``base``."""
    out = ["| converging | method | P (95 % CI) | T (95 % CI) | "
           + " | ".join(f"vs {b}" for b in shown) + " |",
           "|---|---|---|---|" + "---|" * len(shown)]
    for conv in ROWS:
        for m in methods:
            v = by.get(variant(group, m, conv))
            if v is None:
                continue
            vs = [""] * len(shown)
            if m in compared:
                vs = [versus(pair(result, v.variant, variant(base, b, conv))) for b in shown]
            out.append(f"| {conv} | {m} | {_p_t(v)} | " + " | ".join(vs) + " |")
    return [*out, ""]


def _table(study: str) -> str:
    return TITLES[study].split(":")[0]


def _row_figures(conv: int, comps: dict[str, PairedComparison | None]) -> str:
    parts = []
    for b, c in comps.items():
        if c is None:
            parts.append(f"{b} missing")
            continue
        t = "—" if c.dT_ci95 is None else f"{c.dT_ci95[0]:+.1f} to {c.dT_ci95[1]:+.1f}"
        parts.append(f"vs {b} ΔP {c.dP:+.0%} p {c.p_mcnemar:.2g}, ΔT {t}")
    return f"{conv}: " + "; ".join(parts)


def _rows(flags: dict[int, bool], want: bool) -> str:
    rows = [str(k) for k, v in flags.items() if v == want]
    return ", ".join(rows) if rows else "none"


def _beats_everywhere(name: str, result, group: str, method: str) -> Claim:
    truth, _, base = GROUPS[group]
    on_p, on_t, figs = {}, {}, []
    for conv in ROWS:
        comps = {b: pair(result, variant(group, method, conv), variant(base, b, conv))
                 for b in BASELINES}
        on_p[conv] = all(beats_p(c) for c in comps.values())
        on_t[conv] = all(beats_t(c) for c in comps.values())
        figs.append(_row_figures(conv, comps))
    holds = all(on_p.values()) and all(on_t.values())
    verdict = (f"P: beats both in rows {_rows(on_p, True)}, not in {_rows(on_p, False)}; "
               f"T: in rows {_rows(on_t, True)}, not in {_rows(on_t, False)}")
    return Claim(number=0, claim=f"{method} beats {' and '.join(BASELINES)} on P and on T in "
                 f"every row, target {truth}", reading=_table(name), holds=holds,
                 figures=f"{verdict} — rows " + " | ".join(figs))


def _mismatch(name: str, result, group: str, method: str) -> Claim:
    truth, motion, base = GROUPS[group]
    ok, figs = True, []
    for conv in (2, 3):
        c = pair(result, variant(group, method, conv), variant(base, "exhaustive-road", conv))
        ok &= beats_p(c)
        figs.append(_row_figures(conv, {"exhaustive-road": c}))
    return Claim(claim=f"with a wrong model ({group}: target {truth}, particles {motion}) "
                 f"{method} beats exhaustive-road on P at 2 and 3 converging", number=0,
                 reading=_table(name), holds=ok, figures=" | ".join(figs))


def claims(done: dict[str, tuple[object, object]]) -> list[Claim]:
    """The issue's claims on every study run (``{name: (scenario, result)}``), numbered."""
    out = []
    for name, (_, result) in done.items():
        if name == MIXTURE_STUDY:
            out += mixture_claims(name, result)
            continue
        out += [_beats_everywhere(name, result, g, "ppp-ti-particles")
                for g in ("road", "heading")]
        out += [_mismatch(name, result, g, m) for g in ("road-vs-heading", "fast")
                for m in ("ppp-particles", "ppp-ti-particles")]
    return [dataclasses.replace(c, number=i) for i, c in enumerate(out, start=1)]


#: The mixture study's groups: the target (the particles of the target's own motion; the
#: mixture reads no ``density.motion``), and its methods in the tables' order.
MIXTURE_GROUPS = {"heading": "random-heading", "road": "road",
                  "fast": "random-heading at 0.3 cells per step (twice the top of the speed "
                          "prior 0.05-0.15: a motion mismatch)"}
MIXTURE_METHODS = ("ppp-ti-mixture", "ppp-ti-particles", "ppp-diffusion", "exhaustive-road")
#: What the mixture is paired against: today's 1000-particle cloud first.
MIXTURE_VS = MIXTURE_METHODS[1:]
#: The issue's bound: the mixture's P at most this far below the cloud's in any row.
MARGIN = 0.02


def mixture_markdown(name: str, result, clock: str, seed: int) -> str:
    """The mixture study's tables: a table per group, the mixture paired with the others."""
    out = [f"### Mixture — {TITLES[name]}", "", seeds_line(name, seed), "",
           f"T in steps on the `{clock}` clock, over the trials that found the target. "
           "Time-indexed PPP on the mixture (`density.model = \"mixture\"`, its default "
           "components) is paired trial by trial against today's time-indexed PPP on 1000 "
           "particles of the target's own motion, the diffusion PPP and exhaustive-road that "
           "met the same target: ΔP (exact McNemar p) and the mean ΔT over the trials both "
           "found (95 % CI); negative ΔT is faster.", ""]
    by = _summaries(result)
    for group, truth in MIXTURE_GROUPS.items():
        if variant(group, MIXTURE_METHODS[0], 1) not in by:
            continue
        out += [f"#### Target {truth} (`{group}/...`)", ""]
        out += _method_table(result, by, group, MIXTURE_METHODS, MIXTURE_METHODS[:1], group,
                             MIXTURE_VS)
    return "\n".join(out)


def _paired(c: PairedComparison | None, b: str) -> str:
    if c is None:
        return f"{b} missing"
    dt = "—" if c.dT_mean is None else f"{c.dT_mean:+.1f}"
    if c.dT_ci95 is not None:
        dt += f" ({c.dT_ci95[0]:+.1f} to {c.dT_ci95[1]:+.1f})"
    return (f"vs {b} ΔP {c.dP:+.1%} (95 % CI {c.dP_ci95[0]:+.1%} to {c.dP_ci95[1]:+.1%}), "
            f"McNemar p {c.p_mcnemar:.2g}, ΔT {dt} over {c.dT_n} both found")


def mixture_claims(name: str, result) -> list[Claim]:
    """The issue's P claims on the mixture study, one per row: the mixture's P not lower than
    the cloud's by more than :data:`MARGIN` (the paired ΔP), both readings; and the mixture
    beating ``exhaustive-road`` and the diffusion PPP on P (ΔP > 0, McNemar p < 0.05) at 2 and
    3 converging, for every target."""
    mix, cloud = MIXTURE_METHODS[0], MIXTURE_VS[0]
    out = []
    for group in ("road", "heading"):
        for conv in ROWS:
            c = pair(result, variant(group, mix, conv), variant(group, cloud, conv))
            out.append(Claim(number=0, claim=f"{mix} P not lower than {cloud}' by more than "
                             f"{MARGIN * 100:g} points, {conv} converging, target "
                             f"{MIXTURE_GROUPS[group]}", reading=_table(name),
                             holds=c is not None and c.dP >= -MARGIN, figures=_paired(c, cloud)))
    for group in ("fast", "road", "heading"):
        for conv in (2, 3):
            comps = {b: pair(result, variant(group, mix, conv), variant(group, b, conv))
                     for b in ("exhaustive-road", "ppp-diffusion")}
            out.append(Claim(number=0, claim=f"{mix} beats exhaustive-road and ppp-diffusion on "
                             f"P, {conv} converging, target {MIXTURE_GROUPS[group]}",
                             reading=_table(name),
                             holds=all(beats_p(c) for c in comps.values()),
                             figures="; ".join(_paired(c, b) for b, c in comps.items())))
    return out
