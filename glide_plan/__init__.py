"""GLIDE: ground PDDL plan symbols to table-top instances from eye-tracking demonstrations.

The public Python API (each function returns the pydantic models the CLI writes)::

    import glide_plan as glide

    task = glide.load_task("domains/tower/domain.pddl", "domains/tower/problems/tower-5.pddl")
    result = glide.ground(task, "examples/tower-5/fixations.csv", glide.CircleTable(0.6))
    glide.write_grounded("out/grounded.json", result, figure="out/grounded.png")
    targets = glide.make_targets(result.model)
    report = glide.execute(targets, backend="dry-run")

This package is the top layer (PDDL, the plan set, the executor, the ``glide`` CLI);
``grounding`` (fixation program x plan set -> grounded plan) and ``perception``
(recordings, fixation programs, appearance) are the layers below it. Names are
imported on first use, so ``import glide_plan`` stays quick.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.3.0"


def _check_layers() -> None:
    """Refuse to run with another distribution's ``perception`` or ``grounding``.

    PyPI has an unrelated package named ``perception``; installed into the same
    environment, it would shadow GLIDE's bottom layer.
    """
    here = Path(__file__).resolve().parent.parent
    for name in ("grounding", "perception"):
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin).resolve().parent.parent if spec and spec.origin else None
        if origin != here:
            raise ImportError(
                f"the '{name}' package found at {spec.origin if spec else 'nowhere'} is not "
                f"GLIDE's (expected it beside {Path(__file__).parent}); another distribution "
                f"of that name is installed: uninstall it (pip uninstall {name}) or use a "
                "separate virtual environment"
            )


_check_layers()

#: Public name -> the module that defines it.
_API = {
    "Task": "glide_plan.task.loading",
    "load_task": "glide_plan.task.loading",
    "Geometry": "glide_plan.task.object_geometry",
    "GroundResult": "glide_plan.jobs.ground_demo",
    "ground": "glide_plan.jobs.ground_demo",
    "load_fixations": "glide_plan.jobs.ground_demo",
    "write_grounded": "glide_plan.jobs.ground_demo",
    "read_grounded": "grounding.report.grounded_plan",
    "simulate_demo": "glide_plan.jobs.demo_jobs",
    "evaluate": "glide_plan.jobs.demo_jobs",
    "fit": "glide_plan.jobs.demo_jobs",
    "learn_appearances": "glide_plan.learning.appearance_job",
    "write_learnt": "glide_plan.learning.appearance_job",
    "make_targets": "glide_plan.execution.targets",
    "TargetPlan": "glide_plan.execution.targets",
    "execute": "glide_plan.execution.backends",
    "ExecutionReport": "glide_plan.execution.backends",
    "write_ros2_bag": "glide_plan.export.rosbag_writer",
    "GroundedPlan": "grounding.report.grounded_plan",
    "ModelParams": "grounding.model.params",
    "SimConfig": "grounding.demos.simulator",
    "FixationProgram": "perception.fixations.program",
    "CircleTable": "perception.geometry.table",
    "RectTable": "perception.geometry.table",
    "GlideError": "perception.errors",
}

__all__ = [
    "CircleTable",
    "ExecutionReport",
    "FixationProgram",
    "Geometry",
    "GlideError",
    "GroundResult",
    "GroundedPlan",
    "ModelParams",
    "RectTable",
    "SimConfig",
    "TargetPlan",
    "Task",
    "__version__",
    "evaluate",
    "execute",
    "fit",
    "ground",
    "learn_appearances",
    "load_fixations",
    "load_task",
    "make_targets",
    "read_grounded",
    "simulate_demo",
    "write_grounded",
    "write_learnt",
    "write_ros2_bag",
]


def __getattr__(name: str) -> Any:
    """Import a public name on first use."""
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'glide_plan' has no attribute '{name}'")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


if TYPE_CHECKING:
    from glide_plan.execution.backends import ExecutionReport, execute
    from glide_plan.execution.targets import TargetPlan, make_targets
    from glide_plan.jobs.demo_jobs import evaluate, fit, simulate_demo
    from glide_plan.jobs.ground_demo import GroundResult, ground, load_fixations, write_grounded
    from glide_plan.learning.appearance_job import learn_appearances, write_learnt
    from glide_plan.task.loading import Task, load_task
    from glide_plan.task.object_geometry import Geometry
    from grounding.demos.simulator import SimConfig
    from grounding.model.params import ModelParams
    from grounding.report.grounded_plan import GroundedPlan, read_grounded
    from perception.errors import GlideError
    from perception.fixations.program import FixationProgram
    from perception.geometry.table import CircleTable, RectTable
