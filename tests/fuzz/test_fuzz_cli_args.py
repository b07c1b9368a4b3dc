"""Fuzz: generated argument lists of every command, read from the parser itself (its commands,
positionals, options and their choices), with values valid, odd and wrong.

The commands that run a fixed, long workload (``demo``, ``demo-geo``, ``demo-field``,
``reproduce``) and ``--dask`` (a cluster) are left out: their cost is not the input's. Output
paths are drawn inside the case's output folder (a path the user gives is the one way
elsewhere); input paths anywhere.
"""

from __future__ import annotations

import argparse
import tempfile
from functools import cache
from pathlib import Path

import fuzzkit
from hypothesis import given
from hypothesis import strategies as st
from tomlgen import ODD_TEXT

SKIP_COMMANDS = ("demo", "demo-geo", "demo-field", "reproduce")
SKIP_OPTIONS = ("--dask", "--help", "--version", "--allow-code")
OUTPUT_DESTS = ("out", "store", "csv", "parquet", "dest", "readme", "store_dir")
SMALL = 'name = "small"\n[map]\nkind = "cross"\nn = 12\n[run]\nmax_steps = 10\n'
FILES = {"s.toml": SMALL, "bad.toml": "[map\nn = ", "empty.toml": "",
         "m.toml": '[sighting]\nlonlat = [25.0, 61.0]\nminutes_ago = 1\n'}
INPUTS = st.sampled_from(["s.toml", "bad.toml", "empty.toml", "m.toml", "missing.toml", ".",
                          "out", "../../outside/keep.txt", "@ROOT@/outside", "paper/table1",
                          "paper/nosuch", "/dev/null", "-"]) | ODD_TEXT
OUTPUTS = st.sampled_from(["out", "out/x", "out/x.csv", "out/s.sqlite", "out/a/b/c.png",
                           "out/README.md", "out/x.parquet", "out/h.tif"])
NUMBERS = st.sampled_from(["0", "1", "2", "-1", "1e3", "nan", "x", "", "99999999999999999999"])


@cache
def commands() -> tuple[tuple[tuple[str, ...], tuple[argparse.Action, ...]], ...]:
    """``(command words, its actions)`` for every leaf command of the parser."""
    from hmapsearch.cli.main import build_parser

    out = []

    def walk(parser: argparse.ArgumentParser, words: tuple[str, ...]) -> None:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            out.append((words, tuple(parser._actions)))
            return
        for name, p in subs[0].choices.items():
            if not words and name in SKIP_COMMANDS:
                continue
            walk(p, (*words, name))

    walk(build_parser(), ())
    return tuple(out)


def _value(action: argparse.Action, draw) -> str:
    if action.choices:
        return draw(st.sampled_from(sorted(map(str, action.choices))) | ODD_TEXT)
    if action.dest in OUTPUT_DESTS:
        return draw(OUTPUTS)
    if action.type is not None or action.dest in ("trials", "sample", "steps"):
        if action.dest in ("trials", "sample"):
            return draw(st.sampled_from(["0", "1", "2", "-1", "x", "1.5", ""]))
        return draw(NUMBERS)
    return draw(INPUTS | NUMBERS)


@st.composite
def argv(draw) -> list[str]:
    words, actions = draw(st.sampled_from(commands()))
    args = list(words)
    for a in actions:
        if not a.option_strings and a.nargs != 0:
            if a.nargs == "?" and draw(st.booleans()):
                continue
            args.append(_value(a, draw))
    options = [a for a in actions if a.option_strings
               and not set(a.option_strings) & set(SKIP_OPTIONS)]
    for a in draw(st.lists(st.sampled_from(options), max_size=4)) if options else []:
        args.append(draw(st.sampled_from(a.option_strings)))
        if a.nargs != 0:
            args.append(_value(a, draw))
    if "mc" in words:
        args += ["--trials", "1"] if "--trials" not in args else []
    if draw(st.integers(0, 9)) == 0:
        args.insert(draw(st.integers(0, len(args))), draw(ODD_TEXT | st.just("--nosuch")))
    return args


def check_argv(args: list[str], log=None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        box = fuzzkit.Sandbox(Path(tmp) / "root")
        for name, text in FILES.items():
            box.write(name, text)
        args = [a.replace("@ROOT@", str(box.root)) for a in args]
        out = fuzzkit.run(args, box)
        if log:
            log(out)
        fuzzkit.check(out, box, args)


def test_the_parser_has_commands_to_fuzz():
    names = {w[0] for w, _ in commands()}
    assert {"run", "mc", "plan", "scenarios", "results", "figure", "hmap"} <= names


@given(args=argv())
def test_generated_arguments_run_or_are_refused_in_one_line(warm, log_case, args):
    check_argv(args, log_case)
