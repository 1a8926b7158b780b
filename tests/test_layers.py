"""The package's import graph: layers that only import downwards, and no import circles.

The graph is built from the syntax trees of ``portdock/**/*.py``: every ``import`` and
``from ... import``, at module level or inside a function (a lazy import is still a
dependency). Each module sits in one layer of :data:`LAYERS`; a module may import its own
layer and the layers under it, never one above. No circle may run through the modules, nor
through the folders taken whole (``portdock.learn`` as one node, ``portdock.voyages`` as
another).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "portdock"

#: The layers, bottom first: a module name, or a package with everything under it.
LAYERS = (
    ("files, provenance, threads, validate: used everywhere, importing nothing from the package",
     ("portdock.files", "portdock.provenance", "portdock.threads", "portdock.validate")),
    ("the world: the port, its wind, expansion, model and env", ("portdock.world",)),
    ("the exact planner and scorer", ("portdock.exact",)),
    ("the learners, their training entry point and its files", ("portdock.learn",)),
    ("what uses trained policies: routes, statistics, voyages, figures",
     ("portdock.route", "portdock.stats", "portdock.voyages", "portdock.plotting")),
    ("results files and the runs that write them", ("portdock.results", "portdock.pbt_ray")),
    ("the experiment", ("portdock.experiment",)),
    ("the command line", ("portdock.cli", "portdock.__main__")),
    ("the package's front door", ("portdock",)),
)


def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file (a package is its ``__init__.py``)."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def imports(name: str, path: Path, known) -> set[str]:
    """The package's modules that ``name`` imports (at any depth of its syntax tree)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            # ``from X import y``: the module X.y where there is one, else X itself
            targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in known else source for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in known and t != name)
    return found


def graph() -> dict[str, set[str]]:
    """The package's import graph: module -> the modules it imports."""
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def layer_of(name: str) -> int:
    """The index in :data:`LAYERS` of the module ``name`` (the most specific entry that holds it)."""
    best = None
    for i, (_, members) in enumerate(LAYERS):
        for member in members:
            if name == member or name.startswith(member + "."):
                if best is None or len(member) > best[1]:
                    best = (i, len(member))
    assert best is not None, f"{name} is in no layer of tests/test_layers.py; add it where it belongs"
    return best[0]


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_graph_sees_module_and_function_level_imports():
    g = graph()
    assert "portdock.files" in g["portdock.learn.checkpoint"]  # module level
    assert "portdock.learn.improved" in g["portdock.voyages"]  # inside a function
    assert "portdock.cli" in g["portdock.__main__"]


def test_every_import_goes_down_the_layers():
    upward = [f"{a} (layer {layer_of(a)}) imports {b} (layer {layer_of(b)}: {LAYERS[layer_of(b)][0]})"
              for a, targets in sorted(graph().items()) for b in sorted(targets) if layer_of(b) > layer_of(a)]
    assert upward == [], "\n".join(upward)


def test_the_bottom_layer_imports_nothing_from_the_package():
    g = graph()
    bottom = [name for name in g if layer_of(name) == 0]
    assert sorted(bottom) == ["portdock.files", "portdock.provenance", "portdock.threads", "portdock.validate"]
    assert {name: g[name] for name in bottom if g[name] - set(bottom)} == {}


def test_no_import_circles_between_modules_or_between_folders():
    g = graph()
    assert circles(g) == []

    def folder(name: str) -> str:  # portdock.learn.dqn -> portdock.learn; portdock.voyages stays
        return ".".join(name.split(".")[:2])

    folders: dict[str, set[str]] = {}
    for a, targets in g.items():
        if a == "portdock":
            continue  # the front door imports from every folder by design; nothing imports it
        folders.setdefault(folder(a), set()).update(folder(b) for b in targets if folder(b) != folder(a))
    assert all("portdock" not in targets for targets in folders.values())
    assert circles(folders) == []


def test_the_top_level_stays_small():
    assert len(list(PACKAGE.glob("*.py"))) <= 10
