"""``glide schema``: the JSON schema of a document GLIDE writes."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import (
    command_app,
    reports_errors,
    write_document,
)
from perception.errors import OptionError

app = command_app()


#: The JSON documents GLIDE reads and writes: name -> (module, model class).
SCHEMAS = {
    "grounded": ("grounding.report.grounded_plan", "GroundedPlan"),
    "targets": ("glide_plan.execution.targets", "TargetPlan"),
    "truth": ("grounding.demos.demo_folder", "DemoTruth"),
    "scene": ("grounding.demos.demo_folder", "Scene"),
    "params": ("grounding.model.params", "ModelParams"),
    "plans": ("glide_plan.planning.plan_list", "PlanListModel"),
    "appearances": ("glide_plan.learning.appearance_job", "LearntAppearances"),
}


@app.command("schema")
@reports_errors
def schema(
    name: Annotated[
        str, typer.Argument(help=f"Which document: {', '.join(SCHEMAS)} (grounded).")
    ] = "grounded",
    out: Annotated[Path | None, typer.Option("--out", help="Write to a file.")] = None,
) -> None:
    """Print the JSON schema of a document GLIDE writes (default: the grounded plan)."""
    import importlib
    import json

    if name not in SCHEMAS:
        raise OptionError(f"no schema named '{name}' (choose from {', '.join(SCHEMAS)})")
    module, cls = SCHEMAS[name]
    model = getattr(importlib.import_module(module), cls)
    write_document(out, json.dumps(model.model_json_schema(), indent=2) + "\n")
