"""The particle studies' tables and claims (``hmapsearch reproduce particles``), on records
made up so that the answer is known."""

from __future__ import annotations

import numpy as np

from hmapsearch import particle_results as pr
from hmapsearch.experiment import ExperimentResult, summarise
from hmapsearch.studies import study_scenario

N = 200


def _records(p_found: float, t: float, rng) -> list[dict[str, object]]:
    found = rng.random(N) < p_found
    return [{"trial": i, "found": bool(f), "T": int(t + rng.integers(0, 5)) if f else None}
            for i, f in enumerate(found)]


def _result(levels: dict[str, tuple[float, float]], groups=("road", "heading")):
    """Every group x method x row, each method found with probability / mean T ``levels``."""
    rng = np.random.default_rng(3)
    sc = study_scenario("particles/table2")
    res = ExperimentResult(scenario=sc)
    for g in groups:
        for conv in pr.ROWS:
            for m in pr.METHODS:
                name = pr.variant(g, m, conv)
                recs = _records(*levels[m], rng)
                res.records[name] = recs
                res.variants.append(summarise(
                    [bool(r["found"]) for r in recs], [r["T"] for r in recs if r["found"]],
                    variant=name, planner=m.split("-")[0], converging=conv, wall_s=0.0))
    return sc, res


GOOD = {"ppp-diffusion": (0.5, 60), "ppp-particles": (0.7, 40), "ppp-ti-particles": (0.95, 20),
        "beam-particles": (0.9, 25), "exhaustive-road": (0.4, 80),
        "exhaustive-expanding": (0.45, 70)}


def _claim(claims, start: str):
    return next(c for c in claims if c.claim.startswith(start))


def test_a_method_that_beats_both_baselines_in_every_row_holds():
    claims = pr.claims({"particles/table2": _result(GOOD)})
    c = _claim(claims, "ppp-ti-particles beats ppp-diffusion and exhaustive-road")
    assert c.holds, c.line()
    assert "not in none" in c.figures


def test_a_tie_at_the_ceiling_does_not_count_as_beating():
    """Both at P = 100 %: faster, but not more often found; the claim says which rows fail."""
    levels = {**GOOD, "ppp-diffusion": (1.0, 60), "ppp-ti-particles": (1.0, 20)}
    claims = pr.claims({"particles/table2": _result(levels)})
    c = _claim(claims, "ppp-ti-particles beats ppp-diffusion and exhaustive-road")
    assert not c.holds
    assert "P: beats both in rows none, not in 1, 2, 3" in c.figures
    assert "T: in rows 1, 2, 3, not in none" in c.figures


def test_slower_but_as_often_is_not_beating_on_t():
    levels = {**GOOD, "ppp-ti-particles": (0.95, 90)}
    c = _claim(pr.claims({"particles/table2": _result(levels)}), "ppp-ti-particles beats")
    assert not c.holds and "T: in rows none" in c.figures


def test_mismatch_claims_pair_against_the_same_targets_exhaustive_search():
    """road-vs-heading particles meet the road target: exhaustive-road of group ``road``."""
    sc, res = _result(GOOD, groups=("road", "heading", "road-vs-heading"))
    c = _claim(pr.claims({"particles/table2": (sc, res)}),
               "with a wrong model (road-vs-heading")
    assert c.holds, c.line()
    # make the road group's exhaustive search find everything: the mismatch no longer beats it
    rng = np.random.default_rng(5)
    for conv in (2, 3):
        res.records[pr.variant("road", "exhaustive-road", conv)] = _records(1.0, 10, rng)
    c = _claim(pr.claims({"particles/table2": (sc, res)}),
               "with a wrong model (road-vs-heading")
    assert not c.holds


def test_markdown_has_a_row_per_method_and_count_with_its_pairings():
    _, res = _result(GOOD)
    md = pr.markdown("particles/table2", res, "reach")
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(rows) == 2 * 3 * len(pr.METHODS)
    ti = [ln for ln in rows if "| ppp-ti-particles |" in ln]
    assert len(ti) == 6 and all(ln.count("p ") == 3 for ln in ti)  # three pairings each
    assert all(ln.endswith("|  |  |  |") for ln in rows if "| exhaustive-road |" in ln)


def test_the_studies_are_shipped_scenarios_with_every_group_and_method():
    for name in pr.STUDIES:
        names = set(study_scenario(name).variant_names())
        for g in ("road", "heading"):
            for m in pr.METHODS:
                for conv in pr.ROWS:
                    assert pr.variant(g, m, conv) in names
        for g in ("road-vs-heading", "fast"):
            for m in ("ppp-particles", "ppp-ti-particles"):
                assert {pr.variant(g, m, c) for c in pr.ROWS} <= names
        assert {pr.variant("fast", b, c) for b in pr.BASELINES for c in pr.ROWS} <= names
