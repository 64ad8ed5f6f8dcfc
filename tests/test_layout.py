"""The package's layers import only downward (README, "Architecture").

robot → dynamics → references → control → sim → env → config → everything else: a
module may import from its own layer and the ones before it, never from a later one.
``tsloco/defaults.py`` (the paper's numbers from conf/) is a leaf every layer may use;
``env/gym_env.py`` is the Gymnasium entry point and composes through ``config``.
"""

from __future__ import annotations

import ast
import pathlib

ORDER = ("robot", "dynamics", "references", "control", "sim", "env", "config")
LEAVES = {"defaults"}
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
