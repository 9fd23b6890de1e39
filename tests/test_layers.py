"""The shape of the package tree: layers, import circles, folder sizes, names.

Every import of the three layers is read with ``ast`` (imports inside functions too, so
a lazy import counts as an arrow like any other):

* the layers import one way: ``perception`` <- ``grounding`` <- ``glide_plan``;
* inside a layer, each part imports only the parts before it in :data:`ORDER`;
* no two modules import each other in a loop;
* no folder holds more than 16 modules, and no two modules share a name (each layer's
  ``errors.py`` aside);
* every package says in its docstring what lives there;
* ``pyproject.toml`` ships every package of the tree.
"""

from __future__ import annotations

import ast
import tomllib
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("perception", "grounding", "glide_plan")
MAX_MODULES_PER_FOLDER = 16
#: Each layer's parts (its modules and subpackages) from the bottom up: a part may
#: import the parts before it, never one after it.
ORDER = {
    "perception": (
        "errors", "io", "geometry", "fixations", "recordings", "gaze3d", "appearance",
    ),
    "grounding": (
        "errors", "model", "segmentation", "posterior", "priors", "methods", "demos", "report",
    ),
    "glide_plan": (
        "errors", "pddl", "planning", "task", "execution", "learning", "jobs", "export", "cli",
        "__main__",
    ),
}  # fmt: skip


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources() -> dict[str, Path]:
    return {
        _module_name(path): path
        for layer in LAYERS
        for path in sorted((ROOT / layer).rglob("*.py"))
    }


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (the longest known prefix of each name)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        for name in names:
            parts = name.split(".")
            for k in range(len(parts), 0, -1):
                candidate = ".".join(parts[:k])
                if candidate in modules:
                    found.add(candidate)
                    break
    return found


def _graph() -> dict[str, set[str]]:
    sources = _sources()
    modules = set(sources)
    graph = {name: _imports(path, modules) - {name} for name, path in sources.items()}
    # a package's __init__ is imported on the way to any of its modules: not an arrow
    # that makes a circle by itself
    return {
        name: {dst for dst in deps if not name.startswith(dst + ".")}
        for name, deps in graph.items()
    }


def test_layers_import_one_way() -> None:
    rank = {layer: i for i, layer in enumerate(LAYERS)}
    upward = [
        f"{src} -> {dst}"
        for src, deps in _graph().items()
        for dst in deps
        if rank[dst.split(".")[0]] > rank[src.split(".")[0]]
    ]
    assert upward == []


def test_parts_import_down_their_layer_order() -> None:
    upward = []
    for src, deps in _graph().items():
        layer, *rest = src.split(".")
        for dst in deps:
            dst_layer, *dst_rest = dst.split(".")
            if dst_layer != layer or not rest or not dst_rest or rest[0] == dst_rest[0]:
                continue
            rank = ORDER[layer]
            if rank.index(dst_rest[0]) > rank.index(rest[0]):
                upward.append(f"{src} -> {dst}")
    assert upward == []


def test_every_part_is_in_the_order() -> None:
    parts = {
        (layer, path.relative_to(ROOT / layer).parts[0].removesuffix(".py"))
        for layer in LAYERS
        for path in (ROOT / layer).rglob("*.py")
        if path.relative_to(ROOT / layer).parts[0] != "__init__.py"
    }
    assert sorted(p for p in parts if p[1] not in ORDER[p[0]]) == []


def test_no_import_circle() -> None:
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(node: str) -> None:  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    assert circles == []


def test_folders_are_small_and_names_unique() -> None:
    per_folder: dict[Path, int] = defaultdict(int)
    by_name: dict[str, list[str]] = defaultdict(list)
    for name, path in _sources().items():
        if path.name == "__init__.py":
            continue
        per_folder[path.parent.relative_to(ROOT)] += 1
        if path.name not in {"errors.py", "__main__.py"}:
            by_name[path.stem].append(name)
    crowded = {str(k): v for k, v in per_folder.items() if v > MAX_MODULES_PER_FOLDER}
    shared = {stem: names for stem, names in by_name.items() if len(names) > 1}
    assert crowded == {}
    assert shared == {}


@pytest.mark.parametrize("layer", LAYERS)
def test_every_package_says_what_lives_there(layer: str) -> None:
    missing = []
    for init in sorted((ROOT / layer).rglob("__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8")))
        if not doc or len(doc.split()) < 8:
            missing.append(str(init.relative_to(ROOT)))
    assert missing == []


def test_pyproject_ships_every_package() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(config["tool"]["setuptools"]["packages"])
    tree = {_module_name(init) for layer in LAYERS for init in (ROOT / layer).rglob("__init__.py")}
    assert tree - listed == set()
    assert {p for p in listed - tree if not p.startswith("glide_plan.data.")} == set()
