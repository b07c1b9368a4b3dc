"""The shape of the package: layers, no import circles, no private imports, small kernels."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "hmapsearch"
# the model: knows no scenario file and no assembly
MODEL = ("hmapsearch.sim", "hmapsearch.density", "hmapsearch.planners", "hmapsearch.terrain",
         "hmapsearch.hmap", "hmapsearch.grid", "hmapsearch.searchmap", "hmapsearch.vehicle",
         "hmapsearch.target")
# the applications on top of everything
APPS = ("hmapsearch.cli", "hmapsearch.runner", "hmapsearch.demo", "hmapsearch.demo_geo",
        "hmapsearch.reproduce", "hmapsearch.experiment", "hmapsearch.checks", "hmapsearch.field",
        "hmapsearch.results", "hmapsearch.env", "hmapsearch.cloud_figure",
        "hmapsearch.cli_args", "hmapsearch.cli_results", "hmapsearch.particle_count")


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
            wrong = {t for t in targets if _in(t, ("hmapsearch.scenario", "hmapsearch.assemble"))}
            assert not wrong, f"{m} (model layer) imports {sorted(wrong)}"
    bridges = [m for m, imps in graph.items() if not _in(m, APPS)
               and any(_in(t, ("hmapsearch.scenario",)) for t, _ in imps)
               and any(_in(t, ("hmapsearch.sim", "hmapsearch.terrain")) for t, _ in imps)]
    assert bridges == ["hmapsearch.assemble"]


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
