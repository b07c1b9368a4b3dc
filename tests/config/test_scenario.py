import functools
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners.lookahead import PPPPlanner
from hmapsearch.runs.demo import paper_scenario


@pytest.mark.parametrize("name", ["fig3", "fig4", "table1", "table2"])
def test_paper_scenarios_load_and_build(name):
    sc = load_scenario(paper_scenario(name))
    for v in sc.variant_names() or [None]:
        build_setup(sc.resolve(v))


def test_variants_and_overrides():
    sc = load_scenario(paper_scenario("table1"))
    assert len(sc.variant_names()) == 12  # 4 planners x 3 converging counts
    v = sc.resolve("exhaustive-road/2")
    assert v.planner.name == "exhaustive-road" and v.vehicles.converging == 2
    assert v.variant_name == "exhaustive-road/2"
    assert sc.resolve().variant_name == "exhaustive-road/1"
    assert v.digest() != sc.resolve("ppp/2").digest()
    with pytest.raises(HmapsearchError, match=r"unknown variant 'ppp/9'; known: .*'ppp/3'"):
        sc.resolve("ppp/9")
    with pytest.raises(HmapsearchError, match=r"override 'nomap\.n'"):
        sc.override({"nomap.n": 3})


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


BAD = [
    ("[map]\nwidht = 2\n", r"map: unknown key 'widht'; known: kind, n, width"),
    ("[map]\nn = \"56\"\n", r"map.n must be an integer, got '56'"),
    ("[density]\nsigma = \"big\"\n", r"density.sigma must be a pair"),
    ("[vehicles]\nstarts = [[0, 0, 1], [99, 3, 1], [0, 5, 1], [5, 0, 1]]\n",
     r"vehicles.starts\[1\]: start \(row 99, col 3\) lies off the 56 x 56 map"),
    ("[planner]\nname = \"nope\"\n", r"planner.name: unknown planner 'nope'; known: .*ppp"),
    ("[run]\nclock = \"wall\"\n", r"run.clock must be one of arrival, launch, reach; got 'wall'"),
    ("[vehicles]\nconverging = 5\n", r"vehicles.converging must be <= 4, got 5"),
    ("[density]\ndt = -1\n", r"density.dt must be > 0, got -1"),
    ("speed = 3\n", r"scenario: unknown key 'speed'"),
    ("[[variants]]\nname = \"a\"\nplanner = \"nope\"\n", r"unknown planner 'nope'"),
    ("[map\n", r"not valid TOML"),
    ("[density]\ncomponents = " + "[" * 3000 + "]" * 3000 + "\n", r"nested too deeply to read"),
    ("[[target.prior]]\nx = 3\ny = 4\nv = 0\n", r"target.prior\[0\]: static target v must be > 0"),
    ("[target]\nmotion = \"walk\"\n", r"target.motion must be one of road, random-heading; "
                                       r"got 'walk'"),
    # fields the planner does not take still hold values of their type (greedy: no lookahead,
    # random: no map, ppp: no beam_width; a variant could switch to one that takes them)
    ("[planner]\nname = \"greedy\"\nlookahead = \"x\"\n",
     r"planner.lookahead must be an integer, got 'x'$"),
    ("[planner]\nname = \"random\"\nmap = \"\"\n", r"planner.map must be a map's name, got ''$"),
    ("[planner]\nname = \"ppp\"\nbeam_width = nan\n",
     r"planner.beam_width must be an integer, got nan$"),
    ("[planner]\nname = \"random\"\ntime_indexed = \"yes\"\n",
     r"planner.time_indexed must be true or false, got 'yes'$"),
    ("name = \"\"\n", r"name must be a non-empty string, got ''$"),  # out/<name>/...
    ("name = \"   \"\n", r"name must be a non-empty string, got '   '$"),
    ("[[variants]]\nname = \"a/b\"\n[[variants]]\nname = \"a_b\"\n",  # both out/<sc>/a_b
     r"variants: 'a/b' and 'a_b' would share the output folder 'a_b': rename one$"),
]


@pytest.mark.parametrize(("text", "match"), BAD)
def test_malformed_scenarios_are_named(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(HmapsearchError, match=match):
        build_setup(load_scenario(p).resolve())


def test_nan_in_a_map_file_is_named(tmp_path):
    arr = np.ones((20, 20))
    arr[3, 4] = np.nan
    np.save(tmp_path / "h.npy", arr)
    p = write(tmp_path, '[map]\nkind = "array"\nfile = "h.npy"\n')
    with pytest.raises(HmapsearchError, match=r"map.file 'h.npy' must be finite.*row 3, col 4"):
        build_setup(load_scenario(p))


def test_array_map_runs(tmp_path):
    arr = np.zeros((30, 30))
    arr[10:20, :] = 1.0
    np.save(tmp_path / "h.npy", arr)
    p = write(tmp_path, '[map]\nkind = "array"\nfile = "h.npy"\n[run]\nmax_steps = 40\n')
    from hmapsearch.sim import run_trial

    setup = build_setup(load_scenario(p))
    assert setup.road_angles is None and setup.dirs.shape[0] == 16
    run_trial(setup, 0)


@pytest.mark.parametrize(("text", "match"), [*BAD[:5], ("[map]\nkind = \"array\"\nfile = "
                                                       "\"missing.npy\"\n", "cannot read")])
def test_cli_gives_one_line_and_exit_2(tmp_path, text, match):
    import re

    p = write(tmp_path, text)
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "run", str(p), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("hmapsearch: error: ")
    assert re.search(match, lines[0])
    assert "Traceback" not in proc.stderr


def test_cli_nan_map_one_line_exit_2(tmp_path):
    arr = np.ones((20, 20))
    arr[5, 6] = np.nan
    np.save(tmp_path / "h.npy", arr)
    p = write(tmp_path, '[map]\nkind = "array"\nfile = "h.npy"\n')
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "run", str(p), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "must be finite" in proc.stderr
    assert "row 5, col 6" in proc.stderr and not (tmp_path / "o").exists()


def test_target_start_area_without_hospitable_cells(tmp_path):
    arr = np.zeros((30, 30))
    arr[:, 0:3] = 1.0
    np.save(tmp_path / "h.npy", arr)
    p = write(tmp_path, '[map]\nkind = "array"\nfile = "h.npy"\n'
                        '[density]\nlast_known = [8.5, 15.5]\nsigma0 = 4.0\n')
    with pytest.raises(HmapsearchError, match=r"target.start_radius = 1: no hospitable cell"):
        build_setup(load_scenario(p))
    build_setup(load_scenario(p).override({"target.start_radius": 7.0}))


def test_sweep_makes_every_combination(tmp_path):
    p = write(tmp_path, '[sweep]\n"vehicles.converging" = [1, 2]\n'
                        '"planner.name" = ["ppp", "random", "greedy"]\n')
    sc = load_scenario(p)
    names = sc.variant_names()
    assert len(names) == 6 and names[0] == "vehicles.converging=1,planner.name=ppp"
    v = sc.resolve("vehicles.converging=2,planner.name=greedy")
    assert v.vehicles.converging == 2 and v.planner.name == "greedy"
    with pytest.raises(HmapsearchError, match=r"sweep.run.seed must be a non-empty list"):
        load_scenario(write(tmp_path, '[sweep]\n"run.seed" = 3\n', "b.toml"))
    with pytest.raises(HmapsearchError, match=r"vehicles.converging must be <= 4, got 9"):
        load_scenario(write(tmp_path, '[sweep]\n"vehicles.converging" = [1, 9]\n', "c.toml"))


def test_planner_module_registers_your_planner(tmp_path, monkeypatch):
    from pathlib import Path

    from hmapsearch.sim import run_trial

    monkeypatch.setenv("HMAPSEARCH_ALLOW_CODE", "1")  # running the module needs consent
    example = Path(__file__).parents[2] / "scenarios" / "examples" / "custom_planner.toml"
    setup = build_setup(load_scenario(example))
    assert setup.planner_name == "density-climber" and setup.planner_kind is None
    a, b = run_trial(setup, 3), run_trial(setup, 3)
    assert a.record() == b.record()
    from hmapsearch.experiments.checks import check_planner

    check_planner(setup.planner_factory())
    (tmp_path / "broken.py").write_text("raise RuntimeError('boom')\n")
    p = write(tmp_path, '[planner]\nname = "x"\nmodule = "broken.py"\n')
    with pytest.raises(HmapsearchError, match=r"planner.module 'broken.py': cannot import: "
                                              r"RuntimeError: boom"):
        build_setup(load_scenario(p))
    p = write(tmp_path, '[planner]\nname = "x"\nmodule = "nowhere.py"\n', "n.toml")
    with pytest.raises(HmapsearchError, match=r"planner.module 'nowhere.py': no such file"):
        build_setup(load_scenario(p))


def test_one_digest_function_keys_the_store_the_scenario_and_the_pairing():
    """One function, its purpose an argument; the values those the committed results carry
    (``results/reproduce.json``: table1's store digest), so old stores still open."""
    from hmapsearch.config.scenario import digest
    from hmapsearch.experiments.experiment import store_digest

    sc = load_scenario(paper_scenario("table1"))
    assert digest(sc, "store") == store_digest(sc) == "f74bd2d78304b5b4"
    assert digest(sc, "scenario") == sc.digest() == "451af716374b04ed"
    pairing = {n: digest(sc.resolve(n), "pairing") for n in sc.variant_names()}
    assert pairing["ppp/1"] == pairing["lawnmower/1"] == "06c9253161bbd57d"  # planner only
    assert pairing["ppp/1"] != pairing["ppp/2"]
    assert len({digest(sc, p) for p in ("store", "scenario", "pairing")}) == 3
    with pytest.raises(ValueError, match="digest purpose"):
        digest(sc, "stor")


class _PythonPPP(PPPPlanner, name="test-python-ppp"):
    """ppp planned in Python: its class declares no compiled form."""


@pytest.fixture
def built(monkeypatch):
    """The names of the planners built while the test runs, one entry per planner: every
    registered class's ``__init__`` wrapped (the outermost call counts, not a ``super()``)."""
    from hmapsearch.planners.base import registered_planners

    out: list[str] = []
    depth = [0]

    def counting(init):
        @functools.wraps(init)  # the signature stays the class's
        def wrapper(self, *args, **kwargs):
            if depth[0] == 0:
                out.append(type(self).name)
            depth[0] += 1
            try:
                init(self, *args, **kwargs)
            finally:
                depth[0] -= 1
        return wrapper

    monkeypatch.setattr("hmapsearch.config.sections._CHECKED", {})  # none checked before the test
    own = []
    for cls in registered_planners().values():
        if "__init__" in vars(cls):
            monkeypatch.setattr(cls, "__init__", counting(vars(cls)["__init__"]))
        else:  # an inherited __init__: wrapped on the class, deleted afterwards
            cls.__init__ = counting(cls.__init__)
            own.append(cls)
    try:
        yield out
    finally:
        for cls in own:
            del cls.__init__


def test_loading_a_file_of_variants_to_run_one_builds_one_planner(built):
    """``particles/table2`` has 54 variants: loading it checks them and builds no planner;
    the setup builds none either; running a trial set of one variant (``run``, ``mc
    --variant``, either engine) builds that variant's planner once."""
    from hmapsearch.config.catalog import resolve
    from hmapsearch.experiments.experiment import run_experiment
    from hmapsearch.runs.runner import prepare
    from hmapsearch.sim import run_trials, trial_seed

    sc = load_scenario(resolve("particles/table2"))
    assert len(sc.variants) == 54 and built == []
    one = prepare(sc, variant="heading/beam-particles/1")
    setup = build_setup(one)
    assert built == [] and setup.planner_name == "beam"
    run_trials(setup, [trial_seed(1, i) for i in range(3)])
    assert built == ["beam"]
    built.clear()
    run_experiment(sc, trials=2, variants=["road/ppp-diffusion/1"], workers=1, progress=False)
    assert built == ["ppp"]
    built.clear()
    python = one.override({"planner.name": "test-python-ppp"})  # no compiled form
    run_trials(build_setup(python), [trial_seed(1, i) for i in range(3)])
    assert built == ["test-python-ppp"]  # one for the set, reset for each trial


def test_a_scenario_without_variants_checks_its_planner_at_load_and_builds_it_once(built,
                                                                                   tmp_path):
    sc = load_scenario(paper_scenario("fig4"))
    assert built == ["ppp"]  # its class checked the values
    setup = build_setup(sc)
    assert setup.planner_name == "ppp" and built == ["ppp"]  # the setup builds none
    assert setup.planner_factory().name == "ppp" and built == ["ppp"]  # the checked one runs
    assert setup.planner_factory().name == "ppp" and built == ["ppp", "ppp"]  # a new trial set
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead must be an integer 1\.\.6"):
        load_scenario(write(tmp_path, "[planner]\nlookahead = 9\n"))


def test_a_store_of_the_default_mixture_is_keyed_by_the_default_components(monkeypatch):
    """A mixture without [[density.components]] runs on sections.DEFAULT_COMPONENTS: a change
    of them must refuse an old store, as an edit of the scenario does; others are untouched."""
    from hmapsearch.config import scenario as scenario_module
    from hmapsearch.experiments.experiment import store_digest
    from hmapsearch.experiments.studies import study_scenario

    mix, paper = study_scenario("mixture/table2"), study_scenario("particles/table2")
    before = store_digest(mix), store_digest(paper)
    changed = ((("model", "diffusion"), ("weight", 1.0)),)
    monkeypatch.setattr(scenario_module, "DEFAULT_COMPONENTS", changed)
    assert store_digest(mix) != before[0]
    assert store_digest(paper) == before[1]


def test_one_planner_parameter_is_a_dotted_key_a_sweep_can_vary():
    from hmapsearch.config.scenario import Scenario, scenario_from_dict
    from hmapsearch.planners import Planner

    class Keywords(Planner, name="test-dotted-params"):
        def __init__(self, a=0, b=0, c=0.0):
            pass

        def plan(self, state):
            return dict.fromkeys(state.controlled, 0)

    base = Scenario().override({"planner.name": "test-dotted-params"})
    sc = base.override({"planner.params": {"a": 1, "b": 2}})
    assert sc.override({"planner.params.b": 3}).planner.params == (("a", 1), ("b", 3))
    assert base.override({"planner.params.c": 0.5}).planner.params == (("c", 0.5),)
    sweep = scenario_from_dict({"name": "s", "planner": {"name": "test-dotted-params",
                                                         "params": {"a": 1}},
                                "sweep": {"planner.params.b": [2, 3]}})
    assert sweep.variant_names() == ["planner.params.b=2", "planner.params.b=3"]
    assert sweep.resolve("planner.params.b=3").planner.params == (("a", 1), ("b", 3))
    with pytest.raises(HmapsearchError, match=r"planner\.params\."):
        base.override({"planner.params.": 1})


def test_a_variant_that_names_an_unknown_planner_is_named(tmp_path):
    """A value only the assembled setup checks (the planner's name) names the variant it is
    in, in mc, which checks every variant before a trial (a variant built alone is the one
    the user named: the error is its own)."""
    from hmapsearch.experiments.experiment import run_experiment

    sc = load_scenario(write(tmp_path, """
        name = "v"
        [map]
        n = 9
        [[variants]]
        name = "good"
        [[variants]]
        name = "odd"
        [variants.set]
        "planner.name" = "nosuch"
        """))
    build_setup(sc.resolve("good"))
    line = r"^variant 'odd': planner.name: unknown planner 'nosuch'; known: "
    with pytest.raises(HmapsearchError, match=line):
        run_experiment(sc, trials=1, workers=1, progress=False, store=str(tmp_path / "db"))
