"""Write one API reference page per module of the three layers, and their navigation.

Every ``*.py`` of ``perception``, ``grounding`` and ``glide_plan`` (bottom layer first)
gets a page ``reference/api/<package path>.md`` holding a mkdocstrings directive; a
package's ``__init__`` becomes its folder's ``index.md``. A module added or split later
gets its page on the next build. ``reference/api/SUMMARY.md`` is the section's
navigation (mkdocs-literate-nav).
"""

from __future__ import annotations

import ast
from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
#: The layers, bottom first: the order of the navigation.
LAYERS = ("perception", "grounding", "glide_plan")
OUT = Path("reference", "api")


def first_line(path: Path) -> str:
    """The first line of a module's docstring (empty without one)."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


nav = mkdocs_gen_files.Nav()
rows = []
for layer in LAYERS:
    for path in sorted((ROOT / layer).rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = rel.parts
        if parts[-1] == "__main__" or any(p.startswith("_") for p in parts[:-1]):
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
            doc = Path(*parts, "index.md")
        elif parts[-1].startswith("_"):
            continue
        else:
            doc = rel.with_suffix(".md")
        name = ".".join(parts)
        nav[parts] = doc.as_posix()
        with mkdocs_gen_files.open(OUT / doc, "w") as page:
            page.write(f"::: {name}\n")
        if path.name == "__init__.py":
            rows.append((name, doc.as_posix(), first_line(path)))

with mkdocs_gen_files.open(OUT / "index.md", "w") as page:
    page.write(
        "# Python API\n\n"
        "One page per module, generated from the docstrings when the site is built. "
        "The layers come bottom first: `perception` <- `grounding` <- `glide_plan`; "
        "see [Layers and import order](../../design/layers.md). The names a notebook "
        "needs are re-exported by `glide_plan` itself "
        "(see [the Python API guide](../../guide/python-api.md)).\n\n"
        "| package | what it holds |\n|---|---|\n"
    )
    for name, doc, line in rows:
        page.write(f"| [`{name}`]({doc}) | {line.replace('|', '/')} |\n")

with mkdocs_gen_files.open(OUT / "SUMMARY.md", "w") as summary:
    summary.write("* [Overview](index.md)\n")
    summary.writelines(nav.build_literate_nav())
