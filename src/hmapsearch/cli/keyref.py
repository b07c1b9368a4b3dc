"""The key reference of scenario and mission files, generated from the config dataclasses.

Each key's type and default come from its dataclass field, its description from the class's
``Attributes:`` docstring, its unit and paper equation from :data:`SCENARIO_META` (scenario
keys) or the field's metadata (mission keys). ``python -m hmapsearch.cli.keyref docs/keys.md``
(``make keys``) writes the file; a test checks that the committed file equals the generated one.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from dataclasses import MISSING
from pathlib import Path

from hmapsearch.config.scenario import KIND_ONLY, SECTIONS

#: ``section.key -> (unit, paper equation or SPEC section)`` for every scenario key.
SCENARIO_META: dict[str, tuple[str, str]] = {
    "map.kind": ("", "Fig. 1 (cross: 1a, three_roads: 1b)"),
    "map.n": ("cells", "§2"),
    "map.width": ("cells", "eq. 11"),
    "map.c": ("1", "eq. 11"),
    "map.angles": ("degrees", "Fig. 1b"),
    "map.file": ("", "§4: H"),
    "map.layers": ("", "§4: H from GIS layers"),
    "map.last_known_lonlat": ("degrees", "§3: centre of p(0)"),
    "map.last_known_xy": ("m (grid CRS)", "§3: centre of p(0)"),
    "map.start_time": ("ISO 8601", ""),
    "map.step_seconds": ("s", ""),
    "density.sigma": ("cells / sqrt(time)", "eqs. 4-6"),
    "density.dt": ("time per step", "eq. 6"),
    "density.sigma0": ("cells", "§3: p(0)"),
    "density.eps_rel": ("1 (times c)", "eq. 13"),
    "density.boundary": ("", "eq. 6 (boundary)"),
    "density.hmap_mode": ("", "eq. 7"),
    "density.strict": ("", "eq. 6 (stability)"),
    "density.last_known": ("cells", "§3: centre of p(0)"),
    "density.model": ("", "§3-4 / SPEC §11"),
    "density.module": ("", ""),
    "density.particles": ("particles", "SPEC §11"),
    "density.motion": ("", "SPEC §11 (the target's motion models)"),
    "density.speed": ("cells / step", "SPEC §11"),
    "density.turn_prob": ("1 / step", "SPEC §11"),
    "density.road_share": ("1", "SPEC §11"),
    "density.ess": ("1 (times N)", "SPEC §11 (resampling)"),
    "density.resampler": ("", "SPEC §11 (resampling)"),
    "density.regulariser": ("", "SPEC §11 (resampling)"),
    "density.jitter": ("cells", "SPEC §11 (resampling)"),
    "density.speed_jitter": ("1 (times hi - lo)", "SPEC §11 (resampling)"),
    "density.reseed_below": ("1 (share of the weight)", "SPEC §11 (re-seeding)"),
    "density.reseed_from": ("", "SPEC §11 (re-seeding)"),
    "density.predict_particles": ("particles", "SPEC §11 (prediction)"),
    "density.components": ("tables (model, weight, its keys)", "multiple-model density"),
    "density.smooth": ("passes", "multiple-model density"),
    "density.bandwidth": ("1 (kernel variance x N / A)", "multiple-model density"),
    "vehicles.count": ("", "§6"),
    "vehicles.converging": ("", "§8: converging mode"),
    "vehicles.starts": ("cells; heading x 45°", "eq. 8"),
    "vehicles.footprint": ("cells", "§6"),
    "vehicles.pd": ("1", "§6"),
    "vehicles.pfa": ("1", "§6"),
    "vehicles.drive_detects_mobile": ("", "§8: drive-search mode"),
    "vehicles.drive_lookahead": ("steps", "§8"),
    "target.speed": ("cells / step", "§7"),
    "target.motion": ("", "§7: the target's reading"),
    "target.start_radius": ("cells", "§7"),
    "target.static": ("cells", "eq. 10"),
    "target.prior": ("cells", "eq. 9"),
    "planner.name": ("", "§8"),
    "planner.lookahead": ("steps", "§8: PPP"),
    "planner.flat_tol": ("1 (times the map's max)", "§8: PPP"),
    "planner.map": ("", "eq. 12"),
    "planner.time_indexed": ("", "§8: PPP, beam"),
    "planner.beam_width": ("paths", "§8: beam"),
    "planner.module": ("", ""),
    "planner.params": ("", ""),
    "run.max_steps": ("steps", "§9"),
    "run.clock": ("", "§9"),
    "run.arrival_radius": ("cells", "§9"),
    "run.stop_on_detection": ("", ""),
    "run.seed": ("", "§9"),
    "run.snapshots": ("steps", "Fig. 3"),
    "comms.enabled": ("", "§6: communication"),
    "comms.range": ("cells", "§6: communication"),
    "comms.range_m": ("world units (m)", "§6: communication"),
    "comms.loss": ("1 (per link, per message)", "§6: communication"),
    "comms.latency": ("steps", "§6: communication"),
    "comms.period": ("steps", "§6: communication"),
    "comms.relay": ("", "§6: communication"),
    "comms.history": ("steps", "§6: communication (late looks)"),
}

VARIANTS = """\
### `[[variants]]` and `[sweep]`

| key | type | description |
|---|---|---|
| `name` | `str` | The variant's name (`run --variant NAME`). |
| `planner` | `str` | Shorthand for `planner.name`. |
| `converging` | `int` | Shorthand for `vehicles.converging`. |
| `set` | table | Dotted keys (`"run.max_steps" = 200`) replaced in this variant. |

`[sweep]` lists values per dotted key (`"vehicles.converging" = [1, 2, 3]`) and makes one
variant per combination.
"""


def attributes(cls: type) -> dict[str, str]:
    """The ``Attributes:`` section of a Google-style class docstring, name -> one-line text."""
    import inspect

    doc = inspect.cleandoc(cls.__doc__ or "")
    out: dict[str, str] = {}
    inside, current = False, None
    for line in doc.splitlines():
        if line.strip() == "Attributes:":
            inside = True
            continue
        if not inside:
            continue
        if not line.strip():
            current = None
            continue
        m = re.match(r"^ {4}(\w+): (.*)$", line)
        if m:
            current = m.group(1)
            out[current] = m.group(2).strip()
        elif current is not None:
            out[current] += " " + line.strip()
    return out


def _default(f: dataclasses.Field) -> str:
    if f.default is MISSING and f.default_factory is MISSING:
        return "required"
    v = f.default if f.default is not MISSING else f.default_factory()
    if v is None:
        return "none"
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        v = list(v)
    return f"`{v!r}`".replace("(", "[").replace(")", "]")


def _cell(text: str) -> str:
    """Docstring text as a Markdown table cell (reST roles and literals to code spans)."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text).replace("``", "`")
    return text.replace("|", "\\|")


#: The design notes' sections the table cites, as the documentation's pages name them.
_WHERE = (("SPEC §11", "density models: particles"), ("§2", "model: grid and time"),
          ("§3-4", "model: density and H"), ("§3", "model: density"), ("§4", "model: H"),
          ("§6", "model: vehicles and sensors"), ("§7", "model: the true target"),
          ("§8", "planners"), ("§9", "clocks, P and T"))


def _where(eq: str) -> str:
    """``eq`` with a design-notes section replaced by the documentation page that holds it
    (the notes are not part of the package)."""
    for old, new in _WHERE:
        if old in eq:
            eq = eq.replace(old, new, 1)
    return eq


def section_table(section: str, cls: type, meta, kinds: bool = False) -> str:
    """A Markdown table of one section's keys.

    Raises:
        KeyError: a key without a description or without unit/equation entry.
    """
    desc = attributes(cls)
    head = "| key | type | default | unit | paper | description |"
    if kinds:
        head = "| key | type | default | unit | paper | map kinds | description |"
    rows = [f"### `[{section}]`", "", head, "|---" * head.count(" | ") + "|---|"]
    for f in dataclasses.fields(cls):
        key = f"{section}.{f.name}"
        if f.name not in desc:
            raise KeyError(f"{cls.__name__} documents no attribute {f.name!r}")
        unit, eq = meta(key, f)
        cells = [f"`{f.name}`", f"`{_cell(str(f.type))}`", _default(f), unit or "—",
                 _where(eq) if eq else "—"]
        if kinds:
            cells.append(", ".join(KIND_ONLY.get(key, ("all",))))
        cells.append(_cell(desc[f.name]))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def _scenario_meta(key: str, f: dataclasses.Field) -> tuple[str, str]:
    if key not in SCENARIO_META:
        raise KeyError(f"keyref.SCENARIO_META has no entry for {key!r}")
    return SCENARIO_META[key]


def _mission_meta(key: str, f: dataclasses.Field) -> tuple[str, str]:
    if key.startswith("planner."):
        return _scenario_meta(key, f)
    if "unit" not in f.metadata:
        raise KeyError(f"mission key {key!r} has no unit/eq metadata")
    return f.metadata["unit"], f.metadata["eq"]


def generate() -> str:
    """The whole reference, as Markdown."""
    from hmapsearch.field import mission

    parts = [
        "# Key reference",
        "",
        "Generated from the config dataclasses by `python -m hmapsearch.cli.keyref docs/keys.md`"
        " (`make keys`); do not edit by hand. *paper* names the equation of Kanchanavally, "
        "Ordóñez and Layne (ACC 2004), or the part of [the model](concepts/model.md), "
        "[density models](concepts/density-models.md), [planners](concepts/planners.md) or "
        "[clocks, P and T](concepts/clocks.md) a key belongs to. "
        "An unknown key, a wrong type or a bad value is a one-line error naming the key.",
        "",
        "## Scenario files (`hmapsearch run`, `mc`)",
        "",
        "Top level: `name` (`str`), `description` (`str`), then the tables below. A key that "
        "the chosen `map.kind` does not read (column *map kinds*) is refused.",
        "",
    ]
    for section, cls in SECTIONS.items():
        parts.append(section_table(section, cls, _scenario_meta, kinds=True))
    parts.append(VARIANTS)
    parts += [
        "## Mission files (`hmapsearch plan`)",
        "",
        "Top level: `name` (`str`), `description` (`str`); `[sighting]`, `[map]` and `[uavs]` "
        "are required. One cell of the plan's map is one footprint, one step the time to fly "
        "it; the scenario keys in cells and steps follow from these.",
        "",
    ]
    for section, cls in mission.SECTIONS.items():
        parts.append(section_table(section, cls, _mission_meta))
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = generate()
    if argv:
        Path(argv[0]).parent.mkdir(parents=True, exist_ok=True)
        Path(argv[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
