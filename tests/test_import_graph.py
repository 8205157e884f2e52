"""willans_core's import graph: acyclic, and no module uses another module's ``_private`` names.

Every import counts, also one inside a function (a "lazy" import hides a cycle, it does not
remove it). The graph's nodes are the modules of the package (``__init__`` included); an edge
``a -> b`` means ``a`` imports ``b`` (``from . import x`` is an edge to ``x`` when ``x`` is a
module, else to ``__init__``).
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
CORE_DIR = REPO_ROOT / "willans_core"
PACKAGE = "willans_core"


def _module_name(path: Path) -> str:
    return path.relative_to(CORE_DIR).with_suffix("").as_posix().replace("/", ".")


def _target(node: ast.ImportFrom, modules: set[str]) -> str | None:
    """The package module an ``from ... import`` reads from, or None when it is outside the package."""
    if node.level == 0:
        if node.module == PACKAGE:
            return "__init__"
        if node.module and node.module.startswith(PACKAGE + "."):
            return node.module[len(PACKAGE) + 1 :]
        return None
    if node.level == 1:
        return node.module or "__init__"
    return None  # no sub-packages: a deeper relative import would leave the package


def module_imports(source: str, modules: set[str]) -> tuple[set[str], list[str]]:
    """(modules of the package imported by ``source``, descriptions of ``_private`` names it takes from them)."""
    edges: set[str] = set()
    private: list[str] = []
    module_aliases: dict[str, str] = {}
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = _target(node, modules)
            if target is None:
                continue
            for alias in node.names:
                if target == "__init__" and alias.name in modules:
                    edges.add(alias.name)  # ``from . import fitting``: the module itself
                    module_aliases[alias.asname or alias.name] = alias.name
                    continue
                edges.add(target)
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    private.append(f"line {node.lineno}: from {target} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith(PACKAGE + "."):
                    name = alias.name[len(PACKAGE) + 1 :]
                    edges.add(name)
                    if alias.asname:
                        module_aliases[alias.asname] = name
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in module_aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            private.append(f"line {node.lineno}: {module_aliases[node.value.id]}.{node.attr}")
    return edges, private


def import_graph() -> tuple[dict[str, set[str]], dict[str, list[str]]]:
    paths = sorted(CORE_DIR.rglob("*.py"))
    modules = {_module_name(p) for p in paths}
    graph, private = {}, {}
    for path in paths:
        name = _module_name(path)
        edges, bad = module_imports(path.read_text(encoding="utf-8"), modules)
        graph[name] = {e for e in edges if e != name}
        if bad:
            private[name] = bad
    return graph, private


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path ``[a, b, ..., a]``, or None when the graph is acyclic."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_graph_is_read():
    graph, _ = import_graph()
    # Guards the walk: known edges must be there, or the acyclic test would pass vacuously.
    assert {"vehicles", "catalogue"} <= graph["search"]
    assert {"catalogue", "fitting", "search"} <= graph["fleet"]
    assert "catalogue" in graph["__init__"]


def test_the_willans_core_import_graph_is_acyclic():
    graph, _ = import_graph()
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_vehicles_does_not_import_the_catalogue():
    # The catalogue registers itself as a source of load_vehicle instead: the thesis data know nothing of the catalogue.
    graph, _ = import_graph()
    assert "catalogue" not in graph["vehicles"]


def test_no_module_imports_another_modules_private_names():
    _, private = import_graph()
    assert private == {}


def test_the_checks_catch_what_they_are_for():
    # A cycle hidden in a lazy import, and private names taken by import and by attribute.
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    modules = {"fitting", "vehicles", "__init__"}
    source = "def f():\n    from .fitting import _ME_STEP, EXACT\n    from . import vehicles\n    return vehicles._x\n"
    edges, private = module_imports(source, modules)
    assert edges == {"fitting", "vehicles"}
    assert private == ["line 2: from fitting import _ME_STEP", "line 4: vehicles._x"]
