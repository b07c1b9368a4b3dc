import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from hmapsearch.config.scenario import load_scenario
from hmapsearch.experiments.experiment import format_table, run_experiment
from hmapsearch.experiments.stats import compare, mcnemar_exact, mean_ci, paired_proportion_ci
from hmapsearch.runs.demo import paper_scenario

Z = 1.959963984540054  # the normal 97.5 % point


def recs(found, T):
    return [{"trial": i, "found": f, "T": t} for i, (f, t) in enumerate(zip(found, T,
                                                                           strict=True))]


def test_mcnemar_exact_by_hand():
    # b of b + c discordant pairs ~ Binomial(b + c, 1/2); two-sided: twice the smaller tail
    assert mcnemar_exact(1, 5) == pytest.approx(2 * (1 + 6) / 2**6)  # 0.21875
    assert mcnemar_exact(5, 1) == pytest.approx(0.21875)
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 2**6)
    assert mcnemar_exact(2, 1) == 1.0 and mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1


def test_compare_counts_pairs_and_differences_by_hand():
    a = recs([1, 1, 1, 0, 0, 1, 1, 1], [10, 20, 30, None, None, 5, 7, 4])
    b = recs([1, 0, 1, 1, 0, 0, 1], [12, None, 26, 7, None, None, 6])  # no trial 7
    c = compare(a, b, variant_a="x", variant_b="y", converging=2)
    assert c.n == 7  # trial 7 has no partner
    assert (c.b, c.c) == (2, 1)  # trials 1 and 5 by a only, trial 3 by b only
    assert c.dP == pytest.approx(1 / 7)
    assert c.p_mcnemar == 1.0  # 2 of 3: as likely as can be under no difference
    # both found: trials 0, 2, 6 with T_a - T_b = -2, +4, +1: mean 1, sd 3, sem sqrt(3)
    assert c.dT_n == 3 and c.dT_mean == pytest.approx(1.0)
    half = 4.302652729911275 * math.sqrt(3)  # t(0.975, 2 df) * sem
    assert c.dT_ci95 == pytest.approx((1 - half, 1 + half))
    back = compare(b, a, variant_a="y", variant_b="x")
    assert (back.b, back.c, back.dT_mean) == (1, 2, -1.0)
    assert back.dP_ci95 == pytest.approx((-c.dP_ci95[1], -c.dP_ci95[0]))
    with pytest.raises(ValueError, match="share no trial"):
        compare(a[:2], [{"trial": 5, "found": 1, "T": 1}], variant_a="x", variant_b="y")


def test_mean_ci_edge_cases():
    assert mean_ci([]) == (None, None)
    assert mean_ci([4.0]) == (4.0, None)
    assert mean_ci([2.0, 2.0]) == (2.0, (2.0, 2.0))


def test_newcombe_interval_by_hand():
    # all concordant, all found: P = 1 for both, phi = 0, Wilson lower = n / (n + z^2)
    lo, hi = paired_proportion_ci(10, 0, 0, 0)
    assert hi == pytest.approx(Z**2 / (10 + Z**2)) and lo == pytest.approx(-hi)
    # Altman et al. (Statistics with confidence, table 6.2): 14 both, 5 first only, 0 second
    # only, 22 neither; worked by hand from Newcombe's formula: Wilson 19/41 = (0.3216,
    # 0.6117), 14/41 = (0.2135, 0.4898), phi = (14*22 - 41/2) / sqrt(19*22*14*27) = 0.7233
    assert paired_proportion_ci(14, 5, 0, 22) == pytest.approx((0.01148, 0.22649), abs=5e-5)
    # many pairs: close to the Wald interval (b - c)/n +- z sqrt(b + c - (b - c)^2/n) / n
    lo, hi = paired_proportion_ci(500, 60, 40, 400)
    wald = Z * math.sqrt(100 - 20**2 / 1000) / 1000
    assert lo == pytest.approx(0.02 - wald, abs=2e-3) and hi == pytest.approx(0.02 + wald,
                                                                              abs=2e-3)


def test_experiment_pairs_every_two_planners_at_one_converging_count():
    sc = load_scenario(paper_scenario("table1"))
    res = run_experiment(sc, trials=6, workers=1, progress=False)
    by = {v.variant: v for v in res.variants}
    assert len(res.comparisons) == 3 * 6  # four planners: six pairs at each count
    for c in res.comparisons:
        a, b = by[c.variant_a], by[c.variant_b]
        assert a.converging == b.converging == c.converging and a.planner != b.planner
        assert c.n == 6 and c.b - c.c == a.found - b.found  # marginals from the summaries
    pairs = {(c.planner_a, c.planner_b) for c in res.comparisons if c.converging == 1}
    assert ("ppp", "exhaustive-road") in pairs and ("ppp", "exhaustive-expanding") in pairs
    text = format_table(res)
    assert "McNemar p" in text
    pairs_text = text[text.index("paired comparisons"):]
    assert sum(line.startswith("ppp/2 ") for line in pairs_text.splitlines()) == 3


def test_a_sweep_compares_only_variants_that_differ_in_the_planner():
    sc = load_scenario(Path(__file__).parents[2] / "scenarios" / "examples" / "sweep.toml")
    res = run_experiment(sc, trials=2, workers=1, progress=False)
    assert len(res.variants) == 12 and len(res.comparisons) == 6  # per converging x sigma
    for c in res.comparisons:
        assert c.variant_a.replace(c.planner_a, "") == c.variant_b.replace(c.planner_b, "")


def test_mc_json_has_the_comparisons():
    out = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "mc",
                          str(paper_scenario("table1")), "--trials", "4", "--workers", "1",
                          "--no-progress", "--json", "--variant", "ppp/1", "--variant",
                          "exhaustive-road/1", "--variant", "ppp/2"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    [c] = data["comparisons"]
    assert (c["variant_a"], c["variant_b"]) == ("exhaustive-road/1", "ppp/1")
    assert set(c) >= {"n", "b", "c", "p_mcnemar", "dP", "dP_ci95", "dT_n", "dT_mean",
                      "dT_ci95"}


def test_many_pairs_of_equal_counts_run_scipys_tests_once_per_count(monkeypatch):
    """A scenario of many variants compares every two of them: the intervals and p-values of
    the counts they share are computed once, not once per pair."""
    from scipy import stats

    from hmapsearch.experiments import stats as hstats

    for cached in (hstats._wilson, hstats.mcnemar_exact):
        getattr(cached, "cache_clear", lambda: None)()
    calls = []
    real = stats.binomtest
    monkeypatch.setattr(stats, "binomtest", lambda *a, **k: calls.append(a) or real(*a, **k))
    recs = [{"trial": 0, "found": True, "T": 3}, {"trial": 1, "found": False, "T": None}]
    first = compare(recs, recs, variant_a="a", variant_b="b")
    for i in range(200):
        assert compare(recs, recs, variant_a=f"a{i}", variant_b="b").dP_ci95 == first.dP_ci95
    assert len(calls) <= 2


def test_more_pairs_than_the_limit_are_left_out_with_a_note(monkeypatch):
    """Table I's 12 variants make 3 x 6 = 18 comparable pairs: compared under a limit of 18,
    left out (with a note naming the count) under 17, the summaries the same."""
    from hmapsearch.experiments import experiment

    sc = load_scenario(paper_scenario("table1"))
    monkeypatch.setattr(experiment, "MAX_PAIRS", 18)
    res = run_experiment(sc, trials=2, workers=1, progress=False)
    assert len(res.comparisons) == 18 and res.notes == []
    monkeypatch.setattr(experiment, "MAX_PAIRS", 17)
    capped = run_experiment(sc, trials=2, workers=1, progress=False)
    def summaries(r):
        return [{k: x for k, x in v.as_dict().items() if k != "wall_s"} for v in r.variants]

    assert capped.comparisons == [] and summaries(capped) == summaries(res)
    assert capped.notes == ["no paired comparisons: the variants make 18 comparable pairs, "
                            "more than 17; run fewer variants at once (--variant)"]
    text = format_table(capped)
    assert "McNemar p" not in text and text.endswith("\nnote: " + capped.notes[0])
