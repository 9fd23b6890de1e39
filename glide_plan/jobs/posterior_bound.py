"""Refuse an exact grounding whose plan posterior would pass its state bound, early.

The exact plan posterior's merged states depend on the plan graph alone
(:mod:`grounding.posterior.state_lattice`), so whether the exact pass would pass its bound is
known once the task is planned. ``glide ground`` asks here right after reading the
task and the fixation file, before the grounding stack (pydantic file models, the
segmentation, the methods) is imported, so that the refusal comes within a second
on tasks such as ``sort-11`` and ``sort-12``. The count is kept: a pass that fits
does not count again (:meth:`~grounding.posterior.state_lattice.StateLattice.count_states`),
and the program read here is the one grounded. The refusal is the exact pass's own,
word for word, and the pass's earlier checks come first (a task without steps, a
fixation file that cannot be read, ``--places`` with ``--no-places``, a program too
short for the task); a bad known-places or appearance file is reported only after
the refusal, when the run is asked again with ``--beam``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from glide_plan.task.loading import Task
    from perception.fixations.program import FixationProgram
    from perception.geometry.table import TableOutline


def refuse_if_too_large(
    task: Task,
    fixations: Path,
    table: TableOutline | None,
    places: Path | None = None,
    use_places: bool = True,
) -> FixationProgram | None:
    """Refuse now if the exact pass (no beam) over ``task`` would pass its state bound.

    The fixation file is read first (its errors come first, as in the pass); the
    shortest plans' lattice is the one the exact pass counts first.

    Args:
        task: the task.
        fixations: the fixation program's CSV file.
        table: the table outline (``None``: nothing is checked; the pass refuses it).
        places: ``--places``, checked against ``use_places`` as the pass does.
        use_places: ``False`` for ``--no-places``.

    Returns:
        The fixation program read (give it to the pass: it is not read again), or
        ``None`` when nothing was read (no table outline).

    Raises:
        GroundingError: the exact plan posterior needs more than its bound of merged
            states (the message names ``beam``, which the CLI shows as ``--beam``).
        InfeasibleSegmentation: fewer fixations than the shortest plan has segments.
        OptionError: ``--places`` with ``--no-places``.
        UnsolvableError: the task's plan has no steps.
        InputFileError: the fixation file cannot be read.
    """
    from grounding.errors import GroundingError
    from grounding.posterior.plan_posterior import (
        DEFAULT_MAX_STATES,
        PosteriorTooLarge,
        state_lattice,
    )
    from grounding.segmentation.feasibility import check_length
    from perception.errors import OptionError
    from perception.fixations.program import read_fixations

    task.require_steps()
    if table is None:
        return None  # the pass says so
    program = read_fixations(fixations, table)
    if places is not None and not use_places:
        raise OptionError("--places and --no-places contradict each other")
    plan_set = task.plan_set
    shortest = min(plan_set.plan_lengths())
    check_length(program, shortest)
    try:
        state_lattice(plan_set, shortest, DEFAULT_MAX_STATES)
    except PosteriorTooLarge as err:
        raise GroundingError(err.template, program.source, parameter=err.parameter) from err
    return program
