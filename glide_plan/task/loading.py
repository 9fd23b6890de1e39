"""A task, loaded once: its files, PDDL, roles, geometry, shipped model and plan set.

A task is a domain folder (``domain.pddl``, ``roles.toml``, ``geometry.toml``, an
optional ``params.json``, ``problems/*.pddl``) and one problem. :func:`load_task`
reads every file once, resolves their paths, grounds the PDDL and builds the plan
set P_T; everything downstream (grounding, simulation, evaluation, the executor)
takes the :class:`Task` value instead of finding the files itself.

Files beside the domain, all optional but the roles:

* ``roles.toml``: which action parameter is the object, the location and the item
  of interest (:mod:`glide_plan.task.roles`).
* ``geometry.toml``: object sizes in metres, ``default-size-m = 0.065`` and an
  optional ``[sizes]`` table per object. Without it the size is the paper's 6.5 cm
  cube, and the log says so.
* ``params.json``: the model the task ships for ``--method exact`` (from ``glide fit``).
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from glide_plan.pddl.reader import PddlTask, read_task
from glide_plan.pddl.strips import StripsTask, ground
from glide_plan.planning.plan_set import PlanGraph, PlanTrie
from glide_plan.planning.search import DEFAULT_MAX_STATES, PlanningStatus, build_plan_graph
from glide_plan.task.roles import ROLES_FILENAME, Roles, read_roles
from grounding.model.plan_protocol import Step
from perception.errors import GlideError, InputFileError, OptionError

if TYPE_CHECKING:
    from glide_plan.task.object_geometry import Geometry
    from grounding.methods.registry import MethodName
    from grounding.model.params import ModelParams

logger = logging.getLogger(__name__)

GEOMETRY_FILENAME = "geometry.toml"
PARAMS_FILENAME = "params.json"
#: The paper's cubes (metres): the size of an object no geometry file names.
DEFAULT_OBJECT_SIZE_M = 0.065


class UnsolvableError(GlideError):
    """The goal cannot be reached, or the plan set could not be completed."""


@dataclass(frozen=True)
class TaskFiles:
    """The files a task was loaded from, resolved (absolute paths).

    Attributes:
        domain: the PDDL domain.
        problem: the PDDL problem.
        roles: the roles file.
        geometry: ``geometry.toml`` beside the domain, if there is one.
        params: ``params.json`` beside the domain, if there is one.
    """

    domain: Path
    problem: Path
    roles: Path
    geometry: Path | None
    params: Path | None


@dataclass(frozen=True)
class Task:
    """One task: its files, PDDL, roles, geometry, shipped model and plan set.

    Attributes:
        files: where it was read from.
        pddl: the PDDL task read and checked by unified-planning.
        roles: the domain's plan-symbol roles.
        strips: the grounded STRIPS task.
        graph: the plan graph of P_T (counts, listing, sampling).
        slack: plans up to this many steps longer than the shortest are in P_T.
        geometry: object sizes.
        shipped_params: the model ``params.json`` beside the domain holds, if any.
    """

    files: TaskFiles
    pddl: PddlTask
    roles: Roles
    strips: StripsTask
    graph: PlanGraph
    slack: int
    geometry: Geometry
    shipped_params: ModelParams | None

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
        f"no --domain given and no domain.pddl beside {problem} or in its parent folder"
    )


def load_task(
    domain: str | Path | None,
    problem: str | Path,
    roles: str | Path | None = None,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    time_limit_s: float | None = None,
    options: Collection[str] = (),
) -> Task:
    """Read, ground and plan a task.

    Args:
        domain: the domain file (``None``: the ``domain.pddl`` the problem's folder
            implies, see :func:`domain_beside`).
        problem: the problem file.
        roles: the roles file (default: ``roles.toml`` beside the domain).
        slack: admit plans up to this many steps longer than the shortest.
        max_states: give up after this many distinct states.
        time_limit_s: give up on the plan-set search after this many seconds, or
            as soon as it is predicted to take longer (default
            :func:`glide_plan.planning.budget.default_time_limit_s`, ``glide --time-limit``).
        options: the command-line options of the running command that a refusal may
            advise (``--max-states``, ``--slack``; default none).

    Raises:
        PDDLError, RolesError, InputFileError: bad input files.
        UnsolvableError: the goal is unreachable, or a bound of the search (states,
            memory, time) was hit or predicted to be.
    """
    pddl, roles_path, task_roles = _read_pddl_and_roles(domain, problem, roles)
    folder = pddl.domain_path.resolve().parent
    geometry_path = folder / GEOMETRY_FILENAME
    from glide_plan.task.object_geometry import read_geometry  # (it imports this module)

    if geometry_path.exists() or geometry_path.is_symlink():  # a folder or FIFO is named
        geometry = read_geometry(geometry_path)
    else:
        logger.info(
            "no %s beside %s: objects are %.3f m (the paper's cubes)",
            GEOMETRY_FILENAME,
            pddl.domain_path,
            DEFAULT_OBJECT_SIZE_M,
        )
        geometry = read_geometry(None)
    params_path = folder / PARAMS_FILENAME
    shipped = None
    if params_path.exists() or params_path.is_symlink():
        from grounding.model.params import ModelParams
        from perception.io.json_toml import read_json_model

        logger.info("model parameters from %s", params_path)
        shipped = read_json_model(params_path, ModelParams, "parameter file")
    planned = _plan(pddl, roles_path, task_roles, slack, max_states, time_limit_s, options)
    files = TaskFiles(
        domain=planned.files.domain,
        problem=planned.files.problem,
        roles=planned.files.roles,
        geometry=geometry_path.resolve() if geometry_path.is_file() else None,
        params=params_path.resolve() if shipped is not None else None,
    )
    return Task(
        files=files,
        pddl=pddl,
        roles=task_roles,
        strips=planned.strips,
        graph=planned.graph,
        slack=slack,
        geometry=geometry,
        shipped_params=shipped,
    )


@dataclass(frozen=True)
class PlanSetTask:
    """A task's PDDL, roles and plan set, without its geometry and model.

    What listing, counting and sampling plans needs (``glide plans``): no geometry
    or parameter file is read, and pydantic is not loaded.

    Attributes:
        files: where it was read from (``geometry`` and ``params`` are ``None``: not read).
        pddl: the PDDL task.
        roles: the domain's plan-symbol roles.
        strips: the grounded STRIPS task.
        graph: the plan graph of P_T.
        slack: plans up to this many steps longer than the shortest are in P_T.
    """

    files: TaskFiles
    pddl: PddlTask
    roles: Roles
    strips: StripsTask
    graph: PlanGraph
    slack: int


def load_plan_set(
    domain: str | Path | None,
    problem: str | Path,
    roles: str | Path | None = None,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    time_limit_s: float | None = None,
    options: Collection[str] = (),
) -> PlanSetTask:
    """Read, ground and plan a task, without its geometry and model (see :func:`load_task`).

    Raises:
        PDDLError, RolesError, InputFileError: bad input files.
        UnsolvableError: the goal is unreachable, or a bound of the search was hit.
    """
    pddl, roles_path, task_roles = _read_pddl_and_roles(domain, problem, roles)
    return _plan(pddl, roles_path, task_roles, slack, max_states, time_limit_s, options)


def _read_pddl_and_roles(
    domain: str | Path | None, problem: str | Path, roles: str | Path | None
) -> tuple[PddlTask, Path, Roles]:
    """The PDDL task, the roles file's path and its roles."""
    domain_path = Path(domain) if domain is not None else domain_beside(problem)
    pddl = read_task(domain_path, problem)
    folder = pddl.domain_path.resolve().parent
    roles_path = Path(roles) if roles is not None else folder / ROLES_FILENAME
    return pddl, roles_path, read_roles(roles_path, pddl.action_parameters())


def _plan(
    pddl: PddlTask,
    roles_path: Path,
    roles: Roles,
    slack: int,
    max_states: int,
    time_limit_s: float | None,
    options: Collection[str],
) -> PlanSetTask:
    """Ground the task and build its plan graph.

    Raises:
        UnsolvableError: the goal is unreachable, or a bound of the search was hit.
    """
    strips = ground(pddl, roles)
    result = build_plan_graph(
        strips, slack=slack, max_states=max_states, time_limit_s=time_limit_s, options=options
    )
    if result.status is not PlanningStatus.SOLVED or result.graph is None:
        raise UnsolvableError(result.message, pddl.problem_path)
    files = TaskFiles(
        domain=pddl.domain_path.resolve(),
        problem=pddl.problem_path.resolve(),
        roles=roles_path.resolve(),
        geometry=None,
        params=None,
    )
    return PlanSetTask(files, pddl, roles, strips, result.graph, slack)


def __getattr__(name: str) -> Any:
    """``Geometry`` and ``read_geometry`` live in :mod:`glide_plan.task.object_geometry`."""
    if name in ("Geometry", "read_geometry"):
        from glide_plan.task import object_geometry as geometry

        return getattr(geometry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
