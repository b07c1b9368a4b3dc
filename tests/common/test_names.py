"""Names from file content: one file-name sanitiser for every default output path, one text
cleaner for every writer."""

import re
from pathlib import Path

import pytest

from hmapsearch.common.names import (
    DEFAULT_ROOT,
    MAX_FILE_NAME,
    clean_text,
    default_out,
    file_name,
    plain_file_name,
)
from hmapsearch.config import catalog
from hmapsearch.config.scenario import Scenario, load_scenario
from hmapsearch.config.sections import Variant

#: Names a hostile or careless file could hold. Each must become one plain path component.
HOSTILE = [
    "/../../tmp/x", "..", ".", "../x", "a/../../b", "/etc/passwd", "\\..\\..\\x", "C:\\x",
    "a\x00b", "a\x01b\x1b[31m", "\x7f\x85", "\u2215etc\u2215passwd", "\uff0f..\uff0fx",
    "\uff0e\uff0e", "\uff0e\uff0e\uff0fx", "\u2024\u2024/x", "\u202e..", "x" * 300,
    "\u00e9" * 200, "CON", "nul.txt", "", "   ", "\ud800", "~/x", "-rf", "..." * 90,
]


@pytest.mark.parametrize("name", HOSTILE)
def test_file_name_is_one_plain_component_that_stays_inside(name, tmp_path):
    f = file_name(name)
    assert f and f not in (".", "..") and not f.startswith(".")
    assert re.fullmatch(r"[A-Za-z0-9._=-]+", f), f
    assert len(f.encode()) <= MAX_FILE_NAME <= 255
    assert (tmp_path / f).resolve().parent == tmp_path.resolve()
    assert Path(f).name == f and plain_file_name(f)
    out = default_out(name, name)
    assert out.parts[0] == DEFAULT_ROOT.name and len(out.parts) in (1, 3)
    assert all(p == f for p in out.parts[1:])


def test_file_name_keeps_plain_names_and_folds_look_alikes():
    assert file_name("table1") == "table1" and file_name("ppp/1") == "ppp_1"
    assert file_name("map.width=1.5,run.seed=3") == "map.width=1.5_run.seed=3"
    assert file_name("\uff50\uff50\uff50") == "ppp"  # fullwidth letters are letters
    assert file_name("/../../tmp/x") == "tmp_x"
    assert file_name("", fallback="variant") == "variant"
    assert file_name("CON") == "CON_"
    # distinct long names stay distinct, and within the limit
    a, b = file_name("a" * 300), file_name("a" * 299 + "b")
    assert a != b and len(a) == len(b) == MAX_FILE_NAME
    assert default_out("table1", "ppp/1") == Path("out/table1/ppp_1")
    assert default_out("fig4", None) == Path("out/fig4")
    assert not plain_file_name("../x") and not plain_file_name("a/b")
    assert not plain_file_name(3) and not plain_file_name("")


def _old_variant_folder(variant: str) -> str:  # the rule `run` used before, for plain names
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", variant).strip("_") or "variant"


def test_the_shipped_scenarios_keep_their_output_folders():
    names = 0
    for e in catalog.entries():
        if e.kind != "scenario":
            continue
        sc = load_scenario(e.path)
        assert file_name(sc.name) == sc.name
        for v in sc.variant_names():
            assert file_name(v) == _old_variant_folder(v)
            names += 1
    assert names > 20


def test_clean_text_replaces_what_no_writer_can_hold():
    assert clean_text("a\x01b") == "a\ufffdb"
    assert clean_text("a\x1b[31mb\x7f\x85") == "a\ufffd[31mb\ufffd\ufffd"
    assert clean_text("a\ud800b\ufffe") == "a\ufffdb\ufffd"
    assert clean_text("one\ntwo\tthree", keep="\n\t") == "one\ntwo\tthree"
    assert clean_text("one\ntwo") == "one\ufffdtwo"
    for same in ("hiker", "UAV 1 <&> \"x\"", "\u00e9t\u00e9 \u2215 \u5c71", "a  b"):
        assert clean_text(same) is same  # a clean name is left as it is


def test_configs_clean_their_names_once_when_made():
    sc = Scenario(name="a\x01b", description="line\nnext\x02")
    assert sc.name == "a\ufffdb" and sc.description == "line\nnext\ufffd"
    assert Variant(name="v\x00").name == "v\ufffd"
    plain = Scenario(name="table1")
    assert plain.digest() == Scenario(name="table1").digest()
    assert sc.override({"run.seed": 3}).name == "a\ufffdb"
