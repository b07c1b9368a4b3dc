"""The shape of the package: layers, no import circles, no private imports, small kernels."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "hmapsearch"
# the model: knows no scenario file and no assembly
MODEL = ("hmapsearch.sim", "hmapsearch.density", "hmapsearch.planners", "hmapsearch.terrain",
         "hmapsearch.hmap", "hmapsearch.grid", "hmapsearch.searchmap", "hmapsearch.vehicle",
         "hmapsearch.target")
# the applications on top of everything
APPS = ("hmapsearch.cli", "hmapsearch.runs", "hmapsearch.experiments", "hmapsearch.field",
        "hmapsearch.env")


def _modules() -> dict[str, Path]:
    out = {}
    for p in SRC.rglob("*.py"):
        parts = p.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _imports(name: str, path: Path, known: set[str]) -> list[tuple[str, list[str]]]:
    """``(module, imported names)`` for every import in the file, at any depth (function
    bodies and ``TYPE_CHECKING`` blocks count)."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            names = [a.name for a in node.names]
            subs = [f"{base}.{n}" for n in names if f"{base}.{n}" in known]
            out += [(s, []) for s in subs]
            rest = [n for n in names if f"{base}.{n}" not in known]
            if rest or not subs:
                out.append((base, rest))
    return [(m, n) for m, n in out if m.split(".")[0] == "hmapsearch"]


@pytest.fixture(scope="module")
def graph():
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def _in(mod: str, prefixes) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in prefixes)


def test_no_import_circles(graph):
    edges = {m: {t for t, _ in imps if t in graph and t != m} for m, imps in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                cycle = [*stack[stack.index(t):], t]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)


def test_no_module_imports_another_modules_private_names(graph):
    bad = [(m, t, n) for m, imps in graph.items() for t, names in imps for n in names
           if n.startswith("_") and not n.startswith("__") and t != m]
    assert not bad, f"private names imported across modules: {bad}"


def test_the_model_knows_no_scenario_and_only_assemble_bridges_them(graph):
    for m, imps in graph.items():
        targets = {t for t, _ in imps}
        if _in(m, MODEL):
            wrong = {t for t in targets if _in(t, ("hmapsearch.config.scenario",
                                                   "hmapsearch.config.assemble"))}
            assert not wrong, f"{m} (model layer) imports {sorted(wrong)}"
    bridges = [m for m, imps in graph.items() if not _in(m, APPS)
               and any(_in(t, ("hmapsearch.config.scenario",)) for t, _ in imps)
               and any(_in(t, ("hmapsearch.sim", "hmapsearch.terrain")) for t, _ in imps)]
    assert bridges == ["hmapsearch.config.assemble"]


# the one module that may dispatch on ``map.kind`` (the map kinds' registry)
MAP_KIND_REGISTRY = "hmapsearch.config.mapkinds"


def _names_a_map_kind(node: ast.expr) -> bool:
    """A string constant that names a registered map kind, or a tuple, list or set holding
    one."""
    from hmapsearch.config.mapkinds import map_kind_names

    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_names_a_map_kind(e) for e in node.elts)
    return isinstance(node, ast.Constant) and node.value in map_kind_names()


def _is_kind(node: ast.expr) -> bool:
    """``<anything>.kind`` or a name ``kind``."""
    return (isinstance(node, ast.Attribute) and node.attr == "kind") or (
        isinstance(node, ast.Name) and node.id == "kind")


def _is_map_kind(node: ast.expr) -> bool:
    """``<anything>.map.kind``, or ``m.kind`` where ``m`` is the map section by name."""
    return isinstance(node, ast.Attribute) and node.attr == "kind" and (
        (isinstance(node.value, ast.Attribute) and node.value.attr == "map")
        or (isinstance(node.value, ast.Name) and node.value.id in ("m", "map", "map_cfg")))


def kind_comparisons(text: str) -> list[tuple[int, str]]:
    """``(line, source)`` of every comparison of a kind with the name of a map kind, and of
    every comparison of a map's kind with anything, in ``text``."""
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            by_name = any(_is_kind(s) for s in sides) and any(_names_a_map_kind(s) for s in sides)
            if by_name or any(_is_map_kind(s) for s in sides):
                out.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.Match) and (_is_map_kind(node.subject) or (
                _is_kind(node.subject))):
            out.append((node.lineno, f"match {ast.unparse(node.subject)}"))
    return out


def test_the_kind_comparisons_are_found():
    """The check itself: each way of dispatching on a map kind by its name is caught."""
    found = kind_comparisons('if sc.map.kind == "terrain": pass\n'
                             'if m.kind in ("cross", "three_roads"): pass\n'
                             'if self.kind != "array": pass\n'
                             'if kind == "cross": pass\n'
                             'if scenario.map.kind is TERRAIN: pass\n'
                             'match sc.map.kind:\n    case "cross": pass\n')
    assert sorted(line for line, _ in found) == [1, 2, 3, 4, 5, 6]
    assert kind_comparisons('if dp.kind == PARTICLES: pass\nmap_kind(sc.map.kind).build()\n'
                            'if f.get("kind") != "uav": pass\nif kind == "vector": pass\n'
                            ) == []


def test_no_map_kind_is_dispatched_by_name_outside_the_registry():
    mods = _modules()
    assert MAP_KIND_REGISTRY in mods
    bad = [(m, line, src) for m, p in sorted(mods.items()) if m != MAP_KIND_REGISTRY
           for line, src in kind_comparisons(p.read_text())]
    assert not bad, ("map kinds compared by name outside hmapsearch.config.mapkinds (ask "
                     f"map_kind(name) instead): {bad}")


def _top(mod: str) -> str:
    """The top-level module or package of the package that ``mod`` belongs to."""
    return ".".join(mod.split(".")[:2])


ARCHITECTURE = SRC.parents[1] / "docs" / "reference" / "architecture.md"


def stated_layers(page: str) -> list[list[str]]:
    """The layers of the architecture page's first block, top first: the module and package
    names each line gives before its description (``grid.py``, ``density/``)."""
    block = page.split("# Architecture", 1)[1].split("```", 2)[1]
    layers = []
    for line in block.splitlines():
        names = re.split(r"\s{2,}", line.strip(), maxsplit=1)[0].split() if line.strip() else []
        if names:
            layers.append(["hmapsearch" if n == "__init__.py" else
                           "hmapsearch." + n.removesuffix(".py").removesuffix("/")
                           for n in names])
    return layers


def test_the_architecture_page_states_the_layers_and_every_import_goes_up(graph):
    """Each top-level module and package in one line of the architecture page's layer list;
    each imports only from its own line and the lines above."""
    layers = stated_layers(ARCHITECTURE.read_text(encoding="utf-8"))
    where = {m: i for i, names in enumerate(layers) for m in names}
    listed = [m for names in layers for m in names]
    tops = {_top(m) for m in graph}
    assert sorted(listed) == sorted(set(listed)), "a module listed twice"
    assert tops == set(listed), (f"not in the architecture page's layers: "
                                 f"{sorted(tops - set(listed))}; "
                                 f"listed but absent: {sorted(set(listed) - tops)}")
    down = sorted({(_top(m), _top(t)) for m, imps in graph.items() for t, _ in imps
                   if _top(t) in where and where[_top(t)] > where[_top(m)]})
    assert not down, f"imports of a lower layer (module, imported): {down}"


def _is_njit(dec: ast.expr) -> bool:
    f = dec.func if isinstance(dec, ast.Call) else dec
    return getattr(f, "id", getattr(f, "attr", "")) in ("njit", "jit")


def test_no_compiled_function_takes_more_than_16_parameters():
    wide = []
    for p in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.FunctionDef) and any(_is_njit(d) for d in
                                                         node.decorator_list):
                n = len(node.args.args)
                if n > 16:
                    wide.append((p.name, node.name, n))
    assert not wide, f"compiled functions with more than 16 parameters: {wide}"


def test_modules_and_functions_stay_small():
    """Every module under 500 lines and every function under 80."""
    long_modules, long_functions = [], []
    for p in SRC.rglob("*.py"):
        text = p.read_text()
        if len(text.splitlines()) >= 500:
            long_modules.append((p.name, len(text.splitlines())))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n >= 80:
                    long_functions.append((p.name, node.name, n))
    assert not long_modules, f"modules of 500 lines or more: {long_modules}"
    assert not long_functions, f"functions of 80 lines or more: {long_functions}"


_OWNERS = ("hmapsearch.density", "hmapsearch.planners")


def kind_dispatches(path: Path) -> list[tuple[int, str]]:
    """``(line, source)`` of every comparison of a ``kind`` with a constant of the density or
    planner packages, or of the ``kind`` of a trial's density or planner bundle."""
    tree = ast.parse(path.read_text())
    names, modules, known = set(), set(), _modules()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and _in(node.module or "", _OWNERS):
            for a in node.names:
                (modules if f"{node.module}.{a.name}" in known else names).add(
                    a.asname or a.name)
        elif isinstance(node, ast.ImportFrom) and node.module == "hmapsearch":
            modules |= {a.asname or a.name for a in node.names if a.name in ("density",
                                                                           "planners")}

    def owned(e: ast.expr) -> bool:
        if isinstance(e, ast.Name):
            return e.id in names
        return isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and (
            e.value.id in modules)

    def bundle_kind(e: ast.expr) -> bool:
        return (isinstance(e, ast.Attribute) and e.attr == "kind"
                and isinstance(e.value, ast.Attribute) and e.value.attr in ("density",
                                                                            "planner"))

    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            is_kind = [(isinstance(s, ast.Name) and s.id == "kind")
                       or (isinstance(s, ast.Attribute) and s.attr == "kind") for s in sides]
            if any(bundle_kind(s) for s in sides) or (any(is_kind) and any(
                    owned(s) for s, k in zip(sides, is_kind, strict=True) if not k)):
                out.append((node.lineno, ast.unparse(node)))
    return out


def test_no_kind_dispatch_on_density_models_or_planners_outside_their_packages():
    """A density model brings its stepper and a compiled planner its kernel: nothing outside
    their packages picks one by comparing kinds."""
    found = {name: hits for name, p in _modules().items() if not _in(name, _OWNERS)
             and (hits := kind_dispatches(p))}
    assert not found, f"kind dispatches outside the density and planner packages: {found}"


def test_the_package_keeps_at_most_eight_top_level_modules():
    """Modules are grouped into packages by role; the top level keeps the model's parts."""
    tops = sorted(p.name for p in SRC.glob("*.py"))
    assert len(tops) <= 8, f"{len(tops)} top-level modules (at most 8): {tops}"
