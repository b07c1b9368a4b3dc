import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hmapsearch import __version__
from hmapsearch.cli.main import main
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import store_digest
from hmapsearch.experiments.results import FIELDS, check_results, read_records
from hmapsearch.experiments.studies import READINGS, SWEEP_SPEEDS, SWEEP_VARIANTS, study_scenario
from hmapsearch.runs.demo import paper_scenario

TRIALS = 2


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    assert main(["reproduce", "table1", "--trials", str(TRIALS), "--workers", "1",
                 "--no-progress", "--out", str(out)]) == 0
    return out


def _copy(results, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(results, dst)
    return dst


def test_results_folder_holds_records_summaries_and_tables(results):
    rows = read_records(results / "records.csv")
    sc = load_scenario(paper_scenario("table1"))
    sweep = len(SWEEP_SPEEDS) * len(READINGS) * len(SWEEP_VARIANTS)
    assert len(rows) == TRIALS * (len(READINGS) * len(sc.variant_names()) + sweep)
    assert {r["scenario"] for r in rows} == {"table1", "table1@road", "table1@speed=0.05",
                                             "table1@speed=0.2", "table1@road@speed=0.05",
                                             "table1@road@speed=0.2"}
    rows = [r for r in rows if r["scenario"] == "table1"]
    with (results / "records.csv").open() as fh:
        assert tuple(next(csv.reader(fh))) == FIELDS
    assert {(r["variant"], r["trial"]) for r in rows} == {
        (v, i) for v in sc.variant_names() for i in range(TRIALS)}
    assert all(r["seed"] == sc.run.seed and r["scenario"] == "table1" for r in rows)
    assert all((r["T"] is None) == (r["found"] == 0) for r in rows)
    meta = json.loads((results / "reproduce.json").read_text())
    assert meta["version"] == __version__ and meta["trials"] == TRIALS
    t1 = meta["tables"]["table1"]
    assert t1["digest"] == store_digest(sc) and t1["clock"] == sc.run.clock
    assert len(t1["summaries"]) == 12 and len(t1["comparisons"]) == 18
    assert "### Table I" in (results / "reproduce.md").read_text()


def test_results_check_passes_on_fresh_results(results, capsys):
    assert main(["results", "check", str(results), "--sample", "8"]) == 0
    out = capsys.readouterr().out
    assert "re-ran 8 of 64 stored trials" in out and "all match" in out


def test_results_check_reports_a_tampered_record(results, tmp_path, capsys):
    folder = _copy(results, tmp_path)
    path = folder / "records.csv"
    rows = read_records(path)
    victim = next(r for r in rows if r["variant"] == "ppp/2" and r["trial"] == 1)
    victim["steps"] += 1
    if victim["found"]:
        victim["T"] += 1
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(FIELDS))
        w.writeheader()
        w.writerows(rows)
    assert main(["results", "check", str(folder), "--sample", "100"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert [line for line in out if line.startswith("table1 ")] == [
        line for line in out if line.startswith("table1 ppp/2 trial 1: stored ")]
    assert len([line for line in out if line.startswith("table1 ")]) == 1
    # a changed T changes the table of ppp/2 too: reproduce.md is not what the records give
    tables = [line for line in out if line.startswith("reproduce.md is not the tables")]
    assert len(tables) == bool(victim["found"])
    assert f"{1 + len(tables)} difference(s)" in out[-1]
    # a sample drawn by its seed: the same seed, the same sample
    a = check_results(folder, sample=5, seed=3)
    b = check_results(folder, sample=5, seed=3)
    assert a.checked == b.checked == 5 and a.differences == b.differences


def test_results_check_reports_a_changed_scenario(results, tmp_path):
    folder = _copy(results, tmp_path)
    meta = json.loads((folder / "reproduce.json").read_text())
    meta["tables"]["table1"]["digest"] = "0" * 16
    (folder / "reproduce.json").write_text(json.dumps(meta))
    report = check_results(folder, sample=2)
    assert not report.ok and "table1: the scenario has changed" in report.differences[0]


def test_run_replays_a_stored_trial_exactly(results, tmp_path):
    rows = read_records(results / "records.csv")
    for variant, trial in (("ppp/2", 1), ("exhaustive-expanding/1", 0)):
        out = tmp_path / variant.replace("/", "_")
        assert main(["run", str(paper_scenario("table1")), "--variant", variant, "--trial",
                     str(trial), "--no-gif", "--out", str(out)]) == 0
        rec = json.loads((out / "record.json").read_text())
        stored = next(r for r in rows if r["variant"] == variant and r["trial"] == trial)
        assert rec["trial"] == trial and rec["variant"] == variant
        assert {k: rec["result"][k] for k in ("T", "steps")} == {
            "T": stored["T"], "steps": stored["steps"]}
        assert int(rec["result"]["found"]) == stored["found"]


def test_results_check_bad_input_is_one_line(tmp_path):
    for argv in (["results", "check", str(tmp_path)],
                 ["results", "check", str(tmp_path), "--sample", "0"]):
        proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", *argv],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hmapsearch: error: ")


ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "results"


def test_the_committed_results_still_hold(capsys):
    """The drift check: a sample of the committed trials re-run at HEAD gives the same records,
    and the results page holds each committed folder's Markdown, pasted, never typed."""
    from hmapsearch.experiments.results import readme_block

    site = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    for folder in (COMMITTED, COMMITTED / "particles", COMMITTED / "mixture"):
        assert main(["results", "check", str(folder), "--sample", "24", "--seed", "7"]) == 0, \
            capsys.readouterr().out
    for folder, block in ((COMMITTED, ""), (COMMITTED / "particles", "particles"),
                          (COMMITTED / "mixture", "mixture"), (COMMITTED / "comms", "comms"),
                          (COMMITTED / "forecast", "forecast")):
        md = (folder / "reproduce.md").read_text(encoding="utf-8").strip()
        assert readme_block(site, block) == md, f"docs/results.md block {block!r} is not {folder}"


def test_the_readme_holds_only_the_headline_table_of_the_committed_results():
    """The README's one results block is the headline table of ``results/``, generated; the
    long blocks live on the results page."""
    from hmapsearch.experiments.results import HEADLINE, headline_markdown, readme_block

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert readme_block(readme, HEADLINE) == headline_markdown(COMMITTED)
    for block in ("", "particles", "mixture", "comms", "forecast"):
        assert readme_block(readme, block) is None, block
    assert len(headline_markdown(COMMITTED).splitlines()) <= 10


def test_the_headline_table_is_read_off_the_summaries(tmp_path):
    """A hand-made reproduce.json of two rows gives those rows, in percent and steps, beside
    the paper's figures; one without Tables I and II is refused naming the field."""
    from hmapsearch.experiments.results import (
        HEADLINE,
        headline_markdown,
        markers,
        paste_into_readme,
    )

    def row(c, planner, p, t, pp, pt):
        return {"converging": c, "planner": planner, "P": p, "T": t, "paper_P": pp,
                "paper_T": pt}

    tables = {"table1": {"seed": 7, "summaries": [row(1, "ppp", 0.5, 10.0, 0.74, 48.41),
                                                  row(1, "exhaustive-road", 0.25, 20.04, 0.52,
                                                      65.16), row(1, "lawnmower", 0, 0, 0, 0)]},
              "table2": {"summaries": []}}
    (tmp_path / "reproduce.json").write_text(json.dumps({"trials": 4, "tables": tables}))
    md = headline_markdown(tmp_path)
    assert md.splitlines()[0].startswith("`hmapsearch reproduce all --trials 4` (seed 7,")
    assert md.splitlines()[-1] == ("| I, 1 wide | 1 | 50 % | 10.0 | 25 % | 20.0 | 74 %, 48.41 | "
                                   "52 %, 65.16 |")
    assert len(md.splitlines()) == 5
    begin, end = markers(HEADLINE)
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n{begin}\nold\n{end}\n")
    assert main(["results", "readme", str(readme), str(tmp_path), "--headline"]) == 0
    assert readme.read_text() == f"# x\n{begin}\n{md}\n{end}\n"
    (tmp_path / "reproduce.json").write_text(json.dumps({"trials": 4, "tables": {}}))
    with pytest.raises(HmapsearchError, match=r"tables\.table1\.summaries"):
        paste_into_readme(readme, tmp_path, headline=True)


def test_readme_blocks_are_pasted_by_the_folders_block(tmp_path):
    """Each results folder lands between its own markers; the others stay as they are."""
    from hmapsearch.experiments.results import markers, paste_into_readme, readme_block

    (b1, e1), (b2, e2) = markers(), markers("particles")
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n{b1}\nold paper\n{e1}\nmiddle\n{b2}\nold particles\n{e2}\nend\n")
    paper, parts = tmp_path / "paper", tmp_path / "parts"
    for folder, md, meta in ((paper, "new paper", {}), (parts, "new particles",
                                                          {"block": "particles"})):
        folder.mkdir()
        (folder / "reproduce.md").write_text(md + "\n")
        (folder / "reproduce.json").write_text(json.dumps(meta))
    paste_into_readme(readme, parts)
    text = readme.read_text()
    assert readme_block(text, "particles") == "new particles"
    assert readme_block(text) == "old paper"
    paste_into_readme(readme, paper)
    text = readme.read_text()
    assert readme_block(text) == "new paper" and readme_block(text, "particles") == "new particles"
    assert text.startswith("# x\n") and "\nmiddle\n" in text and text.endswith("end\n")


def test_an_end_marker_before_its_begin_marker_is_no_block(tmp_path):
    """A README whose end marker comes first is refused, not pasted into twice."""
    from hmapsearch.experiments.results import markers, paste_into_readme, readme_block

    begin, end = markers("particles")
    text = f"# x\n{end}\nkept\n{begin}\nend\n"
    assert readme_block(text, "particles") is None
    assert readme_block(f"{text}{end}\n", "particles") == "end"
    readme, parts = tmp_path / "README.md", tmp_path / "parts"
    readme.write_text(text)
    parts.mkdir()
    (parts / "reproduce.md").write_text("new particles\n")
    (parts / "reproduce.json").write_text(json.dumps({"block": "particles"}))
    with pytest.raises(HmapsearchError, match="no results markers"):
        paste_into_readme(readme, parts)
    assert readme.read_text() == text


@pytest.mark.parametrize("meta, needle", [
    ({"block": 5, "tables": {}}, "block must be the name of a README results block"),
    ({"block": None}, "got None"),
    ({"block": "../x"}, "got '../x'"),
    ({"block": "\uff50articles"}, "got '\uff50articles'"),  # a look-alike of a word
    ({"block": "a\x00b"}, "got 'a\\x00b'"),
    ({"tables": {"particles/table1": {}}},
     "block '' (the paper's tables) does not fit its tables (particles/table1), which belong "
     "in block 'particles'"),
    ({"block": "particles", "tables": {"table1": {}, "table2@road": {}}},
     "block 'particles' does not fit its tables"),
    ([1], "expected a JSON object, got list"),
    (None, "cannot read"),
    ("{", "not JSON"),
    ("[" * 100_000 + "]" * 100_000, "not JSON (nested too deeply to read)"),
])
def test_a_folder_with_a_bad_block_leaves_the_readme_as_it_was(meta, needle, tmp_path,
                                                                capsys):
    """A bad or missing ``block`` is one line naming the file and the value, exit 2, and no
    block of the README is overwritten (it used to land on the paper's tables)."""
    from hmapsearch.experiments.results import markers

    (b1, e1), (b2, e2) = markers(), markers("particles")
    readme = tmp_path / "README.md"
    text = f"# x\n{b1}\npaper\n{e1}\n{b2}\nparticles\n{e2}\n"
    readme.write_text(text)
    folder = tmp_path / "parts"
    folder.mkdir()
    (folder / "reproduce.md").write_text("new tables\n")
    if meta is not None:
        (folder / "reproduce.json").write_text(meta if isinstance(meta, str)
                                               else json.dumps(meta))
    assert main(["results", "readme", str(readme), str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hmapsearch: error: ")
    assert "reproduce.json" in err and needle in err, err
    assert readme.read_text() == text


@pytest.mark.parametrize("which, meta, kept", [
    ("particles", {"tables": {"table1": {}}}, "'' (the paper's tables)"),
    ("table1", {"block": "particles", "tables": {"particles/table1": {}}}, "'particles'"),
])
def test_reproduce_does_not_write_over_another_blocks_results(which, meta, kept, tmp_path,
                                                              capsys):
    """``reproduce particles --out`` a folder of the paper's tables (or the reverse) is refused
    before any trial; the folder stays as it was. The same block is a re-run: allowed."""
    from hmapsearch.experiments.results import check_out_block

    out = tmp_path / "results"
    out.mkdir()
    files = {"reproduce.json": json.dumps(meta), "reproduce.md": "kept\n",
             "records.csv": "kept\n"}
    for name, text in files.items():
        (out / name).write_text(text)
    assert main(["reproduce", which, "--trials", "1", "--workers", "1", "--no-progress",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hmapsearch: error: --out ")
    assert f"holds the results of block {kept}" in err, err
    assert {p.name: p.read_text() for p in out.iterdir()} == files
    check_out_block(out, meta.get("block", ""), f"reproduce {which}")  # a re-run: no error
    check_out_block(tmp_path / "empty", "particles", "reproduce particles")


def _rewrite(folder, keep):
    """Rewrite ``records.csv`` of ``folder`` with ``keep(lines)`` of its data lines."""
    path = folder / "records.csv"
    head, *lines = path.read_text().splitlines(keepends=True)
    path.write_text(head + "".join(keep(lines)))


@pytest.mark.parametrize("keep, needles", [
    (lambda lines: lines + lines[:1],
     ["table1 exhaustive-road/1: 1 trial(s) stored more than once in records.csv (trial 0)"]),
    (lambda lines: lines[1:],
     ["table1 exhaustive-road/1: 1 of the 2 trials are missing from records.csv (trial 0)"]),
    (lambda lines: [],
     ["table1 exhaustive-road/1: 2 of the 2 trials are missing from records.csv "
      "(trial 0, 1)", "table1@road@speed=0.2 ppp/1: 2 of the 2 trials are missing"]),
    (lambda lines: [*lines, lines[0].replace(",0,", ",2,", 1)],
     ["table1 exhaustive-road/1: records.csv holds trial 2, beyond the 2 trials of "
      "reproduce.json"]),
    (lambda lines: [*lines, lines[0].replace("table1,", "table1@road@speed=0.05,", 1)],
     ["table1@road@speed=0.05 exhaustive-road/1: 1 trial(s) stored more than once"]),
    (lambda lines: [*lines, lines[0].replace("exhaustive-road/1", "nosuch/1", 1)],
     ["table1 nosuch/1: records.csv holds trials of this variant, which reproduce.json does "
      "not name"]),
], ids=["duplicated", "deleted", "header-only", "beyond", "moved", "unnamed-variant"])
def test_results_check_refuses_records_that_are_not_every_trial_once(results, tmp_path,
                                                                     capsys, keep, needles):
    folder = _copy(results, tmp_path)
    assert (folder / "records.csv").read_text().splitlines()[1].startswith(
        "table1,2004,exhaustive-road/1,exhaustive-road,1,0,")
    _rewrite(folder, keep)
    assert main(["results", "check", str(folder), "--sample", "1"]) == 1
    out = capsys.readouterr().out
    for needle in needles:
        assert needle in out, out
    assert "all match" not in out


def test_results_check_refuses_tables_that_are_not_the_records(results, tmp_path, capsys):
    folder = _copy(results, tmp_path)
    md = folder / "reproduce.md"
    text = md.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| 1 | ppp | "))
    md.write_text(text.replace(row, row.replace("| 1 | ppp | ", "| 1 | ppp | 1", 1)))
    assert main(["results", "check", str(folder), "--sample", "1"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("reproduce.md is not the tables its records give: line "), out
    assert repr(row) in out[0] and "1 difference(s)" in out[-1]
    md.unlink()
    assert "reproduce.md: cannot read" in check_results(folder, sample=1).differences[0]


@pytest.mark.parametrize("name, check, readme", [
    ("records.csv", 2, 0), ("reproduce.json", 2, 2), ("reproduce.md", 1, 2), ("README.md", 0, 2),
])
def test_a_file_that_is_not_utf8_is_one_line_naming_it(results, tmp_path, capsys, name, check,
                                                       readme):
    """``results check`` exits 2 on records or summaries it cannot read, 1 when
    ``reproduce.md`` is not text; ``results readme`` refuses to paste from or into such a file
    and leaves the README as it was."""
    from hmapsearch.experiments.results import markers

    folder = _copy(results, tmp_path)
    begin, end = markers()
    (folder / "README.md").write_text(f"# x\n{begin}\nold\n{end}\n")
    path = folder / name
    data = path.read_bytes()
    path.write_bytes(data[:10] + b"\xff" + data[10:])
    before = (folder / "README.md").read_bytes()
    why = "not UTF-8 text (invalid start byte at byte 10: b'\\xff')"
    assert main(["results", "check", str(folder), "--sample", "1"]) == check
    out, err = capsys.readouterr()
    if check == 2:
        assert err.count("\n") == 1 and f"{name}': " in err, err
        assert why in err or "not JSON" in err, err
    if name == "reproduce.md":
        assert "reproduce.md: not UTF-8 (invalid start byte at byte 10)" in out, out
    assert main(["results", "readme", str(folder / "README.md"), str(folder)]) == readme
    err = capsys.readouterr().err
    if readme == 2:
        assert err.count("\n") == 1 and f"{name}': " in err, err
        assert why in err or "not JSON" in err, err
        assert (folder / "README.md").read_bytes() == before


@pytest.mark.parametrize("name", ["..", "..\\..\\x", "table1\x00", "/etc/x", "paper/../../x",
                                  "\uff54able1"])
def test_a_study_name_from_a_results_folder_names_a_shipped_scenario_only(name):
    """The scenario names in a results folder's files are file content: they pick a shipped
    scenario, never a path."""
    with pytest.raises(HmapsearchError, match="unknown scenario"):
        study_scenario(name)
    assert study_scenario("table1").name == "table1"
