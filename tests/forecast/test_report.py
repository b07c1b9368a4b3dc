"""``hmapsearch forecast``: the table, the JSON, the reliability plot, one-line refusals."""

from __future__ import annotations

import json

import pytest

from hmapsearch.cli.main import main
from hmapsearch.forecast import RELIABILITY

VARIANT = "road/ppp-diffusion/1"


def _run(capsys, *extra):
    code = main(["forecast", "particles/table2", "--variant", VARIANT, "--trials", "4",
                 "--steps", "30,5", "--seed", "3", *extra])
    out, err = capsys.readouterr()
    return code, out, err


def test_the_table_has_four_rows_per_step(capsys):
    code, out, _ = _run(capsys)
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith(f"particles-table2 [{VARIANT}]: 4 trials, seed 3, ")
    rows = [ln.split() for ln in lines[2:-1]]
    assert [(r[0], r[1], r[2]) for r in rows] == [
        (k, looks, d) for k in ("5", "30") for looks, d in
        (("no", "barrier"), ("no", "uniform"), ("yes", "barrier"), ("yes", "uniform"))]
    assert all(r[3] == "4" for r in rows[:2])


def test_json_and_plot(capsys, tmp_path, keep_figures):
    from hmapsearch.viz import plot

    figs = keep_figures(plot, write=True)
    code, out, _ = _run(capsys, "--json", "--plot", str(tmp_path / "r.png"))
    assert code == 0
    data = json.loads(out)
    assert data["variant"] == VARIANT and data["steps"] == [5, 30] and data["trials"] == 4
    assert len(data["rows"]) == 8 and data["reliability_levels"] == list(RELIABILITY)
    first = data["rows"][0]
    assert set(first) >= {"coverage", "log_score", "log_score_se", "zero_share", "area90"}
    assert len(first["reliability"]) == len(RELIABILITY)
    (fig,) = figs
    assert [ax.get_title() for ax in fig.axes] == [f"step {k} ({n} running)" for k, n in
                                                  zip((5, 30), (data["rows"][2]["trials"],
                                                                data["rows"][6]["trials"]),
                                                      strict=True)]
    assert (tmp_path / "r.png").stat().st_size > 0


@pytest.mark.parametrize("args, what", [
    (["--variant", "nope"], "--variant: unknown variant 'nope'"),
    (["--steps", "0,5"], "--steps"),
    (["--steps", "5,x"], "--steps"),
    (["--steps", "+25"], "--steps: expected positive integers"),
    (["--steps", ""], "--steps: expected positive integers"),
    (["--trials", "1_000"], "--trials: expected an integer >= 1, got '1_000'"),
    (["--steps", "100000"], "--steps: step 100000 is outside"),
    (["--trials", "0"], "--trials: expected an integer >= 1, got '0'"),
    (["--trials", "-2"], "--trials"),
    (["--trials", "99999999999999999999999"], "--trials 99999999999999999999999: the scores"),
    (["--plot", "r.txt"], "--plot 'r.txt'"),
])
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, monkeypatch, args, what):
    monkeypatch.chdir(tmp_path)
    argv = (["forecast", "particles/table2", "--trials", "2", *args] if args[0] == "--variant"
            else ["forecast", "particles/table2", "--variant", VARIANT, "--trials", "2",
                  "--steps", "5", *args])
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own one-line refusal
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and what in err
    assert list(tmp_path.iterdir()) == []


def test_the_default_steps_are_those_the_trials_reach(capsys, tmp_path):
    # run.max_steps = 60 on the reach clock: the trials run to step 85 at most, so the
    # default 25, 50, 100, 200 scores 25 and 50; asked for, 100 is refused
    assert main(["scenarios", "copy", "paper/table2", str(tmp_path)]) == 0
    path = tmp_path / "table2.toml"
    text = path.read_text()
    assert "max_steps = 400" in text
    path.write_text(text.replace("max_steps = 400", "max_steps = 60", 1))
    capsys.readouterr()
    assert main(["forecast", str(path), "--variant", "ppp/1", "--trials", "2",
                 "--workers", "1"]) == 0
    rows = capsys.readouterr().out.splitlines()[2:-1]
    assert sorted({int(r.split()[0]) for r in rows}) == [25, 50]
    assert main(["forecast", str(path), "--variant", "ppp/1", "--trials", "2", "--workers",
                 "1", "--steps", "100"]) == 2
    assert "step 100 is outside the trials' steps 1 .. 85" in capsys.readouterr().err
