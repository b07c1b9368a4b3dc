"""TOML text of generated data and the Hypothesis strategies of key values: valid ones (within
the validator's range and the suite's cost caps), edge ones (the bounds, 0, huge, NaN, inf, empty
and odd strings) and wrong ones (another type, out of range)."""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st
from keyspace import Key, base_type, bounds

#: Replaced by the case's sandbox folder when the file is written: an absolute path the run
#: must not write to.
ROOT = "@ROOT@"


# ---------------------------------------------------------------------------- TOML text
def _string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def value(v: Any) -> str:
    """``v`` as a TOML value (inline tables for dicts)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_string(str(k))} = {value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {v!r}")


def document(data: dict[str, Any]) -> str:
    """A TOML document: top-level scalars, then one ``[table]`` per dict, ``[[array]]`` for a
    list of dicts."""
    head, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append(f"[{_string(k)}]")
            tables += [f"{_string(str(kk))} = {value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                tables.append(f"[[{_string(k)}]]")
                tables += [f"{_string(str(kk))} = {value(vv)}" for kk, vv in item.items()]
        else:
            head.append(f"{_string(k)} = {value(v)}")
    return "\n".join(head + tables) + "\n"


# ---------------------------------------------------------------------------- strategies
ODD_TEXT = st.sampled_from([
    "", " ", "a/b", "../../escape", "/../../" + ROOT + "/abs", ROOT + "/abs", "..", ".",
    "a\\b", "a\x00b", "a\x01b", "tab\there", "line\nbreak", "\x7f", "ünï¢ødé", "名前",
    "\u202eevil", "ｆｕｌｌ／ｗｉｄｔｈ", "x" * 300, "CON", "a:b", "*?", "~", "-rf",
])
TEXT = st.one_of(ODD_TEXT, st.text(st.characters(blacklist_categories=("Cs",)), max_size=20))
HUGE_INTS = st.sampled_from([2**31, 2**53 + 1, 2**63 - 1, -(2**63)])
EDGE_FLOATS = st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, 1.7976931348623157e308,
                               -1.0, math.nan, math.inf, -math.inf])


def _num_valid(key: Key, integer: bool) -> st.SearchStrategy:
    lo, hi = bounds(key)
    if integer:
        lo_i = math.ceil(lo) if lo is not None else -5
        hi_i = math.floor(hi) if hi is not None else lo_i + 50
        return st.integers(lo_i, max(lo_i, hi_i))
    lo_f = float(lo) if lo is not None else -1e3
    hi_f = max(lo_f, float(hi) if hi is not None else lo_f + 1e3)
    open_lo = key.lo_open and lo == key.lo
    s = st.floats(lo_f, hi_f, exclude_min=open_lo and hi_f > lo_f, allow_nan=False)
    a, b = math.ceil(lo_f), math.floor(hi_f)
    if b >= a:  # a TOML integer for a float key
        s = s | st.integers(a, b).filter(lambda x: x > lo_f or not open_lo)
    return s


def _num_edge(key: Key, integer: bool) -> st.SearchStrategy:
    picks = [0, 1, -1]
    for b in (key.lo, key.hi):
        if b is not None:
            picks += [b, b + 1, b - 1] if integer else [b, b * (1 + 1e-12) + 1e-12, b - 1e-9]
    if integer:
        return st.sampled_from([int(p) for p in picks]) | HUGE_INTS
    return st.sampled_from([float(p) for p in picks]) | EDGE_FLOATS


def valid(key: Key) -> st.SearchStrategy:
    """A value the validator accepts (as far as the key alone decides)."""
    t = base_type(key)
    if key.options:
        return st.sampled_from(key.options)
    if t in ("int", "float"):
        return _num_valid(key, t == "int")
    if t == "bool":
        return st.booleans()
    if t == "pair":
        x = _num_valid(key, False)
        return st.tuples(x, x).map(sorted).map(list)
    if t in ("floats", "ints"):
        return st.lists(_num_valid(key, t == "ints"), max_size=4)
    if t == "str":
        return TEXT
    return st.just(key.default if key.default is not None else [])


def edge(key: Key) -> st.SearchStrategy:
    """A boundary value: the validator's bounds and one past them, 0, huge, NaN, inf."""
    t = base_type(key)
    if key.options:
        return st.sampled_from(["", key.options[0].upper(), key.options[0] + " ",
                                key.options[0] + "\x00"]) | ODD_TEXT
    if t in ("int", "float"):
        return _num_edge(key, t == "int")
    if t == "pair":
        x = _num_edge(key, False)
        return st.lists(x, min_size=2, max_size=2) | st.lists(x, max_size=3) | x
    if t in ("floats", "ints"):
        return st.lists(_num_edge(key, t == "ints"), max_size=5)
    if t == "str":
        return ODD_TEXT
    return wrong(key)


SCALARS = st.one_of(st.booleans(), st.integers(-3, 3), EDGE_FLOATS, ODD_TEXT)
WRONG = st.one_of(SCALARS, st.lists(SCALARS, max_size=3),
                  st.dictionaries(st.sampled_from(["x", "y", "c", "v", "a"]), SCALARS,
                                  max_size=2))


def wrong(key: Key) -> st.SearchStrategy:
    """A value of any type (mostly the wrong one for the key)."""
    return WRONG


def mixed(key: Key) -> st.SearchStrategy:
    """Mostly valid (three in four), sometimes an edge or a wrong value: a case changes
    several keys, and one refused key ends it before the run."""
    return st.sampled_from(("valid",) * 6 + ("edge", "wrong")).flatmap(
        lambda how: {"valid": valid, "edge": edge, "wrong": wrong}[how](key))
