"""Scenarios and missions shipped with the package, by name (``paper/fig4``, ``examples/...``).

The files live in the package data (``hmapsearch/data/<group>/<name>.toml``), so they run from
any folder and from a wheel: ``hmapsearch run paper/fig4``, ``hmapsearch scenarios list``,
``hmapsearch scenarios copy paper/table1 .``.
"""

from __future__ import annotations

import shutil
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from hmapsearch.common.outputs import atomic_path
from hmapsearch.errors import HmapsearchError

GROUPS = ("paper", "examples", "particles", "comms", "mixture", "scale")


def _group_dir(group: str) -> Path:
    path = Path(str(resources.files("hmapsearch") / "data" / group))
    if not path.is_dir():  # a source checkout without the package data links
        path = Path(__file__).resolve().parents[3] / "scenarios" / group
    return path


@dataclass(frozen=True, kw_only=True, slots=True)
class Entry:
    """A shipped file: its name, path, kind (``scenario`` or ``mission``) and description."""

    name: str
    path: Path
    kind: str
    description: str


def _describe(path: Path) -> tuple[str, str]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return "scenario", ""
    kind = "mission" if "sighting" in data else "scenario"
    return kind, str(data.get("description", ""))


def entries() -> list[Entry]:
    """Every shipped scenario and mission, sorted by name."""
    out = []
    for group in GROUPS:
        folder = _group_dir(group)
        for path in sorted(folder.glob("*.toml")):
            kind, text = _describe(path)
            out.append(Entry(name=f"{group}/{path.stem}", path=path, kind=kind,
                             description=text))
    return out


def names() -> list[str]:
    return [e.name for e in entries()]


def shipped(name: str) -> Path | None:
    """The shipped file of ``name`` (``paper/fig4`` or ``paper/fig4.toml``), or ``None``."""
    name = name.replace("\\", "/").removesuffix(".toml")
    for e in entries():
        if e.name == name:
            return e.path
    return None


def resolve(arg: str | Path, base_dir: str | Path = ".", what: str = "scenario") -> Path:
    """A file path as given (relative to ``base_dir``) when it exists, else the shipped file of
    that name (``paper/fig4`` or ``paper/fig4.toml``).

    Raises:
        HmapsearchError: neither a file nor a shipped name (the message lists the names).
    """
    if not str(arg).strip():  # Path("") is the current folder
        raise HmapsearchError(f"no {what} given ({str(arg)!r}): name a file or a shipped name; "
                              f"shipped: {', '.join(names())}")
    given = Path(arg)
    path = given if given.is_absolute() else Path(base_dir) / given
    if path.exists():
        return path
    found = shipped(str(arg))
    if found is not None:
        return found
    raise HmapsearchError(f"{Path(arg).name}: no such {what} file ({str(arg)!r}), and not a "
                          f"shipped name; shipped: {', '.join(names())}")


def is_mission(path: Path) -> bool:
    """Whether a file reads as a field mission (TOML with ``[sighting]`` and ``[uavs]``)."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False  # the scenario loader says what is wrong with it
    return "sighting" in data and "uavs" in data


def _companions(path: Path) -> list[str]:
    """Files a shipped TOML names relative to itself (a planner module, a map array)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    found = []
    for section, key in (("planner", "module"), ("map", "file"), ("map", "layers"),
                         ("map", "scenario")):
        value = data.get(section, {}).get(key)
        if isinstance(value, str) and not Path(value).is_absolute() and (
                path.parent / value).is_file():
            found.append(value)
    return found


def copy(name: str, dest: str | Path, *, force: bool = False) -> list[Path]:
    """Copy a shipped file, and the files it names beside it, into folder ``dest``.

    Raises:
        HmapsearchError: unknown name, ``dest`` not a folder, or a file there already (unless
            ``force``).
    """
    src = shipped(name)
    if src is None:
        raise HmapsearchError(f"scenarios copy: unknown name {name!r}; shipped: "
                              f"{', '.join(names())}")
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise HmapsearchError(f"scenarios copy: {str(dest)!r} is not a folder")
    files = [src.name, *_companions(src)]
    targets = [dest / f for f in files]
    if not force:
        for t in targets:
            if t.exists() or t.is_symlink():  # a link, dangling or not, is a file there too
                raise HmapsearchError(f"scenarios copy: {str(t)!r} exists already (--force "
                                      "overwrites it)")
    written = []
    for f, t in zip(files, targets, strict=True):
        with atomic_path(t) as tmp:  # renamed onto t: a link there is replaced, not followed
            shutil.copyfile(src.parent / f, tmp)
        written.append(t)
    return written
