"""The forecast study's checks worked out on hand-made rows, and the files it writes."""

from __future__ import annotations

import json

import pytest

from hmapsearch.forecast import study


def _row(step, looks, density, *, cov50=0.5, cov90=0.9, log=-5.0, zero=0.0, n=100):
    return {"step": step, "looks": looks, "density": density, "trials": n,
            "coverage": {"0.5": cov50, "0.9": cov90}, "log_score": log, "log_score_se": 0.1,
            "zero_share": zero, "area90": 50.0}


def _variant(name, mix):
    """Rows of one model at the study's steps, with the uniform's at log -6.76."""
    rows = []
    for k in study.STEPS:
        for looks in (False, True):
            rows.append(_row(k, looks, name, **mix.get(k, {})))
            rows.append(_row(k, looks, "uniform", log=-6.76))
    return {"rows": rows}


def _got(mix=None):
    mix = mix or {}
    return {"ppp-ti-mixture/1": _variant("mixture", mix),
            "ppp-ti-particles/1": _variant("particles", {k: {"log": -4.9} for k in (25, 50)}),
            "ppp-diffusion/1": _variant("barrier", {k: {"log": -5.5} for k in study.STEPS})}


def test_every_check_holds_on_rows_inside_every_bound():
    got = _got()  # mixture -5.0: above the diffusion (-5.5), 0.1 below the cloud's -4.9
    res = {c: ok for c, ok, _ in study.checks("road", got)}
    assert len(res) == 6
    assert not res["log score at most 0.05 below the 1000-particle cloud's at steps 25, 50"]
    assert all(ok for c, ok in res.items() if "1000-particle" not in c)


CLOUD = "log score at most 0.05 below the 1000-particle cloud's at steps 25, 50"


@pytest.mark.parametrize(("step", "change", "fails"), [
    (100, {"zero": 0.02}, ["p_true = 0 share <= 1%"]),
    (25, {"cov90": 1.0}, ["90 % coverage in [0.80, 0.99]"]),
    (200, {"cov50": 0.30}, ["50 % coverage in [0.35, 0.70]"]),
    (200, {"log": -6.8}, ["log score >= the uniform's", "log score >= the diffusion's"]),
    (50, {"log": -5.6}, ["log score >= the diffusion's"]),
])
def test_one_step_outside_a_bound_fails_those_checks_only(step, change, fails):
    res = {c: ok for c, ok, _ in study.checks("road", _got({step: change}))}
    assert sorted(c for c, ok in res.items() if not ok) == sorted([*fails, CLOUD])


def test_the_study_writes_its_block_and_the_checks(tmp_path, monkeypatch):
    got = {r: _got() for r in study.READINGS}
    monkeypatch.setattr(study, "run", lambda **kw: got)
    md, files = study.reproduce_forecast(trials=100, out=tmp_path, seed=5119)
    assert [f.name for f in files] == ["forecast.json", "reproduce.md", "reproduce.json"]
    meta = json.loads((tmp_path / "reproduce.json").read_text())
    assert meta["block"] == "forecast" and meta["seed"] == 5119
    assert meta["tuning_seeds"] == list(study.TUNING_SEEDS) == [3141, 2718]
    assert "chosen on seeds 3141 and 2718)" in md
    assert "report seed 5119" in md and "**does not hold**" in md and "**holds**" in md
    # 4 steps x (3 models + uniform) x (with, without looks) rows per reading
    assert md.count("| 25 | yes |") == 2 * 4
    from hmapsearch.experiments.results import folder_block

    assert folder_block(tmp_path) == "forecast"


def test_the_model_weights_are_set_against_the_simulated_share_of_road_drivers():
    """By hand: at step 50, 60 road and 40 walker trials still running, mean weights
    (0.5, 0.3, 0.2) and (0.2, 0.6, 0.2): the road particles hold (60 · 0.5 + 40 · 0.2) /
    (60 · 0.8 + 40 · 0.8) = 38 / 80 = 0.475 of the two particle components' weight, against
    60 / 100 = 0.600 ± sqrt(0.6 · 0.4 / 100) = 0.049 road drivers."""
    got = {}
    for reading, n, w in (("road", 60, [0.5, 0.3, 0.2]), ("heading", 40, [0.2, 0.6, 0.2])):
        mix = _variant("mixture", {50: {"n": n}})
        mix.update(components=["road particles", "random-heading particles", "barrier"],
                   steps=[50], weights=[w])
        got[reading] = {"ppp-ti-mixture/1": mix}
    text = study.weights_check(got)
    assert "step 50: 0.475 against 0.600 ± 0.049 (100 trials)" in text
    assert study.weights_check({"road": got["road"]}) is None
