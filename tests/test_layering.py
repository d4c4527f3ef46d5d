"""The package's import graph: the library never imports ``agents``, no module imports
itself through others (no cycle), and every module imports only its own layer or lower ones
(:data:`LAYERS`; docs/architecture.md), counting the imports inside functions too.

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
    """Physics reads a scene's frozen specs; it imports neither ``yarn_env.scene`` nor a
    task (``yarn_env.piecing``, ``yarn_env.winding``), directly or through other modules."""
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

    bad = {m: sorted(w for w in reach(m) if w == "yarn_env.scene" or w.startswith(("yarn_env.scene.",
                                                                                    "yarn_env.piecing",
                                                                                    "yarn_env.winding")))
           for m in physics}
    assert not {m: w for m, w in bad.items() if w}


#: yarn_env's layers, lowest first: a module imports modules of its own layer or lower ones only.
#: A name is a module or a package (with all its modules); the root ``yarn_env`` is itself only.
LAYERS = (
    # shared by all: errors, the kernels' decorator and on-disk cache, the spec fields' parsers
    # (physics' terms and the bodies read their scene tables with them), Ctrl-C, safe writes,
    # optional extras and the Ray worker pool
    ("base", ("yarn_env.errors", "yarn_env.jit", "yarn_env.kernel_cache", "yarn_env.scene_fields",
              "yarn_env.interrupt", "yarn_env.safe_write", "yarn_env.extras", "yarn_env.parallel")),
    # the model: elements, terms, contact geometry of the bodies, banded and block LU algebra
    ("physics", ("yarn_env.physics", "yarn_env.bodies", "yarn_env.linalg")),
    # the scene and its specs, presets, bundled scenes; the environment's registration (its
    # defaults are the [env] table's) and the package's root, which registers it
    ("scene", ("yarn_env.scene", "yarn_env.envs_registration", "yarn_env")),
    # the integrators (the static solver takes a scene)
    ("solvers", ("yarn_env.solvers",)),
    # simulate, validity, the kernel warm-up, the compile clock, the advance pool
    ("runtime", ("yarn_env.runtime",)),
    # the tasks: piecing (task, contact with the hook, env, vector env, randomization, frames,
    # render) and winding (its measure, env and frames; it draws its scenes with piecing's
    # randomization)
    ("piecing", ("yarn_env.piecing", "yarn_env.winding")),
    # everything with predict(): schedules, schedule actions, residual base, abort gate, the NumPy
    # policy, episodes, rollouts, planning
    ("policies", ("yarn_env.policies",)),
    # yarn-env train / evaluate (stable-baselines3 and torch, imported where they are used)
    ("training", ("yarn_env.training",)),
    # the CLI, plots, replay, soak, yarn-env warmup, the benchmarks: nothing but the tools and
    # `python -m yarn_env` imports them
    ("tools", ("yarn_env.tools",)),
    ("main", ("yarn_env.__main__",)),
)

#: imports against the layers, each with its reason
UPWARD = {
    # the background warm-up compiles the hook contact's kernels beside the physics' ones
    ("yarn_env.runtime.warmup", "yarn_env.piecing.contact_kernels"),
}

#: old module paths of moved modules, kept as aliases (``sys.modules[__name__] = the module``):
#: users import them; the library imports the new paths
ALIASES = {
    "yarn_env.bench": "yarn_env.tools.bench", "yarn_env.bundled": "yarn_env.scene.bundled",
    "yarn_env.cli": "yarn_env.tools.cli", "yarn_env.compile_clock": "yarn_env.runtime.compile_clock",
    "yarn_env.episodes": "yarn_env.policies.episodes", "yarn_env.planning": "yarn_env.policies.planning",
    "yarn_env.plots": "yarn_env.tools.plots", "yarn_env.policy": "yarn_env.policies.policy",
    "yarn_env.precompile": "yarn_env.tools.precompile", "yarn_env.presets": "yarn_env.scene.presets",
    "yarn_env.simulate": "yarn_env.runtime.simulate", "yarn_env.soak": "yarn_env.tools.soak",
    "yarn_env.task_spec": "yarn_env.scene.task_spec", "yarn_env.validity": "yarn_env.runtime.validity",
    "yarn_env.validity_kernels": "yarn_env.runtime.validity_kernels",
    "yarn_env.warmup": "yarn_env.runtime.warmup",
    "yarn_env.piecing.abort_gate": "yarn_env.policies.abort_gate",
    "yarn_env.piecing.advance_pool": "yarn_env.runtime.advance_pool",
    "yarn_env.piecing.hook": "yarn_env.bodies.hook", "yarn_env.piecing.hook_spec": "yarn_env.bodies.hook_spec",
    "yarn_env.piecing.replay": "yarn_env.tools.replay",
    "yarn_env.piecing.residual_base": "yarn_env.policies.residual_base",
    "yarn_env.piecing.schedule_action": "yarn_env.policies.schedule_action",
    "yarn_env.piecing.schedules": "yarn_env.policies.schedules",
}


def layer_of(module: str) -> int | None:
    """The index in :data:`LAYERS` of ``module``'s layer (None: in none)."""
    for i, (_, names) in enumerate(LAYERS):
        for name in names:
            if module == name or (name != "yarn_env" and module.startswith(name + ".")):
                return i
    return None


def test_every_module_has_a_layer_or_is_an_alias():
    graph = import_graph()
    assert {m for m in graph if m.startswith("yarn_env") and m not in ALIASES
            and layer_of(m) is None} == set()
    assert layer_of("yarn_env.physics.terms.drag") == 1 and layer_of("yarn_env.tools.bench.core") == 8


def test_every_import_goes_down_the_layers():
    graph = import_graph()
    up = {(m, w) for m, edges in graph.items() if m.startswith("yarn_env") and m not in ALIASES
          for w in edges if w.startswith("yarn_env") and w not in ALIASES
          and layer_of(w) > layer_of(m)}
    assert up == UPWARD, [f"{m} ({LAYERS[layer_of(m)][0]}) imports {w} ({LAYERS[layer_of(w)][0]})"
                          for m, w in sorted(up - UPWARD)]


def test_the_library_imports_moved_modules_by_their_new_paths():
    """An old path is an alias module only, one object with the moved module; no module of the
    library or of ``agents`` imports it."""
    import importlib
    graph = import_graph()
    assert set(ALIASES) <= set(graph)
    for old, new in ALIASES.items():
        assert importlib.import_module(old) is importlib.import_module(new), old
    for sub in ("accuracy", "core", "effects", "speed"):
        assert (importlib.import_module(f"yarn_env.bench.{sub}")
                is importlib.import_module(f"yarn_env.tools.bench.{sub}"))
    assert {(m, w) for m, edges in graph.items() if m not in ALIASES
            for w in edges if w in ALIASES} == set()
