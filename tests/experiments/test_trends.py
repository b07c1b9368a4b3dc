"""The paper's conclusions checked on hand-made summaries whose answer is known."""

from __future__ import annotations

from hmapsearch.experiments.trends import evaluate

R = "random-heading"


def _rows(t1_ppp, t2_ppp, p_ppp=0.9, p_ex=0.5):
    rows = []
    for table, ts in (("table1", t1_ppp), ("table2", t2_ppp)):
        for c, t in zip((1, 2, 3), ts, strict=True):
            rows.append({"table": table, "reading": R, "planner": "ppp", "converging": c,
                         "T": t, "P": p_ppp})
            for ex in ("exhaustive-road", "exhaustive-expanding"):
                rows.append({"table": table, "reading": R, "planner": ex, "converging": c,
                             "T": t * 2, "P": p_ex if ex == "exhaustive-road" else p_ex - 0.1})
    return rows


def _comparisons(p=1e-4, dt=(-9.0, -3.0)):
    return [{"table": t, "reading": R, "converging": c, "planner_a": "ppp",
             "planner_b": ex, "p_mcnemar": p, "dT_ci95": list(dt)}
            for t in ("table1", "table2") for c in (1, 2, 3)
            for ex in ("exhaustive-road", "exhaustive-expanding")]


def _speeds(ts):
    return [{"table": "table1", "reading": R, "planner": "ppp", "converging": 1, "speed": s,
             "T": t} for s, t in zip((0.05, 0.1, 0.2), ts, strict=True)]


def _holds(trends):
    return {t.number: t.holds for t in trends}


def test_all_five_hold_on_a_table_that_shows_them():
    tr = evaluate(_rows((30, 20, 10), (90, 60, 40)), _comparisons(), _speeds((5, 8, 12)),
                  (0.05, 0.1, 0.2), (R,))
    assert _holds(tr) == {1: True, 2: True, 3: True, 4: True, 5: True}
    assert "holds" in tr[0].line() and "30.0/20.0/10.0 → 90.0/60.0/40.0" in tr[0].line()


def test_each_can_fail():
    # narrower roads slower; T rising with UAVs in Table II; a faster target found sooner
    tr = evaluate(_rows((30, 20, 10), (25, 60, 70)), _comparisons(), _speeds((9, 8, 12)),
                  (0.05, 0.1, 0.2), (R,))
    assert _holds(tr)[1] is False and _holds(tr)[2] is False and _holds(tr)[3] is False
    # a P difference that is not significant, or a T interval that crosses zero
    assert _holds(evaluate(_rows((30, 20, 10), (90, 60, 40)), _comparisons(p=0.3), [],
                           (0.05,), (R,)))[4] is False
    assert _holds(evaluate(_rows((30, 20, 10), (90, 60, 40)), _comparisons(dt=(-3, 2)), [],
                           (0.05,), (R,)))[5] is False
    # PPP finding less often than the better exhaustive reading
    assert _holds(evaluate(_rows((30, 20, 10), (90, 60, 40), p_ppp=0.4), _comparisons(), [],
                           (0.05,), (R,)))[4] is False
