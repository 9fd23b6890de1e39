"""Grounding a demonstration against a task, and the grounded-plan file.

:func:`ground` takes a :class:`~glide_plan.task.loading.Task` and a fixation program (a file,
arrays, or a :class:`~perception.fixations.program.FixationProgram`), runs an inference
method and returns the in-memory result with the file model the CLI writes.
:func:`write_grounded` writes that file (its task paths relative to the file's
folder, so the pair can move together) and, with it, the figure;
:func:`~grounding.report.grounded_plan.read_grounded` reads it back.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from glide_plan.task.loading import Task
from grounding.demos.demo_folder import relative_to
from grounding.methods.exact_options import Estimate, ExactOptions
from grounding.methods.importance_sampling import ISOptions
from grounding.methods.registry import METHODS, MethodName, options_taking
from grounding.model.params import ModelParams
from grounding.posterior.grounding_result import Grounding
from grounding.priors.known_places import KnownPlaces, places_for
from grounding.report.grounded_plan import (
    Fit,
    GeometryRecord,
    GroundedPlan,
    TaskRecord,
    to_model,
)
from perception.errors import OptionError
from perception.fixations.program import FixationProgram, fixations_from_arrays, read_fixations
from perception.geometry.table import TableOutline
from perception.io.files import atomic_write_bytes, atomic_write_text

Progress = Callable[[int, int], None]

#: What :func:`ground` accepts as a fixation program: a ``t,x,y`` CSV file, a
#: program already read, an array of shape ``(T, 3)`` (t s, x m, y m), or a mapping
#: with ``"t"``, ``"x"``, ``"y"`` sequences.
Fixations = str | os.PathLike[str] | FixationProgram | np.ndarray | Mapping[str, Any]


def load_fixations(fixations: Fixations, table: TableOutline | None) -> FixationProgram:
    """A fixation program from a file, arrays or a table of ``t, x, y`` columns.

    Args:
        fixations: see :data:`Fixations`.
        table: the table outline (samples off it are removed); may be ``None`` only
            for a :class:`FixationProgram`, which has its own.

    Raises:
        InputFileError: the file or arrays are not a usable fixation program.
        OptionError: no table outline.
    """
    if isinstance(fixations, FixationProgram):
        return fixations
    if table is None:
        raise OptionError(
            "no table outline: give --table-radius R (metres) or --table-rect XMIN,YMIN,XMAX,YMAX"
        )
    if isinstance(fixations, np.ndarray):
        data = np.asarray(fixations, dtype=float)
        if data.ndim != 2 or data.shape[1] != 3:
            raise OptionError(f"fixations must have shape (T, 3): t, x, y; got {data.shape}")
        return fixations_from_arrays(data[:, 0], data[:, 1:3], table)
    if isinstance(fixations, Mapping):
        missing = [c for c in ("t", "x", "y") if c not in fixations]
        if missing:
            raise OptionError(f"fixations lack the column{'s' * (len(missing) > 1)} {missing}")
        t = np.asarray(fixations["t"], dtype=float)
        xy = np.stack([np.asarray(fixations[c], dtype=float) for c in ("x", "y")], axis=-1)
        return fixations_from_arrays(t, xy, table, source="<table>")
    return read_fixations(Path(fixations), table)


@dataclass(frozen=True)
class GroundResult:
    """A grounding run: its in-memory result and its file model.

    Attributes:
        grounding: the method's result (arrays, the plan posterior).
        model: the grounded-plan file model (task paths absolute until written).
        task: the task it was grounded against.
    """

    grounding: Grounding
    model: GroundedPlan
    task: Task

    @property
    def fit(self) -> Fit | None:
        """Whether the recording fits the task (:mod:`grounding.report.recording_fit`).

        Its figures and ``warning`` (``""``: it fits); always set by :func:`ground`.
        """
        return self.model.fit


def task_record(task: Task, used_params: bool) -> TaskRecord:
    """The task's files as the grounded plan records them (absolute paths)."""
    files = task.files
    return TaskRecord(
        domain=str(files.domain),
        problem=str(files.problem),
        roles=str(files.roles),
        geometry=str(files.geometry) if files.geometry is not None else None,
        params=str(files.params) if used_params and files.params is not None else None,
    )


#: The keywords of :func:`ground` that set a method's options, by the field they set.
_OPTION_KEYWORDS = {"estimate": "estimate", "beam": "beam", "samples": "n_samples", "seed": "seed"}


def ground(
    task: Task,
    fixations: Fixations,
    table: TableOutline | None = None,
    method: MethodName = "exact",
    params: ModelParams | None = None,
    *,
    estimate: Estimate = "map",
    beam: int | None = None,
    samples: int = 10_000,
    seed: int = 0,
    progress: Progress | None = None,
    places: str | Path | None = None,
    use_places: bool = True,
    appearance: str | Path | None = None,
    attributes: str | Path | None = None,
    options: ExactOptions | ISOptions | None = None,
) -> GroundResult:
    """Ground a demonstration: bind every plan symbol of ``task`` to an instance.

    Args:
        task: the task (:func:`~glide_plan.task.loading.load_task`).
        fixations: the fixation program (see :data:`Fixations`).
        table: the table outline (not needed for a :class:`FixationProgram`).
        method: ``"exact"`` (GLIDE's) or ``"is"`` (the paper's Algorithm 1); any name
            of :data:`~grounding.methods.registry.METHODS`.
        params: the model (default: the task's shipped ``params.json`` for
            ``exact``, else the method's defaults).
        estimate: ``exact``: instances from the ``"map"`` segmentation or weighted by
            the ``"posterior"`` memberships.
        beam: ``exact``: keep this many partial plans per plan-graph node
            (approximate; ``None``: exact).
        samples: ``is``: the number of importance samples.
        seed: ``is``: the sampler's seed.
        progress: called as ``progress(done, total)`` while the method runs.
        places: ``exact``: a known-places file (default: the problem's own, if it
            has one; :mod:`grounding.priors.known_places`).
        use_places: ``False``: ignore known places.
        appearance: ``exact``: the output of ``glide learn`` (its folder or its
            ``appearances.json``): the colours seen at each step's segment are matched
            to the declared ones (the problem's colour facts and ``attributes``) in
            the plan posterior (:mod:`glide_plan.learning.names_from_appearance`).
        attributes: declared colours of symbols (TOML, ``[colour]``), with
            ``appearance``.
        options: the method's options as one object
            (:class:`~grounding.methods.exact_options.ExactOptions` for ``exact``,
            :class:`~grounding.methods.importance_sampling.ISOptions` for ``is``), instead
            of ``estimate``, ``beam``, ``samples`` and ``seed``; the fields it leaves
            ``None`` (known places, the task's symmetry, appearance evidence) are
            filled from the task as without it.

    The plans tied with the MAP plan are counted, and counted up to renaming the
    task's interchangeable objects (:mod:`glide_plan.task.interchangeable`): ``posterior.map_ties``
    and ``posterior.map_orbits`` of the file (``exact`` only).

    Raises:
        GlideError: bad fixations, options that do not fit the method, or a
            program that cannot be grounded against the task.
    """
    if method not in METHODS:
        raise OptionError(
            f"{{param}} must be one of {', '.join(METHODS)}, got '{method}'", parameter="method"
        )
    entry = METHODS[method]
    if beam is not None and not entry.takes("beam"):
        raise OptionError(_applies_to("beam"), parameter="beam")
    given = {"estimate": estimate, "beam": beam, "samples": samples, "seed": seed}
    keywords = {
        _OPTION_KEYWORDS[k]: v for k, v in given.items() if entry.takes(_OPTION_KEYWORDS[k])
    }
    run_options = _method_options(method, keywords, options, given)
    # the options the grounded plan records: those the keywords set
    record: dict[str, Any] = {k: getattr(run_options, k) for k in keywords}
    task.require_steps()
    model_params = params if params is not None else task.params_for(method)
    program = load_fixations(fixations, table)
    if places is not None and not use_places:
        raise OptionError("--places and --no-places contradict each other")
    if places is not None and use_places and not entry.takes("places"):
        raise OptionError(_applies_to("places"), parameter="places")
    known = None
    if use_places:
        known = places_for(task.files.problem, task.plan_set, places, entry.takes("places"))
    from_task: dict[str, Any] = {"places": known} if known is not None else {}
    if entry.takes("evidence_with") and entry.takes("symmetry"):
        from_task.update(_names_options(task, known, appearance, attributes))
        if appearance is not None:
            record["appearance"] = str(appearance)
    elif appearance is not None or attributes is not None:
        raise OptionError(
            f"--appearance and --attributes apply to --method {_methods_taking('evidence_with')}"
        )
    unset = {k: v for k, v in from_task.items() if getattr(run_options, k) is None}
    run_options = replace(run_options, **unset)
    grounding = entry.ground(program, task.plan_set, model_params, run_options, progress)
    used_params = params is None and model_params is task.shipped_params
    return GroundResult(grounding, document(task, grounding, program, used_params, record), task)


def document(
    task: Task,
    grounding: Grounding,
    program: FixationProgram,
    used_params: bool,
    options: dict[str, Any],
) -> GroundedPlan:
    """The grounded-plan file model of a grounding (task paths absolute until written).

    Args:
        task: the task it was grounded against.
        grounding: the method's result.
        program: the fixation program as read (before resampling and despiking).
        used_params: the task's shipped ``params.json`` was the model.
        options: the method's options the file records.
    """
    geometry = task.geometry
    return to_model(
        grounding,
        task=task_record(task, used_params=used_params),
        geometry=GeometryRecord(
            default_size_m=geometry.default_size_m,
            sizes_m=geometry.sizes_m,
            shapes=task.object_shapes,
        ),
        original_rows=program.n_rows,
        n_missing=program.n_missing,
        n_off_table=program.n_off_table,
        n_before_despike=len(program),
        options=options,
    )


def exact_options_for(
    task: Task, places: str | Path | None = None, use_places: bool = True
) -> ExactOptions:
    """The exact method's options :func:`ground` uses by default for ``task``.

    Its known places (the problem's own, or ``places``) and its interchangeable objects.

    Raises:
        GlideError: a known-places file that cannot be read.
    """
    if places is not None and not use_places:
        raise OptionError("--places and --no-places contradict each other")
    known = places_for(task.files.problem, task.plan_set, places, True) if use_places else None
    return ExactOptions(places=known, **_names_options(task, known, None, None))


def _methods_taking(field: str) -> str:
    """The methods whose options have ``field``, as the CLI spells the choice."""
    return ", ".join(options_taking(field))


def _applies_to(field: str) -> str:
    """The message for a keyword given to a method whose options lack it."""
    return f"{{param}} applies to --method {_methods_taking(field)}"


def _method_options(
    method: MethodName,
    keywords: dict[str, Any],
    options: ExactOptions | ISOptions | None,
    given: dict[str, Any],
) -> ExactOptions | ISOptions:
    """The method's options: from ``keywords`` (its fields), or ``options`` as given.

    Raises:
        OptionError: ``options`` of another method's type, or beside keywords that
            set options too (``given``: those keywords, left at their defaults or not).
    """
    entry = METHODS[method]
    if options is None:
        built: ExactOptions | ISOptions = entry.options(**keywords)
        return built
    if not isinstance(options, entry.options):
        raise OptionError(
            f"{{param}} must be {entry.options.__name__} for method '{method}', "
            f"got {type(options).__name__}",
            parameter="options",
        )
    defaults = {"estimate": "map", "beam": None, "samples": 10_000, "seed": 0}
    if any(given[k] != defaults[k] for k in defaults):
        raise OptionError(
            "{param} replaces estimate, beam, samples and seed: give them in it",
            parameter="options",
        )
    return options


def _names_options(
    task: Task,
    known: KnownPlaces | None,
    appearance: str | Path | None,
    attributes: str | Path | None,
) -> dict[str, Any]:
    """``ground_exact``'s symmetry and (with learnt appearances) its evidence hook."""
    from glide_plan.task.interchangeable import task_symmetry

    if attributes is not None and appearance is None:
        raise OptionError("--attributes needs --appearance (the learnt appearances to match)")
    declared: dict[str, str] = {}
    out: dict[str, Any] = {}
    if appearance is not None:
        from glide_plan.learning.learnt_file import read_learnt
        from glide_plan.learning.names_from_appearance import (
            check_declared_shown,
            declared_colours_of,
            learnt_evidence,
        )

        learnt = read_learnt(appearance)
        declared = declared_colours_of(task, attributes)
        if not declared:
            raise OptionError(
                f"{task.name} declares no colours (facts such as (colour c1 red), or "
                "--attributes): the learnt appearances have nothing to match"
            )
        check_declared_shown(declared, learnt, appearance)
        out["evidence_with"] = learnt_evidence(declared, learnt)
    at = None if known is None else {k: v.xy_m for k, v in known.places.items()}
    out["symmetry"] = task_symmetry(task, declared or None, at)
    return out


def grounded_for(model: GroundedPlan, folder: Path | None) -> GroundedPlan:
    """``model`` with its task paths relative to ``folder`` (``None``: absolute)."""
    if folder is None:
        return model
    t = model.task

    def rel(p: str | None) -> str | None:
        return None if p is None else relative_to(p, folder)

    record = TaskRecord(
        domain=relative_to(t.domain, folder),
        problem=relative_to(t.problem, folder),
        roles=relative_to(t.roles, folder),
        geometry=rel(t.geometry),
        params=rel(t.params),
    )
    return model.model_copy(update={"task": record})


def write_grounded(
    path: str | Path | Literal["-"],
    result: GroundResult | GroundedPlan,
    figure: str | Path | None = None,
    title: str = "",
) -> str:
    """Write a grounded plan (and its figure) atomically; ``"-"`` returns it instead.

    The task's files are recorded relative to the output's folder. The figure is
    rendered first and written just before the JSON; if the JSON cannot be written,
    the new figure is removed, so the two are written together or not at all.

    Args:
        path: the JSON file, or ``"-"`` for standard output (paths stay absolute).
        result: the grounding (a figure needs the :class:`GroundResult`).
        figure: optional PNG of the grounding (the paper's Fig. 6).
        title: the figure's title.

    Returns:
        The JSON text (for ``"-"`` the caller prints it).
    """
    model = result.model if isinstance(result, GroundResult) else result
    to_stdout = str(path) == "-"
    folder = None if to_stdout else Path(path).parent
    text = grounded_for(model, folder).model_dump_json(indent=2) + "\n"
    png = None
    if figure is not None:
        if not isinstance(result, GroundResult):
            raise OptionError("a figure needs the grounding itself, not only its file")
        from grounding.report.figures import grounding_png

        png = grounding_png(result.grounding, title)
    if png is not None and figure is not None:
        atomic_write_bytes(figure, png)
    if not to_stdout:
        try:
            atomic_write_text(path, text)
        except BaseException:
            if figure is not None:
                Path(figure).unlink(missing_ok=True)
            raise
    return text
