"""The particle studies' tables and claims (``hmapsearch reproduce particles``), on records
made up so that the answer is known."""

from __future__ import annotations

import numpy as np

from hmapsearch.experiments import particle_results as pr
from hmapsearch.experiments.experiment import ExperimentResult, summarise
from hmapsearch.experiments.studies import study_scenario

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
    md = pr.markdown("particles/table2", res, "reach", 2004)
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


def _found_first(k: int, n: int = N, t: int = 30) -> list[dict[str, object]]:
    """Trials ``0 .. k-1`` found at step ``t``, the rest not: pairs are worked out by hand."""
    return [{"trial": i, "found": i < k, "T": t if i < k else None} for i in range(n)]


def _mixture(found: dict[str, int]) -> tuple[object, ExperimentResult]:
    """The mixture study, every group and row, method ``m`` finding its first ``found[m]``."""
    sc = study_scenario(pr.MIXTURE_STUDY)
    res = ExperimentResult(scenario=sc)
    for g in pr.MIXTURE_GROUPS:
        for conv in pr.ROWS:
            for m in pr.MIXTURE_METHODS:
                name, recs = pr.variant(g, m, conv), _found_first(found[m])
                res.records[name] = recs
                res.variants.append(summarise(
                    [bool(r["found"]) for r in recs], [r["T"] for r in recs if r["found"]],
                    variant=name, planner=m.split("-")[0], converging=conv, wall_s=0.0))
    return sc, res


MIX = {"ppp-ti-mixture": 156, "ppp-ti-particles": 160, "ppp-diffusion": 100,
       "exhaustive-road": 100}


def test_the_mixture_two_points_below_the_cloud_still_holds_and_a_trial_more_does_not():
    """156 against 160 of 200: ΔP = -2 points exactly, the bound; 155: -2.5, past it."""
    claims = pr.claims({pr.MIXTURE_STUDY: _mixture(MIX)})
    lower = [c for c in claims if "not lower than ppp-ti-particles" in c.claim]
    assert len(lower) == 6 and all(c.holds for c in lower), [c.line() for c in lower]
    assert "ΔP -2.0%" in lower[0].figures
    claims = pr.claims({pr.MIXTURE_STUDY: _mixture({**MIX, "ppp-ti-mixture": 155})})
    lower = [c for c in claims if "not lower than ppp-ti-particles" in c.claim]
    assert not any(c.holds for c in lower)
    assert "ΔP -2.5%" in lower[0].figures


def test_the_mixture_beats_a_baseline_only_with_a_significant_gain_over_both():
    claims = pr.claims({pr.MIXTURE_STUDY: _mixture(MIX)})
    beats = [c for c in claims if "beats exhaustive-road and ppp-diffusion" in c.claim]
    assert len(beats) == 6 and all(c.holds for c in beats)  # 156 against 100: b = 56, c = 0
    assert [c.claim.split(", ")[1] for c in beats[:2]] == ["2 converging", "3 converging"]
    assert "0.3 cells per step" in beats[0].claim
    claims = pr.claims({pr.MIXTURE_STUDY: _mixture({**MIX, "ppp-diffusion": 156})})
    beats = [c for c in claims if "beats exhaustive-road and ppp-diffusion" in c.claim]
    assert not any(c.holds for c in beats)  # a tie with the diffusion: ΔP 0


def test_mixture_markdown_pairs_the_mixture_row_with_the_three_others():
    _, res = _mixture(MIX)
    md = pr.markdown(pr.MIXTURE_STUDY, res, "reach", 5119)
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(rows) == 3 * 3 * len(pr.MIXTURE_METHODS)
    mix = [ln for ln in rows if "| ppp-ti-mixture |" in ln]
    assert len(mix) == 9 and all(ln.count("p ") == 3 for ln in mix)
    assert "-2%, p 0.12" in mix[0]  # b = 0, c = 4: exact two-sided p = 2 / 2^4
    assert all(ln.endswith("|  |  |  |") for ln in rows if "| ppp-diffusion |" in ln)


def test_each_study_says_its_report_seed_and_whether_a_choice_used_it():
    assert "Report seed 5119, a seed that no choice used. Tuning seeds: 3141" in \
        pr.seeds_line(pr.MIXTURE_STUDY, 5119)
    assert "not held out" in pr.seeds_line(pr.MIXTURE_STUDY, 2718)
    assert "a seed that no choice used" in pr.seeds_line(pr.MIXTURE_STUDY, 7301)
    assert "not held out" in pr.seeds_line("particles/table2", 2004)


def test_the_mixture_study_is_shipped_on_a_seed_no_choice_used():
    sc = study_scenario(pr.MIXTURE_STUDY)
    assert sc.run.seed not in {s for s, _ in pr.TUNED_ON[pr.MIXTURE_STUDY]}
    assert set(sc.variant_names()) == {pr.variant(g, m, c) for g in pr.MIXTURE_GROUPS
                                       for m in pr.MIXTURE_METHODS for c in pr.ROWS}
    mix = sc.resolve(pr.variant("fast", "ppp-ti-mixture", 2))
    assert (mix.target.speed, mix.density.model, mix.vehicles.converging) == (0.3, "mixture", 2)
    assert not mix.density.components  # the shipped default components
    cloud = sc.resolve(pr.variant("road", "ppp-ti-particles", 1))
    assert (cloud.density.model, cloud.density.motion, cloud.density.particles) == \
        ("particles", "road", 1000)
