"""Append each subpackage's modules and imports to ``design/layers.md``.

Read from the source with ``ast`` when the site is built (imports inside functions
count, as lazy imports are arrows too), so the page shows the tree as it is: a module
added, moved or split, or a new import between subpackages, shows on the next build.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ("perception", "grounding", "glide_plan")
PAGE = "design/layers.md"
#: The import order inside each layer, bottom first (design/layers.md); a subpackage
#: not listed here follows, alphabetically, so a new one still shows.
ORDER = {
    "perception": ("errors", "io", "geometry", "fixations", "recordings", "gaze3d", "appearance"),
    "grounding": (
        "errors",
        "model",
        "segmentation",
        "posterior",
        "priors",
        "methods",
        "demos",
        "report",
    ),
    "glide_plan": (
        "pddl",
        "planning",
        "task",
        "execution",
        "learning",
        "jobs",
        "export",
        "cli",
    ),
}


def module_name(path: Path) -> str:
    """``perception/io/files.py`` -> ``perception.io.files`` (a package: its folder)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def unit(name: str) -> str:
    """The subpackage a module belongs to (``perception.io``), or a layer's own module.

    A module at a layer's top (``perception.errors``) is a unit of its own, and so is
    the layer's ``__init__`` (``perception``).
    """
    parts = name.split(".")
    return ".".join(parts[:2])


def rank(name: str) -> tuple[int, str]:
    """Where a unit stands in its layer's import order (the layer's own ``__init__`` last)."""
    layer, _, sub = name.partition(".")
    order = ORDER.get(layer, ())
    if not sub:
        return (len(order) + 1, "")
    return (order.index(sub), "") if sub in order else (len(order), sub)


def imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (the longest known prefix of each name)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            for k in range(len(parts), 0, -1):
                if ".".join(parts[:k]) in modules:
                    found.add(".".join(parts[:k]))
                    break
    return found


def summary(path: Path) -> str:
    """The first line of a module's docstring, safe in a table cell."""
    doc = (ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or "").strip()
    line = doc.splitlines()[0] if doc else ""
    return line.replace("|", "/").replace("<", "&lt;")


sources = {module_name(p): p for layer in LAYERS for p in sorted((ROOT / layer).rglob("*.py"))}
arrows: dict[str, set[str]] = defaultdict(set)
members: dict[str, list[str]] = defaultdict(list)
for name, path in sources.items():
    members[unit(name)].append(name)
    for dst in imports(path, set(sources)):
        if unit(dst) != unit(name) and not name.startswith(dst + "."):
            arrows[unit(name)].add(unit(dst))

with mkdocs_gen_files.open(PAGE, "a") as page:
    page.write(
        "\n## The tree as it is\n\n"
        "Generated from the source when this site is built: each subpackage's modules "
        "(with the first line of their docstrings) and the other subpackages it imports. "
        "Every module has its own page in the [Python API reference]"
        "(../reference/api/index.md).\n"
    )
    for layer in LAYERS:
        page.write(f"\n### `{layer}`\n\n| subpackage | imports | modules |\n|---|---|---|\n")
        units = sorted((u for u in members if u.split(".")[0] == layer), key=rank)
        for u in units:
            deps = ", ".join(f"`{d}`" for d in sorted(arrows[u])) or "-"
            mods = "<br>".join(
                f"`{m.rsplit('.', 1)[-1]}`: {summary(sources[m])}" for m in members[u] if m != u
            )
            page.write(f"| `{u}` | {deps} | {mods or summary(sources[u])} |\n")
