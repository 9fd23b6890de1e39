"""A task, loaded once: its files, PDDL, roles, geometry, shipped model and plan set.

A task is a domain folder (``domain.pddl``, ``roles.toml``, ``geometry.toml``, an
optional ``params.json``, ``problems/*.pddl``) and one problem. :func:`load_task`
reads every file once, resolves their paths, grounds the PDDL and builds the plan
set P_T; everything downstream (grounding, simulation, evaluation, the executor)
takes the :class:`Task` value instead of finding the files itself.

Files beside the domain, all optional but the roles:

* ``roles.toml``: which action parameter is the object, the location and the item
  of interest (:mod:`glide_plan.pddl.roles`).
* ``geometry.toml``: object sizes in metres, ``default-size-m = 0.065`` and an
  optional ``[sizes]`` table per object. Without it the size is the paper's 6.5 cm
  cube, and the log says so.
* ``params.json``: the model the task ships for ``--method exact`` (from ``glide fit``).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import time
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from glide_plan.errors import RolesError, UnsolvableError
from glide_plan.pddl.ground_budget import Progress
from glide_plan.pddl.reader import PddlTask, read_task
from glide_plan.pddl.roles import ROLES_FILENAME, Roles, read_roles
from glide_plan.pddl.strips import StripsTask, ground
from glide_plan.planning.budget import default_time_limit_s
from glide_plan.planning.plan_set import PlanGraph, PlanTrie
from glide_plan.planning.search import DEFAULT_MAX_STATES, PlanningStatus, build_plan_graph
from glide_plan.task.object_geometry import (
    DEFAULT_OBJECT_SIZE_M,
    GEOMETRY_FILENAME,
    Geometry,
    read_geometry,
)
from grounding.model.plan_protocol import Step
from perception.errors import InputFileError, OptionError

if TYPE_CHECKING:
    from grounding.methods.registry import MethodName
    from grounding.model.params import ModelParams
    from perception.geometry.shapes import ObjectShape

logger = logging.getLogger(__name__)

PARAMS_FILENAME = "params.json"


@dataclass(frozen=True)
class TaskFiles:
    """The files a task was loaded from, resolved (absolute paths).

    Attributes:
        domain: the PDDL domain.
        problem: the PDDL problem.
        roles: the roles file (``None``: a plan set listed without one).
        geometry: ``geometry.toml`` beside the domain, if there is one.
        params: ``params.json`` beside the domain, if there is one.
    """

    domain: Path
    problem: Path
    roles: Path | None
    geometry: Path | None
    params: Path | None


@dataclass(frozen=True)
class PlanSetTask:
    """A task's PDDL, roles and plan set, without its geometry and model.

    What listing, counting and sampling plans needs (``glide plans``): no geometry
    or parameter file is read, and pydantic is not loaded.

    Attributes:
        files: where it was read from (``geometry`` and ``params`` are ``None``: not read).
        pddl: the PDDL task.
        roles: the domain's plan-symbol roles (``None``: listed without a roles file;
            each step is its grounded action).
        strips: the grounded STRIPS task.
        graph: the plan graph of P_T.
        slack: plans up to this many steps longer than the shortest are in P_T.
    """

    files: TaskFiles
    pddl: PddlTask
    roles: Roles | None
    strips: StripsTask
    graph: PlanGraph
    slack: int


@dataclass(frozen=True)
class Task(PlanSetTask):
    """One task: a :class:`PlanSetTask` with its geometry and shipped model.

    Attributes:
        geometry: object sizes.
        shipped_params: the model ``params.json`` beside the domain holds, if any.
    """

    geometry: Geometry
    shipped_params: ModelParams | None

    @functools.cached_property
    def object_shapes(self) -> dict[str, ObjectShape]:
        """The shape ``geometry.toml`` declares for each object, by name or by PDDL type.

        Objects without one are not listed (a cube of their size). The types come from
        the PDDL reader's parse (a task read by unified-planning matches names only).
        """
        if not self.geometry.shapes:
            return {}
        out: dict[str, ObjectShape] = {}
        objects = self.pddl.fast.problem.objects if self.pddl.fast is not None else {}
        names = set(objects) | set(self.geometry.shapes)
        for name in sorted(names):
            chain: list[str] = []
            kind = objects.get(name)
            while kind is not None and len(chain) < 64:
                chain.append(str(kind.name))
                kind = getattr(kind, "parent", None)
            shape = self.geometry.shape_of(name, tuple(chain))
            if shape is not None and (name in objects or name not in self._type_names):
                out[name] = shape
        return out

    @functools.cached_property
    def _type_names(self) -> set[str]:
        """The PDDL type names of the domain (from the reader's parse)."""
        if self.pddl.fast is None:
            return set()
        return {str(t) for t in self.pddl.fast.domain.types}

    @functools.cached_property
    def plan_set(self) -> PlanGraph | PlanTrie:
        """The view of P_T that grounding walks.

        The graph itself, or with ``slack >= 2`` the prefix tree of its plans, whose
        walks are exactly the plans (a walk on the graph could repeat a state). Made
        on first use.

        Raises:
            PlanSetTooLarge: with ``slack >= 2``, too many plans to list into a tree.
        """
        return self.graph.as_plan_set()

    @property
    def name(self) -> str:
        """The problem's name (``tower-5``)."""
        return self.pddl.problem_name

    def params_for(self, method: MethodName) -> ModelParams:
        """The model ``method`` uses on this task by default.

        ``exact`` uses the shipped ``params.json`` when the task has one; otherwise
        each method's own defaults.
        """
        if method == "exact" and self.shipped_params is not None:
            return self.shipped_params
        from grounding.methods.registry import DEFAULT_PARAMS  # the methods load only to ground

        return DEFAULT_PARAMS[method]

    def require_steps(self) -> None:
        """Refuse a task whose goal holds at the start: its only plan has no step.

        Raises:
            UnsolvableError: the plan has no steps (nothing to ground or simulate).
        """
        if self.graph.shortest_length == 0:
            raise UnsolvableError(
                "the goal holds in the initial state: the plan has no steps, so there is "
                "no demonstration to ground or simulate",
                self.files.problem,
            )

    def steps_of(self, plan_pddl: list[str]) -> list[Step]:
        """A plan written as grounded PDDL actions, as steps of this task.

        Raises:
            InputFileError: an action the task does not have.
        """
        by_name = {op.name: op.step for op in self.strips.operators}
        try:
            return [by_name[a] for a in plan_pddl]
        except KeyError as err:
            raise InputFileError(
                f"the plan has an action the task lacks: {err.args[0]}", self.files.problem
            ) from err


def domain_beside(problem: str | Path) -> Path:
    """The domain file a problem file's folder implies.

    ``domain.pddl`` in the problem's folder, or in its parent when problems live in
    ``problems/`` (the layout of ``domains/``).

    Raises:
        OptionError: neither exists.
    """
    folder = Path(problem).resolve().parent
    for candidate in (folder / "domain.pddl", folder.parent / "domain.pddl"):
        if candidate.is_file():
            return candidate
    raise OptionError(
        f"no {{param}} given and no domain.pddl beside {problem} or in its parent folder",
        parameter="domain",
    )


def load_task(
    domain: str | Path | None,
    problem: str | Path,
    roles: str | Path | None = None,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    time_limit_s: float | None = None,
    options: Collection[str] = (),
    progress: Progress | None = None,
) -> Task:
    """Read, ground and plan a task.

    Args:
        domain: the domain file (``None``: the ``domain.pddl`` the problem's folder
            implies, see :func:`domain_beside`).
        problem: the problem file.
        roles: the roles file (default: ``roles.toml`` beside the domain).
        slack: admit plans up to this many steps longer than the shortest.
        max_states: give up after this many distinct states.
        time_limit_s: CPU seconds grounding the PDDL and the plan-set search may take
            together; the search also gives up as soon as it is predicted to take
            longer (default :func:`glide_plan.planning.budget.default_time_limit_s`,
            ``glide --time-limit``).
        options: the command-line options of the running command that a refusal may
            advise (``--max-states``, ``--slack``; default none).
        progress: called with ``(done, total)`` work units while grounding the PDDL
            takes longer than a second (the CLI's progress bar); default none.

    Raises:
        PDDLError, RolesError, InputFileError: bad input files.
        UnsolvableError: the goal is unreachable, or a bound of the search (states,
            memory, time) was hit or predicted to be.
    """
    pddl, roles_path, task_roles = _read_pddl_and_roles(domain, problem, roles, required=True)
    geometry_path, geometry = _read_geometry(pddl.domain_path)
    params_path, shipped = _read_shipped_params(pddl.domain_path)
    planned = _plan(
        pddl, roles_path, task_roles, slack, max_states, time_limit_s, options, progress
    )
    files = dataclasses.replace(planned.files, geometry=geometry_path, params=params_path)
    fields = {f.name: getattr(planned, f.name) for f in dataclasses.fields(PlanSetTask)}
    return Task(**{**fields, "files": files}, geometry=geometry, shipped_params=shipped)


def _read_geometry(domain_path: Path) -> tuple[Path | None, Geometry]:
    """``geometry.toml`` beside the domain (its resolved path, or ``None``) and its sizes."""
    geometry_path = domain_path.resolve().parent / GEOMETRY_FILENAME
    if geometry_path.exists() or geometry_path.is_symlink():  # a folder or FIFO is named
        return geometry_path.resolve(), read_geometry(geometry_path)
    logger.info(
        "no %s beside %s: objects are %.3f m (the paper's cubes)",
        GEOMETRY_FILENAME,
        domain_path,
        DEFAULT_OBJECT_SIZE_M,
    )
    return None, read_geometry(None)


def _read_shipped_params(domain_path: Path) -> tuple[Path | None, ModelParams | None]:
    """``params.json`` beside the domain (its resolved path, or ``None``) and its model."""
    params_path = domain_path.resolve().parent / PARAMS_FILENAME
    if not (params_path.exists() or params_path.is_symlink()):
        return None, None
    from grounding.model.params import ModelParams
    from perception.io.files import read_json_model

    logger.info("model parameters from %s", params_path)
    return params_path.resolve(), read_json_model(params_path, ModelParams, "parameter file")


def load_plan_set(
    domain: str | Path | None,
    problem: str | Path,
    roles: str | Path | None = None,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    time_limit_s: float | None = None,
    options: Collection[str] = (),
    progress: Progress | None = None,
) -> PlanSetTask:
    """Read, ground and plan a task, without its geometry and model (see :func:`load_task`).

    The roles file is optional here: without ``roles`` and without ``roles.toml``
    beside the domain, each step is its grounded action (``(pick-up a)``).

    Raises:
        PDDLError, RolesError, InputFileError: bad input files.
        UnsolvableError: the goal is unreachable, or a bound of the search was hit.
    """
    pddl, roles_path, task_roles = _read_pddl_and_roles(domain, problem, roles)
    return _plan(pddl, roles_path, task_roles, slack, max_states, time_limit_s, options, progress)


def _read_pddl_and_roles(
    domain: str | Path | None,
    problem: str | Path,
    roles: str | Path | None,
    required: bool = False,
) -> tuple[PddlTask, Path | None, Roles | None]:
    """The PDDL task, the roles file's path and its roles.

    Both are ``None`` when not ``required`` and no roles file is given or beside the
    domain.

    Raises:
        RolesError: ``required`` and no roles file, or a bad roles file.
    """
    domain_path = Path(domain) if domain is not None else domain_beside(problem)
    pddl = read_task(domain_path, problem)
    folder = pddl.domain_path.resolve().parent
    roles_path = Path(roles) if roles is not None else folder / ROLES_FILENAME
    if roles is None and not (roles_path.exists() or roles_path.is_symlink()):
        if not required:
            return pddl, None, None
        raise RolesError(
            "no roles file (which parameter of each action is the object, the location "
            f"and the one looked at): write a draft with 'glide roles suggest -d "
            f"{pddl.domain_path} -o {roles_path}' and check it",
            roles_path,
        )
    return pddl, roles_path, read_roles(roles_path, pddl.action_parameters())


def _plan(
    pddl: PddlTask,
    roles_path: Path | None,
    roles: Roles | None,
    slack: int,
    max_states: int,
    time_limit_s: float | None,
    options: Collection[str],
    progress: Progress | None = None,
) -> PlanSetTask:
    """Ground the task and build its plan graph, within one time limit.

    Raises:
        UnsolvableError: the goal is unreachable, grounding passed the time limit, or
            a bound of the search was hit.
    """
    limit_s = default_time_limit_s() if time_limit_s is None else time_limit_s
    started_s = time.process_time()
    strips = ground(pddl, roles, time_limit_s=limit_s, progress=progress, started_s=started_s)
    result = build_plan_graph(
        strips,
        slack=slack,
        max_states=max_states,
        time_limit_s=limit_s,
        options=options,
        started_s=started_s,
    )
    if result.status is not PlanningStatus.SOLVED or result.graph is None:
        raise UnsolvableError(result.message, pddl.problem_path)
    files = TaskFiles(
        domain=pddl.domain_path.resolve(),
        problem=pddl.problem_path.resolve(),
        roles=roles_path.resolve() if roles_path is not None else None,
        geometry=None,
        params=None,
    )
    return PlanSetTask(files, pddl, roles, strips, result.graph, slack)
