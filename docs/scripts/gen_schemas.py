"""Write the JSON schema of every document GLIDE writes, and the model-parameter table.

The schemas come from ``glide schema NAME`` (the command line, so the page shows what
the command prints); the parameter table, appended to ``reference/parameters.md``,
walks the schema of ``params`` and adds the values of the model ``glide ground``
uses when no ``--params`` is given.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: name -> what the document is (the names ``glide schema`` accepts)
DOCUMENTS = {
    "grounded": "the grounded plan, written by `glide ground`",
    "targets": "robot pick/place targets, written by `glide execute --out`",
    "truth": "a demonstration's ground truth, `truth.json` of a demo folder",
    "scene": "the objects on the table, `scene.json` of a demo folder",
    "params": "the model parameters, written by `glide fit`, read by `--params`",
    "plans": "the plan list, written by `glide plans --json`",
    "appearances": "learnt appearances, `appearances.json` of `glide learn`'s folder",
}


def schema(name: str) -> dict[str, Any]:
    """What ``glide schema NAME`` prints, parsed."""
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", "schema", name],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    return json.loads(done.stdout)


def write_schemas() -> dict[str, Any]:
    """One page per document, and the section's index and navigation."""
    schemas = {}
    with mkdocs_gen_files.open("reference/schemas/SUMMARY.md", "w") as nav:
        nav.write("* [Overview](index.md)\n")
        for name in DOCUMENTS:
            nav.write(f"* [{name}]({name}.md)\n")
    with mkdocs_gen_files.open("reference/schemas/index.md", "w") as page:
        page.write(
            "# JSON schemas\n\n"
            "The JSON documents GLIDE writes, each with its schema as `glide schema NAME` "
            "prints it (generated when this site is built). What each field means: "
            "[File formats](../file-formats.md).\n\n| name | document |\n|---|---|\n"
        )
        for name, what in DOCUMENTS.items():
            page.write(f"| [`{name}`]({name}.md) | {what} |\n")
    for name, what in DOCUMENTS.items():
        schemas[name] = schema(name)
        with mkdocs_gen_files.open(f"reference/schemas/{name}.md", "w") as page:
            title = schemas[name].get("title", name)
            page.write(f"# `{name}`: {title}\n\n{what[0].upper()}{what[1:]}.\n\n")
            page.write(f"```bash\nglide schema {name}\n```\n\n")
            page.write("```json\n" + json.dumps(schemas[name], indent=2) + "\n```\n")
    return schemas


def _resolve(node: dict[str, Any], defs: dict[str, Any]) -> dict[str, Any]:
    """The object schema a property holds (through ``$ref`` and ``anyOf [..., null]``)."""
    if "$ref" in node:
        return dict(defs[node["$ref"].rsplit("/", 1)[1]])
    for option in node.get("anyOf", []):
        if "$ref" in option:
            return dict(defs[option["$ref"].rsplit("/", 1)[1]])
    return node


def _type(node: dict[str, Any]) -> str:
    options = node.get("anyOf", [node])
    kinds = []
    for option in options:
        if "$ref" in option:
            kinds.append("group")
        elif "enum" in option:
            kinds.append(" or ".join(json.dumps(v) for v in option["enum"]))
        elif "const" in option:
            kinds.append(json.dumps(option["const"]))
        elif option.get("type") == "array":
            kinds.append("array")
        elif "type" in option:
            kinds.append(option["type"])
    return ", ".join(kinds)


def _range(node: dict[str, Any]) -> str:
    for option in node.get("anyOf", [node]):
        lo = (
            f"{option['minimum']} <="
            if "minimum" in option
            else f"{option['exclusiveMinimum']} <"
            if "exclusiveMinimum" in option
            else ""
        )
        hi = (
            f"<= {option['maximum']}"
            if "maximum" in option
            else f"< {option['exclusiveMaximum']}"
            if "exclusiveMaximum" in option
            else ""
        )
        if lo or hi:
            return f"{lo} x {hi}".strip()
    return ""


def _value(value: Any) -> str:
    if isinstance(value, dict):
        return "on" if value else "on (defaults)"
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _lookup(data: Any, path: list[str]) -> tuple[bool, Any]:
    for name in path:
        if not isinstance(data, dict) or name not in data:
            return False, None
        data = data[name]
    return True, data


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|").replace("<", "&lt;").replace("*", "\\*")


def parameter_rows(params_schema: dict[str, Any], robust: dict[str, Any]) -> list[str]:
    """A table row per parameter: dotted name, type, range, defaults, meaning."""
    defs = params_schema.get("$defs", {})
    rows: list[str] = []

    def walk(obj: dict[str, Any], prefix: list[str], paper: Any) -> None:
        for name, node in obj.get("properties", {}).items():
            path = [*prefix, name]
            sub = _resolve(node, defs)
            default = node.get("default", paper.get(name) if isinstance(paper, dict) else None)
            found, used = _lookup(robust, path)
            rows.append(
                f"| `{'.'.join(path)}` | {_cell(_type(node))} | {_cell(_range(node))} | "
                f"{_cell(_value(default))} | {_cell(_value(used)) if found else 'off'} | "
                f"{_cell(node.get('description', sub.get('description', '').split(chr(10))[0]))} |"
            )
            if "properties" in sub:
                walk(sub, path, default)

    walk(params_schema, [], {})
    return rows


def write_parameter_table(params_schema: dict[str, Any]) -> None:
    """Append the table of every model parameter to the parameters page."""
    from grounding.model.params import ROBUST

    robust = ROBUST.model_dump(mode="json")
    with mkdocs_gen_files.open("reference/parameters.md", "a") as page:
        page.write(
            "\n## Every parameter\n\n"
            "Generated from `glide schema params` when this site is built. *file default*: "
            "the value a `params.json` that leaves the parameter out gets (the paper's "
            "model); *exact default*: the value `glide ground --method exact` uses when "
            "neither `--params` nor the task's `params.json` is given; *off*: the group "
            "is `null` there. A group's row is followed by its members.\n\n"
            "| parameter | type | range | file default | exact default | meaning |\n"
            "|---|---|---|---|---|---|\n"
        )
        page.write("\n".join(parameter_rows(params_schema, robust)) + "\n")


schemas = write_schemas()
write_parameter_table(schemas["params"])
