"""Every code block of the README and the docs site, so that no snippet can rot.

- ``python`` blocks run, in page order, one namespace per page, from the repository root, with
  the trial counts cut to a few (:data:`SMALL`); ``python no-run`` blocks (written
  ``{.python .no-run}``, which the site renders as Python) are only compiled.
- ``bash`` / ``sh`` blocks are never run (they start long jobs): each ``hmapsearch`` line is
  parsed by the real argparse parser, each ``make`` target must exist in the Makefile, each
  ``pip install 'hmapsearch[extra]'`` extra in pyproject.toml, each ``python FILE`` file in
  the repository.
- ``toml`` blocks parse.
- Every public name the pages show (``from hmapsearch... import ...``, ``import hmapsearch...``
  and dotted ``hmapsearch.x.y`` names in backticks) imports.
- The README is short: under 200 lines, opening with the two commands.
- Each tutorial script (``docs/tutorials/*.py``) runs.
"""

from __future__ import annotations

import re
import runpy
import shlex
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)
#: Trial and episode counts cut to a few: the blocks show the real ones.
SMALL = ((re.compile(r"trials=\d+"), "trials=2"), (re.compile(r"workers=\d+"), "workers=1"),
         (re.compile(r"(summarise_episodes\([^)]*,\s*)\d+\)"), r"\g<1>2)"))


def info_words(info: str) -> str:
    """A fence's info string as words: ``{.python .no-run}`` (the form the site renders as
    Python) reads as ``python no-run``."""
    info = info.strip()
    if info.startswith("{") and info.endswith("}"):
        return " ".join(w.lstrip(".") for w in info[1:-1].split())
    return info


def blocks(page: Path) -> list[tuple[str, str]]:
    return [(info_words(m.group(1)), m.group(2))
            for m in FENCE.finditer(page.read_text("utf-8"))]


def _id(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


PYTHON_PAGES = [p for p in PAGES if any(i.split()[:1] == ["python"] for i, _ in blocks(p))]


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=_id)
def test_the_python_blocks_of_a_page_run(page, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for info, code in blocks(page):
        words = info.split()
        if words[:1] != ["python"]:
            continue
        for pattern, repl in SMALL:
            code = pattern.sub(repl, code)
        compiled = compile(code, f"{_id(page)} block", "exec")
        if "no-run" not in words:
            exec(compiled, namespace)


def _check_shell_line(line: str, makefile: str, extras: set[str]) -> None:
    from hmapsearch.cli.main import build_parser

    words = shlex.split(line, comments=True)
    if not words:
        return
    if words[0] == "hmapsearch":
        try:
            build_parser().parse_args(words[1:])
        except SystemExit as exc:
            raise AssertionError(f"does not parse: {line!r}") from exc
    elif words[0] == "make":
        for target in words[1:]:
            assert re.search(rf"^{re.escape(target)}:", makefile, re.M), line
    elif words[:2] == ["pip", "install"]:
        for spec in words[2:]:
            extra = re.fullmatch(r"hmapsearch\[([\w,-]+)\]", spec)
            assert extra and set(extra.group(1).split(",")) <= extras, line
    elif words[0] == "python":
        assert (ROOT / words[1]).is_file(), line


def test_the_shell_lines_name_commands_options_targets_and_files_that_exist():
    makefile = (ROOT / "Makefile").read_text("utf-8")
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))
    extras = set(pyproject["project"]["optional-dependencies"])
    seen = 0
    for page in PAGES:
        for info, code in blocks(page):
            if info.split()[:1] not in (["bash"], ["sh"]):
                continue
            # a line ending in a backslash or an unfinished quote goes on
            for line in re.sub(r"\\\n\s*", " ", code).splitlines():
                if line.startswith(" ") and not line.strip().startswith(("hmapsearch", "make")):
                    continue  # a comment's continuation
                _check_shell_line(line, makefile, extras)
                seen += 1
    assert seen > 20


def test_the_toml_blocks_parse():
    for page in PAGES:
        for info, code in blocks(page):
            if info.split()[:1] == ["toml"]:
                tomllib.loads(code)


def names_in(text: str) -> set[str]:
    """``module:name`` or ``module`` of every public name a page's text shows."""
    names: set[str] = set()
    for mod, what in re.findall(r"from (hmapsearch[\w.]*) import (\([^)]*\)|[^\n]+)", text):
        for name in re.findall(r"\w+", re.sub(r"#[^\n]*", "", what)):  # comments per line
            names.add(f"{mod}:{name}")
    for mods in re.findall(r"^\s*import (hmapsearch[^\n#;]*)", text, re.M):
        for mod in mods.split(","):
            names.add(mod.split(" as ")[0].strip())
    for dotted in re.findall(r"`(hmapsearch(?:\.\w+)+)", text):
        names.add(dotted)
    for dotted in re.findall(r"^::: (hmapsearch[\w.]*)", text, re.M):
        names.add(dotted)
    return names


def shown_names() -> set[str]:
    """``module:name`` or ``module`` of every public name the pages show."""
    return set().union(*(names_in(page.read_text("utf-8")) for page in PAGES))


def _resolve(name: str) -> object:
    import importlib

    if ":" in name:
        mod, attr = name.split(":")
        return getattr(importlib.import_module(mod), attr)
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


def test_every_public_name_the_pages_show_imports():
    names = shown_names()
    assert "hmapsearch.sim:run_trial" in names and "hmapsearch.planners.Planner" in names
    broken = []
    for name in sorted(names):
        try:
            _resolve(name)
        except (ImportError, AttributeError) as exc:
            broken.append(f"{name}: {exc}")
    assert not broken, broken


def test_the_readme_is_short_and_opens_with_the_two_commands():
    text = (ROOT / "README.md").read_text("utf-8")
    assert len(text.splitlines()) < 200
    first = blocks(ROOT / "README.md")[0]
    assert first[0] == "sh" and [ln.split()[:2] for ln in first[1].splitlines()] == [
        ["make", "demo"], ["make", "test"]]
    assert [ln for ln in text.splitlines() if ln.strip()][1] == "```sh"  # right after the title


@pytest.mark.parametrize("script", sorted((ROOT / "docs" / "tutorials").glob("*.py")),
                         ids=lambda p: p.name)
def test_a_tutorial_runs(script, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    runpy.run_path(str(script), run_name="__tutorial__")
    assert list(tmp_path.glob("*.png"))


def test_a_wrong_option_target_extra_or_name_is_caught():
    makefile = (ROOT / "Makefile").read_text("utf-8")
    for line in ("hmapsearch mc scenarios/paper/table1.toml --trails 5", "make no-such-target",
                 "pip install 'hmapsearch[nosuch]'", "python scenarios/examples/missing.py"):
        with pytest.raises(AssertionError):
            _check_shell_line(line, makefile, {"geo"})
    _check_shell_line("hmapsearch mc scenarios/paper/table1.toml --trials 5", makefile, set())
    with pytest.raises(AttributeError):
        _resolve("hmapsearch.sim:run_trail")
    with pytest.raises(ModuleNotFoundError):
        _resolve("hmapsearch.sim.nosuch:run_trial")


def test_a_no_run_block_is_compiled_not_run(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("```{.python .no-run}\nraise SystemExit\n```\n```python\nx = 1\n```\n")
    assert blocks(page) == [("python no-run", "raise SystemExit\n"), ("python", "x = 1\n")]


def test_the_names_of_import_lines_are_read_whole():
    text = ("```python\nimport hmapsearch.env.search_v0 as sv, hmapsearch.sim\n"
            "from hmapsearch.sim import (Trial,  # a comment\n    run_trial)\n"
            "from hmapsearch.density import propagate  # eq. 6\n```\n"
            "`hmapsearch.experiments.checks.check_planner` checks it.\n")
    assert names_in(text) == {"hmapsearch.env.search_v0", "hmapsearch.sim",
                              "hmapsearch.sim:Trial", "hmapsearch.sim:run_trial",
                              "hmapsearch.density:propagate",
                              "hmapsearch.experiments.checks.check_planner"}
