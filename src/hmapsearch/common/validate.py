"""Value checks shared by every configuration file (scenarios, layers, missions) and the
TOML loader they use. Each check returns the value, converted, or raises
:class:`~hmapsearch.errors.HmapsearchError` with a message that names the field and the value.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from hmapsearch.errors import HmapsearchError


def finite(value: int | float) -> bool:
    """``value`` is finite as a float (an integer too large for one, as JSON may hold, is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def number(value: Any, name: str, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not finite(value):
        raise HmapsearchError(f"{name} must be a finite number, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise HmapsearchError(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and value > hi:
        raise HmapsearchError(f"{name} must be <= {hi:g}, got {value!r}")
    return float(value)


def integer(value: Any, name: str, *, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise HmapsearchError(f"{name} must be an integer, got {value!r}")
    if lo is not None and value < lo:
        raise HmapsearchError(f"{name} must be >= {lo}, got {value!r}")
    if hi is not None and value > hi:
        raise HmapsearchError(f"{name} must be <= {hi}, got {value!r}")
    return value


def keywords(value: Any, name: str) -> Any:
    """A table of keyword arguments, as given: a table, or ``[key, value]`` pairs (as JSON
    holds a tuple of them)."""
    pairs = list(value.items()) if isinstance(value, dict) else value
    if not isinstance(pairs, list | tuple) or not all(
            isinstance(kv, list | tuple) and len(kv) == 2 and isinstance(kv[0], str)
            for kv in pairs):
        raise HmapsearchError(f"{name} must be a table of keyword arguments, got {value!r}")
    return value


def whole_number(text: str) -> int | None:
    """``text`` as a whole number >= 0 written in ASCII digits (spaces around it allowed), or
    ``None``: ``int`` would also take ``+3``, ``1_000`` and other scripts' digits."""
    text = str(text).strip()
    return int(text) if text.isascii() and text.isdigit() else None


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    if value not in options:
        raise HmapsearchError(f"{name} must be one of {', '.join(options)}; got {value!r}")
    return value


def boolean(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise HmapsearchError(f"{name} must be true or false, got {value!r}")
    return value


def pair(value: Any, name: str, **kw: Any) -> tuple[float, float]:
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return (number(value[0], f"{name}[0]", **kw), number(value[1], f"{name}[1]", **kw))
    raise HmapsearchError(f"{name} must be a pair [a, b] of numbers, got {value!r}")


#: The largest configuration file read (the shipped ones are a few kB).
MAX_CONFIG_BYTES = 1_000_000
#: Seconds per byte of TOML parsing: a 6.9 MB file of one list took 30 s under load.
TOML_SECONDS_PER_BYTE = 4e-6


def load_toml(path: str | Path, what: str, build):
    """Parse a TOML file and ``build(data, base_dir)`` from it.

    A missing file or bad TOML is an error naming ``what`` and the file; an error of ``build``
    is prefixed with the file's name.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise HmapsearchError(
                f"{what} {str(path)!r} is {size / 1e6:.1f} MB, more than the "
                f"{MAX_CONFIG_BYTES / 1e6:g} MB a configuration file may be (reading TOML that "
                f"large takes about {size * TOML_SECONDS_PER_BYTE:.0f} s): list fewer values")
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise HmapsearchError(f"{what} {str(path)!r}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise HmapsearchError(f"{what} {str(path)!r}: not UTF-8 text (byte "
                              f"{exc.object[exc.start]:#04x} at offset {exc.start}); TOML files "
                              "are UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise HmapsearchError(f"{what} {str(path)!r}: not valid TOML: {exc}") from None
    except RecursionError:
        raise HmapsearchError(f"{what} {str(path)!r}: arrays or tables nested too deeply to "
                              "read (no configuration nests more than a few levels)") from None
    try:
        return build(data, base_dir=str(path.parent))
    except HmapsearchError as exc:
        raise HmapsearchError(f"{path.name}: {exc}") from None
    except RecursionError:
        raise HmapsearchError(f"{path.name}: a value nested too deeply (no configuration "
                              "nests more than a few levels)") from None


def top_level(data: dict[str, Any], what: str, known: tuple[str, ...]) -> dict[str, str]:
    """Check a config file's top-level keys against ``known``; its ``name`` and
    ``description`` (strings when given).

    Raises:
        HmapsearchError: an unknown key (naming ``what`` and the known ones), or a name or
            description that is not a string.
    """
    for key in data:
        if key not in known:
            raise HmapsearchError(f"{what}: unknown key {key!r}; known: {', '.join(known)}")
    out: dict[str, str] = {}
    for key in ("name", "description"):
        if key in data:
            if not isinstance(data[key], str):
                raise HmapsearchError(f"{key} must be a string, got {data[key]!r}")
            out[key] = data[key]
    return out


def plain(x: Any) -> Any:
    """``x`` with tuples turned into lists, in nested dicts and lists (for JSON and TOML)."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    return x
