import json
import os
import subprocess
import sys

import pytest

from hmapsearch.cli.main import main
from hmapsearch.runs.demo import paper_scenario


def test_run_writes_figures_and_identical_records(tmp_path, capsys):
    sc = paper_scenario("fig4")
    out1, out2 = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(sc), "--out", str(out1), "--seed", "5"]) == 0
    text = capsys.readouterr().out
    assert "fig4:" in text and "converging with planner 'ppp'" in text
    assert main(["run", str(sc), "--out", str(out2), "--seed", "5", "--no-gif"]) == 0
    for name in ("record.json", "fig1_hmap.png", "fig2_maps.png", "fig3_density.png",
                 "fig4_paths.png"):
        assert (out1 / name).stat().st_size > 0
    assert (out1 / "search.gif").stat().st_size > 0
    assert (out1 / "record.json").read_bytes() == (out2 / "record.json").read_bytes()
    rec = json.loads((out1 / "record.json").read_text())
    assert rec["seed"] == 5 and rec["planner"] == "ppp" and rec["converging"] == 1
    assert len(rec["paths"]) == rec["result"]["steps"]


def test_run_overrides_planner_and_converging(tmp_path):
    sc = paper_scenario("table1")
    assert main(["run", str(sc), "--variant", "ppp/2", "--planner", "greedy",
                 "--converging", "3", "--out", str(tmp_path), "--no-gif"]) == 0
    rec = json.loads((tmp_path / "record.json").read_text())
    assert rec["planner"] == "greedy" and rec["converging"] == 3 and rec["variant"] == "ppp/2"


def test_run_default_folder_names_the_command_lines_overrides(tmp_path, monkeypatch):
    """Without ``--out``, a run with another planner, count, seed or trial goes to its own
    folder below the variant's, so it does not write over the variant's own run."""
    monkeypatch.chdir(tmp_path)
    sc = str(paper_scenario("table1"))
    assert main(["run", sc, "--variant", "ppp/2", "--no-gif"]) == 0
    assert main(["run", sc, "--variant", "ppp/2", "--planner", "greedy", "--converging", "3",
                 "--seed", "5", "--trial", "2", "--no-gif"]) == 0
    base = tmp_path / "out" / "table1" / "ppp_2"
    assert json.loads((base / "record.json").read_text())["planner"] == "ppp"
    rec = json.loads((base / "planner-greedy_converging-3_seed-5_trial-2" / "record.json")
                     .read_text())
    assert (rec["planner"], rec["converging"], rec["seed"]) == ("greedy", 3, 5)


def test_unknown_planner_on_the_command_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "run",
                           str(paper_scenario("fig4")), "--planner", "ppq", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert "unknown planner 'ppq'; known:" in proc.stderr


def test_demo_writes_the_paper_figures(tmp_path):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig1_hmaps.png").exists()
    assert (tmp_path / "fig3" / "fig3_density.png").exists()
    assert (tmp_path / "fig4" / "fig4_paths.png").exists()
    assert (tmp_path / "fig4" / "search.gif").exists()


def test_reproduce_writes_tables_and_chart(tmp_path, capsys):
    assert main(["reproduce", "table1", "--trials", "4", "--workers", "1", "--no-progress",
                 "--out", str(tmp_path), "--store-dir", str(tmp_path / "stores")]) == 0
    assert (tmp_path / "stores" / "table1.sqlite").exists()
    assert (tmp_path / "stores" / "table1@road.sqlite").exists()  # the second target reading
    assert (tmp_path / "stores" / "table1@speed=0.05.sqlite").exists()  # the speed sweep
    out = capsys.readouterr().out
    assert "Table I" in out and "65.16" in out and "48.41" in out
    md = (tmp_path / "reproduce.md").read_text()
    first = md.split("### ")[1]  # the paper scenario's own target reading
    assert "target `random-heading`" in first
    summary_md, pairs_md = first.split("Paired comparisons")
    rows_md = [line for line in summary_md.splitlines() if line[:4] in ("| 1 ", "| 2 ", "| 3 ")]
    assert len(rows_md) == 12
    assert sum(line.startswith(f"| {k} | ppp |") for line in rows_md for k in (1, 2, 3)) == 3
    # the paper's figures beside the planners it has (both exhaustive readings), none beside
    # the lawnmower
    assert all(line.endswith("| 65.16 | 52% |") for line in rows_md
               if line.startswith(("| 1 | exhaustive-road |", "| 1 | exhaustive-expanding |")))
    assert all(line.endswith("| — | — |") for line in rows_md if "| lawnmower |" in line)
    assert sum(line.startswith("| 2 | ppp | exhaustive-road |")
               for line in pairs_md.splitlines()) == 1
    assert (tmp_path / "reproduce.png").stat().st_size > 0
    assert (tmp_path / "reproduce-road.png").stat().st_size > 0
    rows = (tmp_path / "reproduce.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 12 + 2 * 2 * 2  # both readings, the speed sweep


def test_argument_errors_are_one_line(tmp_path):
    for argv in (["mc", str(paper_scenario("table1")), "--trials", "abc"], ["nope"],
                 ["reproduce", "table3"], ["run"]):
        proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", *argv],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hmapsearch: error: ")


#: Modules that building the parser must not import: the kernels, the model and the plots.
HEAVY = ("numba", "matplotlib", "scipy", "hmapsearch.planners", "hmapsearch.sim",
         "hmapsearch.density", "hmapsearch.env", "hmapsearch.config.scenario", "hmapsearch.terrain")


def test_help_imports_no_kernel_module():
    """``hmapsearch --help`` (and a command's ``--help``) builds the whole parser and imports
    none of the model: the commands import what they need when they run."""
    code = ("import sys\nfrom hmapsearch.cli.main import main\nfor argv in (['--help'], ['mc', "
            "'--help'], ['figure', 'cloud', '--help'], ['forecast', '--help']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "print(*('MOD:' + m for m in sorted(sys.modules)))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    loaded = [w[4:] for w in proc.stdout.split() if w.startswith("MOD:")]
    assert "hmapsearch.cli" in loaded and "usage: hmapsearch" in proc.stdout
    heavy = [m for m in loaded if any(m == h or m.startswith(h + ".") for h in HEAVY)]
    assert not heavy, f"--help imports {heavy}"
    ours = [m for m in loaded if m.startswith("hmapsearch")]
    assert len(ours) <= 10, ours


def test_the_figure_defaults_named_in_the_help_are_the_figures():
    from hmapsearch.cli.main import build_parser
    from hmapsearch.runs.cloud_figure import DIFFUSION, PARTICLES

    parser = build_parser()
    fig = parser._subparsers._group_actions[0].choices["figure"]
    cloud = fig._subparsers._group_actions[0].choices["cloud"]
    text = cloud.format_help()
    assert f"({DIFFUSION})" in text and f"({PARTICLES})" in text
    from hmapsearch.forecast.report import DEFAULT_STEPS

    forecast = parser._subparsers._group_actions[0].choices["forecast"]
    assert f"({DEFAULT_STEPS})" in forecast.format_help()


def test_ctrl_c_while_the_command_loads_is_the_interrupt_line(monkeypatch, capsys):
    from hmapsearch.cli import main as cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert cli.main(["mc", "x.toml"]) == 130
    err = capsys.readouterr().err
    assert err.startswith("hmapsearch: interrupted; ") and err.count("\n") == 1, err


def test_the_command_line_module_loads_without_numpy_so_ctrl_c_meets_main_at_once():
    code = ("import sys, hmapsearch.cli; "
            "print(sorted(m for m in ('numpy', 'numba', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env={k: v for k, v in os.environ.items()
                                           if k != "NUMBA_CACHE_DIR"})
    assert out.returncode == 0 and out.stdout.strip() == "[]", out


def test_a_closed_stdout_is_one_line_before_anything_runs(tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text("[map]\nn = 20\n[run]\nmax_steps = 10\n")
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "mc", str(sc), "--trials",
                           "1", "--workers", "1", "--no-progress", "--store",
                           str(tmp_path / "s.sqlite")], stderr=subprocess.PIPE, text=True,
                          timeout=300, preexec_fn=lambda: os.close(1))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == ("hmapsearch: error: standard output is closed: redirect it to a "
                           "file or to /dev/null\n")
    assert not (tmp_path / "s.sqlite").exists()


def test_the_stop_line_names_resuming_only_for_a_command_with_a_store():
    """``mc --store`` and ``reproduce --store-dir`` resume; the others' stop line does not say
    they do."""
    from types import SimpleNamespace

    from hmapsearch.cli import stops

    try:
        stops.resume_hint("mc", SimpleNamespace(store="s.sqlite"))
        assert "resumes from its store" in stops.HINT[0]
        stops.resume_hint("reproduce", SimpleNamespace(store_dir="stores"))
        assert "resumes from its store" in stops.HINT[0]
        for command, args in (("mc", SimpleNamespace(store=None)), ("plan", SimpleNamespace()),
                              ("forecast", SimpleNamespace())):
            stops.resume_hint(command, args)
            assert stops.HINT[0] == ""
    finally:
        stops.HINT[0] = ""


def test_variants_of_a_mission_or_of_an_empty_name_say_what_was_given(capsys):
    """A field mission is named as one (the scenario loader said "unknown key 'sighting'"),
    and an empty name as empty (it was read as the current folder, '.')."""
    assert main(["scenarios", "variants", "examples/field-mission"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a field mission, not a scenario" in err, err
    assert main(["scenarios", "variants", ""]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no scenario given ('')" in err, err


@pytest.mark.parametrize("argv", [["run", "paper/fig4", "--out", ""],
                                  ["plan", "examples/field-mission", "--out", "  "],
                                  ["forecast", "paper/table1", "--plot", ""]])
def test_an_empty_output_option_is_refused(argv, capsys, tmp_path, monkeypatch):
    """``--out ''`` was read as no option (the default folder) or as the current folder."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{argv[-2]} {argv[-1]!r}: name a file or folder" in err
    assert list(tmp_path.iterdir()) == []
