"""``glide ground`` on several demonstrations of one task in one scene: files in and out.

Reads every fixation file, grounds them jointly (:func:`grounding.methods.fusion.ground_demos`)
and writes a folder (to a temporary sibling, renamed into place: a reader never sees
half of it) holding one grounded plan per demonstration, ``demo-<i>.json`` in the
order given, and ``fused.json``: the instances fused over all of them
(:class:`FusedInstancesFile`).
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path

from glide_plan.jobs.ground_demo import GroundResult, load_fixations, task_record, write_grounded
from glide_plan.task.loading import Task
from grounding.methods.fusion import FusedGrounding, FusionOptions, ground_demos
from grounding.model.instances import key_name
from grounding.model.params import ModelParams
from grounding.priors.known_places import places_for
from grounding.report.fused_map import FUSED_FILENAME, FusedInstance, FusedInstancesFile
from grounding.report.grounded_plan import GeometryRecord, to_model
from perception.errors import OptionError
from perception.geometry.table import TableOutline
from perception.io.output_files import atomic_write_text, staged_folder

logger = logging.getLogger(__name__)

__all__ = [
    "FUSED_FILENAME",
    "FusedInstance",
    "FusedInstancesFile",
    "fusion_options",
    "ground_several",
]


def ground_several(
    task: Task,
    fixations: list[Path],
    table: TableOutline | None,
    out_dir: Path,
    params: ModelParams | None = None,
    places: Path | None = None,
    use_places: bool = True,
    beam: int | None = None,
) -> tuple[FusedGrounding, list[GroundResult]]:
    """Ground several demonstrations of one task in one scene and write the folder.

    Args:
        task: the task (one problem: the same scene for all).
        fixations: the ``t,x,y`` CSV files, one per demonstration (at least two).
        table: the table outline.
        out_dir: the folder to write (replaced if it exists).
        params: the model (default: the task's ``params.json``, else GLIDE's robust one).
        places: a known-places file (default: the problem's, if any).
        use_places: ``False``: ignore known places.
        beam: as ``glide ground --beam``.

    Raises:
        OptionError: fewer than two files, the same file twice, or ``out_dir`` is a file.
        GlideError: a file that cannot be read or grounded (one line naming it).
    """
    if len(fixations) < 2:
        raise OptionError("grounding demonstrations jointly needs at least two fixation files")
    if len({Path(f).resolve() for f in fixations}) != len(fixations):
        raise OptionError("a fixation file is given twice")
    if out_dir.exists() and not out_dir.is_dir():
        raise OptionError(f"--out {out_dir}: with several demonstrations --out is a folder")
    if places is not None and not use_places:
        raise OptionError("--places and --no-places contradict each other")
    model_params = params if params is not None else task.params_for("exact")
    programs = [load_fixations(f, table) for f in fixations]
    options = fusion_options(task, places, use_places, beam)
    fused = ground_demos(programs, [task.plan_set], model_params, options)
    geometry = GeometryRecord(
        default_size_m=task.geometry.default_size_m,
        sizes_m=task.geometry.sizes_m,
        shapes=task.object_shapes,
    )
    results = [
        GroundResult(
            g,
            to_model(
                g,
                task=task_record(task, used_params=params is None),
                geometry=geometry,
                original_rows=p.n_rows,
                n_missing=p.n_missing,
                n_off_table=p.n_off_table,
                n_before_despike=len(p),
                options={"fused_with": [str(f) for f in fixations if f != src], "beam": beam},
            ),
            task,
        )
        for g, p, src in zip(fused.groundings, programs, fixations, strict=True)
    ]
    summary = FusedInstancesFile(
        problem=str(task.files.problem),
        demos=[str(f) for f in fixations],
        rounds=fused.rounds,
        instances={
            key_name(k): FusedInstance(mean_m=v.xy_m, sigma_m=v.sigma_m or 0.0)
            for k, v in sorted(fused.instances.items())
        },
    )
    _write_folder(out_dir, results, summary)
    return fused, results


def fusion_options(
    task: Task, places: Path | None = None, use_places: bool = True, beam: int | None = None
) -> FusionOptions:
    """How ``glide ground`` grounds several demonstrations of ``task`` jointly.

    Args:
        task: the task.
        places: a known-places file (default: the problem's, if any).
        use_places: ``False``: ignore known places.
        beam: as ``glide ground --beam``.

    Raises:
        InputFileError: a bad known-places file (one line naming it).
    """
    known = places_for(task.files.problem, task.plan_set, places) if use_places else None
    # with known places, each demo's gaze offset against them is removed (it aligns
    # the demos' frames: bench_gaipat, fusion with and without it)
    return FusionOptions(places=known, beam=beam, calibrate=known is not None)


_DEMO_FILE = re.compile(r"demo-\d+\.json")


def _write_folder(out_dir: Path, results: list[GroundResult], summary: FusedInstancesFile) -> None:
    """Write the folder beside its place, then rename it into place."""
    out_dir = out_dir.resolve()
    replaces = {FUSED_FILENAME, *(f"demo-{i}.json" for i in range(len(results)))}
    if out_dir.is_dir():  # an earlier fused run's files, whatever its number of demos
        replaces |= {p.name for p in out_dir.iterdir() if _DEMO_FILE.fullmatch(p.name)}
    # a locked temporary sibling swapped into place as a unit (perception.io.files): a kill
    # leaves the old folder or the new one, and its temporary is cleaned at the next run
    with staged_folder(out_dir, replaces=replaces) as tmp:
        for i, result in enumerate(results):
            # task paths relative to the final folder (the same depth as the temporary one)
            write_grounded(tmp / f"demo-{i}.json", result)
        atomic_write_text(tmp / FUSED_FILENAME, summary.model_dump_json(indent=2) + "\n")
        os.chmod(tmp, 0o777 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
