"""The import graph of tsto_mdo has no cycle and no import that runs up the layers (docs/architecture.md).

Every ``import`` of a tsto_mdo module is read from the source with ``ast``, the ones
inside functions (lazy imports) included: a lazy import hides a circle from Python's
import machinery but not from the reader, who still has two modules that each need the
other. Layers, from the top: cli -> drivers and uq -> reporting -> groups -> components ->
trajectory -> aero -> physics / environment -> the package's base modules (case,
constants, outdir, data, optimizer_drivers, names). A module may import its own layer or any
lower one.

An import may be exempted by a comment ``# import-graph: <reason>`` on the line above it;
none is (trajectory/upper_stage.py imports the optional Dymos reference lazily, and
upper_stage_dymos.py builds on upper_stage_flight.py, not on it: no circle).
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tsto_mdo"
EXEMPT = "# import-graph:"

# layer of each sub-package (or top-level module) of tsto_mdo: higher imports lower
LAYERS = {
    "cli": 9, "drivers": 8, "uq": 8, "reporting": 7, "groups": 6, "components": 5, "trajectory": 4,
    "aero": 3, "physics": 2, "environment": 2,
    "case": 1, "registry": 1, "names": 1, "constants": 1, "outdir": 1, "data": 1, "optimizer_drivers": 1, "__init__": 1,
}


def _modules() -> dict[str, tuple[Path, bool]]:
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return mods


def import_edges() -> list[tuple[str, str, int]]:
    """(importing module, imported module, line) of every tsto_mdo import, lazy ones too."""
    mods = _modules()
    edges = []
    for name, (path, is_pkg) in mods.items():
        source = path.read_text()
        lines = source.splitlines()
        package = name if is_pkg else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[:len(package.split(".")) - node.level + 1]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                # `from . import x` imports the module x when there is one
                targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in mods else module
                           for a in node.names]
            else:
                continue
            if node.lineno >= 2 and EXEMPT in lines[node.lineno - 2]:
                continue
            for target in targets:
                while target and target not in mods:  # `import tsto_mdo.a.b` of a package
                    target = target.rpartition(".")[0]
                if target and target.startswith("tsto_mdo") and target != name:
                    edges.append((name, target, node.lineno))
    return edges


def cycles(edges) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph: dict[str, set[str]] = {}
    for a, b, _ in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else "__init__"]


def upward(edges) -> list[tuple[str, str, int]]:
    return [(a, b, line) for a, b, line in edges if _layer(b) > _layer(a)]


def test_the_reader_sees_the_imports():
    edges = import_edges()
    # a lazy import (inside a function of cli) and a relative import of a sibling sub-package
    assert any(a == "tsto_mdo.cli" and b == "tsto_mdo.drivers.doe" for a, b, _ in edges)
    assert any(a == "tsto_mdo.groups.mission" and b == "tsto_mdo.components.first_stage_trajectory"
               for a, b, _ in edges)
    # the cycle finder finds a planted cycle
    assert cycles([("a", "b", 1), ("b", "c", 1), ("c", "a", 1), ("c", "d", 1)]) == [["a", "b", "c"]]


def test_every_module_has_a_layer():
    unknown = {m for m in _modules() if (m.split(".")[1] if "." in m else "__init__") not in LAYERS}
    assert not unknown, f"add these to LAYERS: {sorted(unknown)}"


def test_no_exemption_in_the_package():
    exempted = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py") if EXEMPT in p.read_text()]
    assert not exempted, f"import-graph exemptions left: {exempted}"


def test_no_import_cycle():
    found = cycles(import_edges())
    assert not found, "import cycles between tsto_mdo modules:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_no_upward_import():
    found = upward(import_edges())
    assert not found, "imports that run up the layers:\n" + "\n".join(f"{a} -> {b} (line {n})" for a, b, n in found)
