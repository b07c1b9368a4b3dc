"""The particle count's scenario and the rule that picks ``density.particles``' default from
its figures (``scenarios/particles/count.toml``, :mod:`hmapsearch.experiments.particle_count`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hmapsearch.config.scenario import load_scenario
from hmapsearch.density import ParticleModel
from hmapsearch.experiments.experiment import paired_comparisons, summarise

ROOT = Path(__file__).resolve().parents[2]
PARTICLES = ROOT / "scenarios" / "particles"


def _chooser():
    from hmapsearch.experiments import particle_count

    return particle_count


def test_the_count_scenario_measures_the_tables_time_indexed_ppp():
    sc = load_scenario(PARTICLES / "count.toml")
    names = sc.variant_names()
    assert len(names) == 24
    assert {int(n.rpartition("/")[2]) for n in names} == {250, 500, 1000, 2000, 4000, 8000}
    for table in ("table1", "table2"):
        tab = load_scenario(PARTICLES / f"{table}.toml")
        for reading in ("road", "heading"):
            for n in (250, ParticleModel().particles, 8000):
                ours = sc.resolve(f"{table}/{reading}/{n}").to_dict()
                theirs = tab.resolve(f"{reading}/ppp-ti-particles/1").override(
                    {"density.particles": n}).to_dict()
                ours.pop("name"), theirs.pop("name")
                # tuned on its own seed, reported on another: all else the table's
                assert ours["run"].pop("seed") == 2004 != theirs["run"].pop("seed")
                assert ours == theirs, (table, reading, n)


def _figures(groups: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]]) -> dict:
    """``mc --json``-shaped figures from per-trial found flags and times."""
    summaries, records, keys = [], {}, {}
    for group, counts in groups.items():
        for n, (found, t) in counts.items():
            name = f"{group}/{n}"
            records[name] = [{"trial": i, "found": bool(f), "T": int(x)}
                             for i, (f, x) in enumerate(zip(found, t, strict=True))]
            summaries.append(summarise(list(map(bool, found)), [int(x) for x, f in
                                                                 zip(t, found, strict=True) if f],
                                       variant=name, planner="ppp", converging=1,
                                       wall_s=len(found) * 0.01 * n / 100))
            keys[name] = group
    comps = paired_comparisons(summaries, records, keys)
    return json.loads(json.dumps({"variants": [s.as_dict() for s in summaries],
                                  "comparisons": [c.as_dict() for c in comps]}))


def test_the_rule_takes_the_smallest_count_level_with_the_best_on_p_and_t(capsys, tmp_path):
    rng = np.random.default_rng(5)
    trials = 300
    u = rng.random(trials)
    t = rng.integers(20, 60, trials)

    def counts(slow_200: int) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        return {100: (u < 0.5, t),            # far below the others on P
                200: (u < 0.89, t + slow_200),  # level on P; slower on T by slow_200
                400: (u < 0.9, t)}

    mod = _chooser()
    level = mod.rows(_figures({"t/a": counts(0), "t/b": counts(0)}))
    assert [r.adequate for r in level] == [False, True, True] * 2
    assert mod.choose(level) == 200
    slow = mod.rows(_figures({"t/a": counts(0), "t/b": counts(15)}))  # slower in one group
    assert [r.adequate for r in slow] == [False, True, True, False, False, True]
    assert mod.choose(slow) == 400
    path = tmp_path / "count.json"
    path.write_text(json.dumps(_figures({"t/a": counts(0)})))
    assert mod.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "| t/a | 100 | 0.533" in out and "| t/a | 400 |" in out and "| best |" in out
    assert out.rstrip().endswith("chosen: density.particles = 200 (the smallest count "
                                 "adequate in every group)")
    path.write_text("{}")
    assert mod.main([str(path)]) == 2
    assert "hmapsearch: error:" in capsys.readouterr().err
