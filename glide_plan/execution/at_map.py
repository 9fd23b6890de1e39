"""A demonstration's grounded plan, acted on where several demonstrations place its objects.

``glide ground A B ... --out DIR`` writes each demonstration's grounded plan
(``DIR/demo-<i>.json``: its own order, its instances grounded with the others'
evidence) and the scene's fused map (``DIR/fused.json``: each object's start-of-task
place with its standard deviation, fused over all the demonstrations). The robot
follows the plan; each object the plan finds where it started (its instance
``(symbol, 0)``) is taken at the map's place, with the map's standard deviation as its
uncertainty (the targets' ``sigma_m``, checked against ``--max-sigma``). Places an
object reaches during the plan (later instances) are not in the map and stay as
grounded.
"""

from __future__ import annotations

from pathlib import Path

from grounding.report.fused_map import FUSED_FILENAME, FusedInstancesFile, read_fused
from grounding.report.grounded_plan import GroundedPlan, read_grounded
from perception.errors import InputFileError, OptionError

#: The grounded plan ``glide execute DIR/`` acts on: the first demonstration given.
FIRST_DEMO = "demo-0.json"


def plan_at_map(plan: GroundedPlan, fused: FusedInstancesFile, source: Path) -> GroundedPlan:
    """The grounded plan with its start-of-task instances at the fused map's places.

    Args:
        plan: a grounded plan.
        fused: the fused map of its scene.
        source: the map's file (named in the error).

    Returns:
        A copy of ``plan`` whose every instance of version 0 the map holds has the
        map's ``mean_m`` and a covariance of ``sigma_m**2`` per axis; its
        ``parameters["fused_map"]`` names the map and the instances taken from it.

    Raises:
        InputFileError: the map holds none of the plan's start-of-task instances
            (a map of another scene).
    """
    instances = dict(plan.instances)
    taken = []
    for name, inst in plan.instances.items():
        place = fused.instances.get(inst.symbol) if inst.version == 0 else None
        if place is None:
            continue
        var = place.sigma_m**2
        instances[name] = inst.model_copy(
            update={"mean": place.mean_m, "cov": ((var, 0.0), (0.0, var))}
        )
        taken.append(name)
    if not taken:
        raise InputFileError(
            f"{source}: the fused map holds none of the plan's objects (a map of another scene?)"
        )
    parameters = {**plan.parameters, "fused_map": {"file": str(source), "instances": taken}}
    return plan.model_copy(update={"instances": instances, "parameters": parameters})


def read_plan_for_robot(grounded: Path, map_file: Path | None) -> GroundedPlan:
    """The grounded plan ``glide execute`` acts on.

    Args:
        grounded: a grounded-plan file, or a folder of ``glide ground A B ...``
            (its ``demo-0.json`` at its ``fused.json``).
        map_file: a ``fused.json`` to act at (with a grounded-plan file), or None.

    Raises:
        OptionError: a folder with ``--map``, or a folder that is not a fused one.
        InputFileError: a file that cannot be read (one line naming it).
    """
    if grounded.is_dir():
        if map_file is not None:
            raise OptionError(
                f"{grounded}: a fused folder brings its own {FUSED_FILENAME}; give "
                f"{grounded / FIRST_DEMO} --map FILE to act at another map"
            )
        if not (grounded / FUSED_FILENAME).is_file():
            raise OptionError(
                f"{grounded}: not a folder of glide ground A B ... (no {FUSED_FILENAME} in it)"
            )
        grounded, map_file = grounded / FIRST_DEMO, grounded / FUSED_FILENAME
    plan = read_grounded(grounded)
    if map_file is None:
        return plan
    return plan_at_map(plan, read_fused(map_file), map_file)
