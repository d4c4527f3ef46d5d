"""The package's import graph: the library never imports ``agents``, and no module imports
itself through others (no cycle, counting the imports inside functions too).

The graph is read from the source (``ast``): an edge ``a -> b`` for every ``import b`` or
``from b import x`` in ``a``, where ``from p import m`` of a submodule ``m`` is an edge to
``p.m``. A cycle is a strongly connected component of more than one module. Imports under
``if TYPE_CHECKING:`` (for annotations; they never run) are not edges.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("yarn_env", "agents")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _type_checking(node) -> bool:
    """Whether ``node`` is an ``if TYPE_CHECKING:`` block (imports for annotations only)."""
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
            and node.test.id == "TYPE_CHECKING")


def import_graph() -> dict[str, set[str]]:
    """``{module: modules it imports}`` over the modules of :data:`PACKAGES`."""
    known = modules()
    graph: dict[str, set[str]] = {}
    for name, path in known.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        tree = ast.parse(path.read_text(), str(path))
        typing_only = {id(n) for block in ast.walk(tree) if _type_checking(block)
                       for stmt in block.body for n in ast.walk(stmt)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[:len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod
                           for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in known:        # `import a.b.c` of a non-module tail
                    t = t.rpartition(".")[0]
                if t and t != name:
                    edges.add(t)
        graph[name] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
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


def test_the_graph_reader_finds_a_cycle():
    """The check can fail: a two-module cycle and a self-contained chain."""
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    graph = import_graph()
    assert "yarn_env.physics.fused" in graph["yarn_env.physics.terms.drag"]
    assert "yarn_env.training.episodes" in graph["yarn_env.training.parallel"]
    assert "yarn_env.training.parallel" in graph["agents.parallel"]


def test_the_library_never_imports_agents():
    graph = import_graph()
    bad = {m: sorted(e for e in edges if e.split(".")[0] == "agents")
           for m, edges in graph.items() if m.split(".")[0] == "yarn_env"}
    assert not {m: e for m, e in bad.items() if e}


def test_no_import_cycles():
    assert cycles(import_graph()) == []


def test_physics_never_imports_the_scene_module_or_the_task():
    """Physics reads a scene's frozen specs; it imports neither ``yarn_env.scene`` nor the
    task (``yarn_env.piecing``), directly or through other modules."""
    graph = import_graph()
    physics = [m for m in graph if m.startswith("yarn_env.physics")]
    assert physics

    def reach(start):
        seen, todo = set(), [start]
        while todo:
            for w in graph.get(todo.pop(), ()):
                if w not in seen:
                    seen.add(w)
                    todo.append(w)
        return seen

    bad = {m: sorted(w for w in reach(m) if w == "yarn_env.scene" or w.startswith("yarn_env.piecing"))
           for m in physics}
    assert not {m: w for m, w in bad.items() if w}
