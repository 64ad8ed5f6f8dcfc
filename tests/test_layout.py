"""The package's layers import only downward (README, "Architecture"; docs/development.md, "Layout rules").

robot → dynamics → references → control → sim → env → config → everything else: a
module may import from its own layer and the ones before it, never from a later one.
``tsloco/defaults.py`` (the paper's numbers from conf/) and ``tsloco/resolvers.py`` (the
recipes' arithmetic in conf/) are leaves every layer may use;
``env/gym_env.py`` is the Gymnasium entry point and composes through ``config``.
"""

from __future__ import annotations

import ast
import pathlib

ORDER = ("robot", "dynamics", "references", "control", "sim", "env", "config")
LEAVES = {"defaults", "jit", "resolvers"}
ENTRY_POINTS = {"tsloco/env/gym_env.py": {"config"}}
PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "tsloco"


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "tsloco" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in ORDER or parts[1] in LEAVES else "top"


def _imports(path: pathlib.Path):
    for node in ast.walk(ast.parse(path.read_text())):  # lazy imports inside functions too
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names)


def test_no_import_runs_upward():
    rank = {name: i for i, name in enumerate(ORDER)}
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).as_posix()
        me = _layer(".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts))
        if me not in rank:
            continue
        allowed = ENTRY_POINTS.get(rel, set())
        for module in _imports(path):
            target = _layer(module)
            if target is None or target in LEAVES or target in allowed:
                continue
            if target == "top" or rank[target] > rank[me]:
                upward.append(f"{rel} imports {module}")
    assert not upward, "imports against the layer order:\n" + "\n".join(upward)


def test_every_layer_exists():
    for name in ORDER:
        assert (PACKAGE / name).is_dir() or (PACKAGE / f"{name}.py").is_file(), name


def _module_graph() -> dict[str, set[str]]:
    """{tsloco module: the tsloco modules it imports} (lazy imports inside functions too);
    a package stands for its ``__init__``, ``from pkg import name`` for ``pkg.name`` when that is a module."""
    modules = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
               for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    deps.add(sub if sub in modules else node.module)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def test_no_import_cycles():
    """No module imports, directly or through others, a module that imports it back
    (a package's ``__init__`` re-exporting its own submodules excepted)."""
    graph = _module_graph()
    cycles = []

    def reach(start):
        seen, todo = set(), [start]
        while todo:
            for d in graph[todo.pop()]:
                if d not in seen:
                    seen.add(d)
                    todo.append(d)
        return seen

    for name, deps in sorted(graph.items()):
        for d in sorted(deps):
            if d.startswith(name + ".") or name.startswith(d + "."):
                continue  # a package and its own submodules
            if name in reach(d):
                cycles.append(f"{name} -> {d} -> ... -> {name}")
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_eval_and_export_do_not_reach_into_training():
    """Provenance (:mod:`tsloco.provenance`) and opening runs (:mod:`tsloco.runs`) sit below
    training; evaluation and export read runs without importing the training side."""
    graph = _module_graph()
    readers = [m for m in graph if m == "tsloco.export" or m.startswith("tsloco.eval")]
    assert readers
    bad = [f"{m} imports {d}" for m in readers for d in sorted(graph[m]) if d.startswith("tsloco.training")]
    assert not bad, "\n".join(bad)
