"""The runs behind ``hmapsearch reproduce``, by name: a paper table, the target reading and the
target speed. ``table1`` is the paper scenario as shipped; ``table1@road`` the second target
reading; ``table1@speed=0.05`` the speed sweep of the paper's conclusion 3; a shipped name with
its group (``particles/table2``) is that scenario as shipped. Records carry the
name, so ``hmapsearch results check`` rebuilds the scenario of every stored trial.
"""

from __future__ import annotations

from hmapsearch.demo import paper_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.scenario import Scenario, load_scenario

#: The target readings (SPEC §7): the paper scenarios' own first, then the second reading.
READINGS = ("random-heading", "road")
#: The speed sweep of conclusion 3: 1/20 and 1/5 of the UAV speed beside the tables' 1/10.
SWEEP_SPEEDS = (0.05, 0.2)
SWEEP_VARIANTS = ("ppp/1", "exhaustive-road/1")


def study_name(table: str, reading: str | None = None, speed: float | None = None) -> str:
    """``table1``, ``table1@road``, ``table1@speed=0.05``: a paper scenario and its changes."""
    name = table
    if reading not in (None, READINGS[0]):
        name += f"@{reading}"
    if speed is not None:
        name += f"@speed={speed:g}"
    return name


def study_scenario(name: str) -> Scenario:
    """The scenario of a study name (see :func:`study_name`).

    Raises:
        HmapsearchError: an unknown table or change.
    """
    from hmapsearch.catalog import shipped
    from hmapsearch.names import plain_file_name

    table, *changes = name.split("@")  # from a results folder's files: a shipped name only
    path = (shipped(table) if "/" in table
            else paper_scenario(table) if plain_file_name(table) else None)
    if path is None or not path.exists():
        raise HmapsearchError(f"unknown scenario {name!r}")
    sc = load_scenario(path)
    sets: dict[str, object] = {}
    for ch in changes:
        if ch in READINGS:
            sets["target.motion"] = ch
        elif ch.startswith("speed="):
            try:
                sets["target.speed"] = float(ch.partition("=")[2])
            except ValueError:
                raise HmapsearchError(f"unknown scenario {name!r}") from None
        else:
            raise HmapsearchError(f"unknown scenario {name!r}")
    return sc.override(sets) if sets else sc


def planned_studies(tables: list[str]) -> list[tuple[str, str, float | None, list[str] | None]]:
    """What ``hmapsearch reproduce`` runs, in order: ``(table, reading, swept speed or None,
    variants or None)``."""
    out = [(t, r, None, None) for r in READINGS for t in tables]
    out += [(t, r, s, list(SWEEP_VARIANTS)) for r in READINGS for t in tables
            for s in SWEEP_SPEEDS]
    return out
