import tomllib
from importlib import resources
from pathlib import Path

import pytest

from hmapsearch.cli.main import main
from hmapsearch.config import catalog
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError


def test_every_shipped_file_is_listed_and_loads():
    entries = catalog.entries()
    names = [e.name for e in entries]
    for name in ("paper/fig3", "paper/fig4", "paper/table1", "paper/table2", "examples/sweep",
                 "examples/custom_planner", "examples/field-mission"):
        assert name in names
    for e in entries:
        if e.kind == "mission":
            from hmapsearch.field.mission import load_mission

            load_mission(e.path)
        else:
            load_scenario(e.path)
        assert e.description


def test_shipped_files_are_package_data():
    # what the wheel takes: the globs of pyproject.toml under the package's data folder
    root = Path(__file__).resolve().parents[2]
    cfg = tomllib.loads((root / "pyproject.toml").read_text())
    globs = cfg["tool"]["setuptools"]["package-data"]["hmapsearch"]
    data = Path(str(resources.files("hmapsearch")))
    shipped = {p.relative_to(data).as_posix() for g in globs for p in data.glob(g)}
    for group in catalog.GROUPS:
        for f in (root / "scenarios" / group).iterdir():
            if f.suffix in (".toml", ".py"):
                assert f"data/{group}/{f.name}" in shipped


def test_resolve_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert catalog.resolve("paper/fig4").name == "fig4.toml"
    assert catalog.resolve("paper/fig4.toml") == catalog.resolve("paper/fig4")
    (tmp_path / "paper").mkdir()
    (tmp_path / "paper" / "fig4.toml").write_text("name = 'mine'\n")
    # a file wins over a name
    assert catalog.resolve("paper/fig4.toml") == Path("paper/fig4.toml")
    assert catalog.resolve("paper/fig4").name == "fig4.toml" != Path("paper/fig4.toml")
    with pytest.raises(HmapsearchError, match="not a shipped name; shipped: paper/fig3"):
        catalog.resolve("paper/fig5")


def test_copy_writes_the_file_and_what_it_names(tmp_path, capsys):
    assert main(["scenarios", "copy", "paper/table1", str(tmp_path)]) == 0
    assert (tmp_path / "table1.toml").read_bytes() == catalog.resolve("paper/table1").read_bytes()
    assert main(["scenarios", "copy", "paper/table1", str(tmp_path)]) == 2  # no overwrite
    assert "exists already" in capsys.readouterr().err
    assert main(["scenarios", "copy", "paper/table1", str(tmp_path), "--force"]) == 0
    written = catalog.copy("examples/custom_planner", tmp_path / "cp")
    assert sorted(p.name for p in written) == ["custom_planner.toml", "my_planner.py"]
    sc = load_scenario(tmp_path / "cp" / "custom_planner.toml")
    assert (tmp_path / "cp" / sc.planner.module).read_bytes() == (
        catalog.resolve("examples/custom_planner").parent / "my_planner.py").read_bytes()


def test_list_and_run_by_name(tmp_path, monkeypatch, capsys):
    assert main(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    assert "paper/table1 " in out and "examples/field-mission   mission " in out
    monkeypatch.chdir(tmp_path)
    assert main(["run", "paper/table1", "--variant", "ppp/2", "--no-gif"]) == 0
    assert (tmp_path / "out" / "table1" / "ppp_2" / "record.json").exists()  # per variant
    assert main(["run", "paper/fig4", "--no-gif"]) == 0  # no variants: out/<name>
    assert (tmp_path / "out" / "fig4" / "record.json").exists()


@pytest.mark.parametrize("dangling", [False, True])
def test_copy_replaces_a_link_at_the_destination_and_never_writes_its_target(tmp_path,
                                                                          dangling):
    elsewhere = tmp_path / "elsewhere.toml"
    if not dangling:
        elsewhere.write_text("kept\n")
    dest = tmp_path / "dest"
    dest.mkdir()
    (dest / "table1.toml").symlink_to(elsewhere)
    with pytest.raises(HmapsearchError, match="exists already"):  # a link is a file there
        catalog.copy("paper/table1", dest)
    catalog.copy("paper/table1", dest, force=True)
    assert not (dest / "table1.toml").is_symlink()
    assert (dest / "table1.toml").read_bytes() == catalog.resolve("paper/table1").read_bytes()
    assert elsewhere.read_text() == "kept\n" if not dangling else not elsewhere.exists()
    assert sorted(p.name for p in dest.iterdir()) == ["table1.toml"]  # no temporary left


def test_variants_lists_the_names_variant_takes(capsys, tmp_path):
    assert main(["scenarios", "variants", "paper/table1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [ln.split()[0] for ln in lines]
    assert names == load_scenario(catalog.resolve("paper/table1")).variant_names()
    assert lines[0].split()[1:] == ["exhaustive-road,", "1", "converging"]
    path = tmp_path / "one.toml"
    path.write_text('name = "one"\n[[variants]]\nname = "fast"\nplanner = "greedy"\n'
                    'converging = 2\nset = { "target.speed" = 0.3 }\n')
    assert main(["scenarios", "variants", str(path)]) == 0
    assert capsys.readouterr().out == "fast  greedy, 2 converging; sets target.speed\n"
    assert main(["scenarios", "variants", "paper/fig4"]) == 0
    assert capsys.readouterr().out == "fig4: no variants (runs as it is)\n"


def test_variants_names_what_a_variant_leaves_to_the_scenario(capsys, tmp_path):
    # no planner and no count of its own: the scenario's (ppp, 1), not "None"
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\n[[variants]]\nname = "plain"\n[[variants]]\nname = "s"\n'
                    'set = { "vehicles.converging" = 3 }\n')
    assert main(["scenarios", "variants", str(path)]) == 0
    assert capsys.readouterr().out == ("plain  ppp, 1 converging\n"
                                       "s      ppp, 3 converging; sets vehicles.converging\n")
