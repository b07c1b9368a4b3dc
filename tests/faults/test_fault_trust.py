"""Class 1, the trust boundary: code named in a scenario runs only with the user's consent, and
the store's digest covers that code and every input file."""

from __future__ import annotations

import numpy as np
import pytest
from faultkit import assert_one_line, cli, toml_str, write_planner, written_outside

from hmapsearch.common import consent
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import run_experiment, store_digest
from hmapsearch.planners import base, registry

MARK = "import pathlib\npathlib.Path(__file__).with_name('ran').write_text('x')\n"


@pytest.fixture(autouse=True)
def _no_consent(monkeypatch):
    monkeypatch.delenv(registry.ALLOW_CODE_ENV, raising=False)
    monkeypatch.setattr(consent, "_ALLOW_CODE", [False])


def test_scenario_code_is_refused_without_consent_and_never_runs(tmp_path):
    sc = write_planner(tmp_path, "return {v: 0}", extra=MARK)
    for cmd in (["mc", sc, "--trials", "2", "--no-progress"], ["run", sc, "--no-gif", "--out",
                                                               tmp_path / "o"]):
        proc = cli(*cmd)
        assert_one_line(proc, "planner.module 'mine.py' names Python code",
                        str((tmp_path / "mine.py").resolve()), "--allow-code",
                        "HMAPSEARCH_ALLOW_CODE=1")
    assert not (tmp_path / "ran").exists()  # not imported, not even in part
    assert not (tmp_path / "o").exists()
    with pytest.raises(HmapsearchError, match="names Python code"):
        run_experiment(load_scenario(sc), trials=1, workers=1, progress=False)
    assert not (tmp_path / "ran").exists()


def test_a_path_outside_the_scenario_folder_is_named_resolved(tmp_path):
    inner = tmp_path / "a" / "b"
    inner.mkdir(parents=True)
    write_planner(tmp_path, "return {v: 0}", extra=MARK)
    (inner / "s.toml").write_text('[planner]\nname = "mine"\nmodule = "../../mine.py"\n')
    assert_one_line(cli("mc", inner / "s.toml", "--trials", "1", "--no-progress"),
                    f"({(tmp_path / 'mine.py').resolve()})")
    assert not (tmp_path / "ran").exists()


def test_a_built_in_planner_does_not_import_the_module(tmp_path):
    sc = write_planner(tmp_path, "return {v: 0}", extra=MARK)
    proc = cli("mc", sc, "--trials", "2", "--workers", "1", "--no-progress")
    assert proc.returncode == 2  # the scenario's own planner needs the module
    sc.write_text(sc.read_text().replace('name = "mine"\nmodule', 'name = "ppp"\nmodule'))
    proc = cli("mc", sc, "--trials", "2", "--workers", "1", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "ran").exists()


def test_consent_by_flag_or_variable_reaches_the_pool_workers(tmp_path):
    sc = write_planner(tmp_path, "return {v: 0}", extra=MARK)
    proc = cli("mc", sc, "--trials", "10", "--workers", "2", "--no-progress", "--allow-code",
               "--store", tmp_path / "s.sqlite")
    assert proc.returncode == 0, proc.stderr
    assert "10 trial(s) run" in proc.stdout and (tmp_path / "ran").exists()
    proc = cli("mc", sc, "--trials", "12", "--workers", "2", "--no-progress",
               "--store", tmp_path / "s.sqlite", env={"HMAPSEARCH_ALLOW_CODE": "1"})
    assert proc.returncode == 0, proc.stderr
    assert "2 trial(s) run, 10 taken from the store" in proc.stdout


def test_consent_travels_with_each_task_to_workers_that_did_not_inherit_it(tmp_path):
    # a spawned or Dask worker starts without the parent's consent: the task carries it
    from hmapsearch.experiments.experiment import run_chunk

    sc = load_scenario(write_planner(tmp_path, "return {v: 0}", name="carried"))
    with pytest.raises(HmapsearchError, match="names Python code"):
        run_chunk(sc, None, [0], None, False)
    rows = run_chunk(sc, None, [0, 1], None, True)
    assert [r["trial"] for r in rows] == [0, 1]
    assert not registry.code_allowed()  # for that task only
    base._REGISTRY.pop("carried", None)


def test_sys_exit_in_a_module_is_an_error_not_a_clean_exit(tmp_path):
    sc = write_planner(tmp_path, "return {v: 0}", extra="import sys\nsys.exit(0)\n")
    assert_one_line(cli("mc", sc, "--trials", "2", "--no-progress", "--allow-code"),
                    "planner.module 'mine.py' called sys.exit(0) while being imported")


def test_the_digest_covers_the_planner_code_the_map_file_and_the_version(tmp_path,
                                                                        monkeypatch):
    sc_path = write_planner(tmp_path, "return {v: 0}")
    d0 = store_digest(load_scenario(sc_path))
    assert store_digest(load_scenario(sc_path)) == d0
    (tmp_path / "mine.py").write_text((tmp_path / "mine.py").read_text() + "# edited\n")
    assert store_digest(load_scenario(sc_path)) != d0
    h = np.zeros((20, 20))
    h[10, :] = 1.0
    np.save(tmp_path / "h.npy", h)
    arr = tmp_path / "a.toml"
    arr.write_text('[map]\nkind = "array"\nfile = "h.npy"\n[density]\nlast_known = [10, 10.5]\n')
    d1 = store_digest(load_scenario(arr))
    h[11, :] = 1.0
    np.save(tmp_path / "h.npy", h)
    assert store_digest(load_scenario(arr)) != d1
    import hmapsearch

    d2 = store_digest(load_scenario(arr))
    monkeypatch.setattr(hmapsearch, "__version__", "9.9.9")
    assert store_digest(load_scenario(arr)) != d2


def test_an_edited_planner_never_mixes_with_old_rows(tmp_path):
    sc = write_planner(tmp_path, "return {v: 0}")
    st = tmp_path / "s.sqlite"
    assert cli("mc", sc, "--trials", "2", "--workers", "1", "--no-progress", "--store", st,
               "--allow-code").returncode == 0
    before = st.read_bytes()
    (tmp_path / "mine.py").write_text((tmp_path / "mine.py").read_text().replace(
        "return {v: 0}", "return {v: 1}"))
    assert_one_line(cli("mc", sc, "--trials", "4", "--no-progress", "--store", st,
                        "--allow-code"),
                    "was written by scenario 'mine' with other parameters, input files")
    assert st.read_bytes() == before


#: Scenario names and variant labels a hostile file could hold ({outside}: an absolute path
#: beside the working folder).
HOSTILE_NAMES = ["/../../../escaped", "{outside}", "..", "../../..", "\\..\\..\\x",
                 "a\x00b", "a\x01b\x1b[2J", "\u2215..\u2215..\u2215x",
                 "\uff0f\uff0e\uff0e\uff0f\uff0e\uff0e\uff0fx", "x" * 300, "\u00e9" * 200]


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_run_writes_inside_out_whatever_the_names(name, tmp_path, monkeypatch):
    """``run`` without ``--out`` writes ``out/<name>/<variant>``: the scenario's name and its
    variant's label never lead outside ``out/``."""
    from hmapsearch.cli.main import main

    work = tmp_path / "w" / "a" / "b"
    work.mkdir(parents=True)
    name = name.replace("{outside}", str(tmp_path / "outside"))
    (work / "s.toml").write_text(
        f'name = {toml_str(name)}\n[map]\nkind = "cross"\nn = 12\n[run]\nmax_steps = 3\n'
        f'[[variants]]\nname = {toml_str(name)}\nplanner = "random"\n', encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    monkeypatch.chdir(work)
    assert main(["run", "s.toml", "--no-gif"]) == 0
    assert written_outside(tmp_path, work / "out", before) == []
    (folder,) = (work / "out").iterdir()
    assert len(list(folder.iterdir())) == 1  # out/<name>/<variant>/ and nothing beside
    assert (next(folder.iterdir()) / "record.json").is_file()
