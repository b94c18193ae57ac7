"""The package is layered and data flows one way.

Every ``import`` statement of every module (read from the source's syntax tree,
so imports inside functions count too) goes to a module of the same layer or
of a layer below it, and no chain of imports comes back to where it started.

The layers, lowest first:

- foundation: the package itself, errors, units, bundled files;
- files and schemas (``io``): YAML with line numbers, the file schemas, the
  cycle, cost and results files, writing outputs;
- components: the physical models;
- model graph (``graph``): components joined by shafts, kinematics per mode;
- simulation: the core's contracts, the time loop, charge sustaining, the
  registered powertrains and the physics they run;
- strategies: energy management, each owning its file schema and its rules;
- loader: vehicle files (and the model files they name) built into
  components, the model graph and its strategy;
- analyses: summaries, performance, comparison, cost, the reproduction;
- figures;
- reports: the paper's reproduction, built from analyses and figures;
- the Python API (``api``): what the command line does, as functions;
- command line (``cli``), on top of the API.

The package itself (foundation) forwards the API's names to ``hesbus_cli.api`` on
first use, by ``importlib`` in its ``__getattr__`` (not an import statement: the
package is imported by every layer, so an edge to the top would close a circle).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "hesbus_cli"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

LAYERS = [
    ("foundation", ["hesbus_cli", "hesbus_cli.errors", "hesbus_cli.units", "hesbus_cli.bundled",
                    "hesbus_cli.__main__"]),
    ("files and schemas", ["hesbus_cli.io"]),
    ("components", ["hesbus_cli.components"]),
    ("model graph", ["hesbus_cli.graph"]),
    ("simulation", ["hesbus_cli.simulation"]),
    ("strategies", ["hesbus_cli.strategies"]),
    ("loader", ["hesbus_cli.loader"]),
    ("analyses", ["hesbus_cli.analyses"]),
    ("figures", ["hesbus_cli.figures"]),
    ("reports", ["hesbus_cli.reports"]),
    ("api", ["hesbus_cli.api"]),
    ("command line", ["hesbus_cli.cli"]),
]
# __main__ starts the command line: the one module allowed to import the top layer
ENTRY_POINTS = {"hesbus_cli.__main__"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def imports_of(name: str, path: Path, known: set) -> set:
    """The package modules that ``name`` imports (``from a import b`` counts as
    ``a.b`` where that is a module, else as ``a``)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == PACKAGE}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            if base.split(".")[0] != PACKAGE:
                continue
            for a in node.names:
                sub = f"{base}.{a.name}"
                out.add(sub if sub in known else base)
    return out


def layer_of(name: str) -> int:
    best, rank = None, -1
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (name == p or name.startswith(p + ".")) and len(p) > rank:
                best, rank = i, len(p)
    assert best is not None, f"{name} is in no layer: add it to LAYERS"
    return best


def graph() -> dict:
    mods = modules()
    known = set(mods)
    return {name: imports_of(name, path, known) for name, path in mods.items()}


def test_every_module_has_a_layer():
    for name in modules():
        layer_of(name)


def test_no_module_imports_from_a_layer_above_it():
    bad = []
    for name, deps in graph().items():
        if name in ENTRY_POINTS:
            continue
        for dep in deps:
            if layer_of(dep) > layer_of(name):
                bad.append(f"{name} ({LAYERS[layer_of(name)][0]}) imports {dep} ({LAYERS[layer_of(dep)][0]})")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_no_import_circle():
    g = graph()
    state: dict = {}
    stack: list = []
    circles = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(g.get(n, ())):
            if d == n:
                continue
            if state.get(d) == 1:
                circles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif state.get(d) is None:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in sorted(g):
        if state.get(n) is None:
            visit(n)
    assert not circles, "import circles:\n" + "\n".join(circles)


def test_no_private_name_imported_from_another_module():
    """A module uses another's public names only (``from x import _y`` is a private reach-in)."""
    bad = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(PACKAGE):
                bad += [f"{name}: from {node.module} import {a.name}" for a in node.names
                        if a.name.startswith("_") and not a.name.startswith("__")]
    assert not bad, "\n".join(bad)


def test_the_checker_finds_a_circle_and_an_upward_import(tmp_path):
    """The walk itself can fail: a made-up pair of modules importing each other, one upward."""
    pkg = tmp_path / PACKAGE
    (pkg / "io").mkdir(parents=True)
    (pkg / "cli").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "io" / "__init__.py").write_text("")
    (pkg / "cli" / "__init__.py").write_text("")
    (pkg / "io" / "a.py").write_text("def f():\n    from hesbus_cli.cli import b\n")
    (pkg / "cli" / "b.py").write_text("from hesbus_cli.io.a import f\n")
    global ROOT
    saved = ROOT
    ROOT = pkg
    try:
        g = graph()
        assert "hesbus_cli.cli.b" in g["hesbus_cli.io.a"] and "hesbus_cli.io.a" in g["hesbus_cli.cli.b"]
        assert layer_of("hesbus_cli.cli.b") > layer_of("hesbus_cli.io.a")
    finally:
        ROOT = saved


def test_the_package_forwards_the_api_lazily_and_nothing_else():
    """``hesbus_cli/__init__.py`` imports no module of the package, and its forwarded
    names are exactly the API module's public names."""
    import hesbus_cli
    from hesbus_cli import api

    assert imports_of(PACKAGE, ROOT / "__init__.py", set(modules())) == set()
    assert set(hesbus_cli.API) == set(api.__all__)
    assert all(getattr(hesbus_cli, n) is getattr(api, n) for n in hesbus_cli.API)
