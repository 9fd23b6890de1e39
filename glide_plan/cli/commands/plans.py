"""``glide plans``: list, count or sample the plan set P_T of a task."""

from __future__ import annotations

import sys
from typing import Annotated, Any

import typer

from glide_plan.cli import limits as lim
from glide_plan.cli.support import (
    DomainOpt,
    ProblemOpt,
    RolesOpt,
    SlackOpt,
    command_app,
    progress_bar,
    reports_errors,
)
from perception.errors import OptionError

app = command_app()


#: Plans listed without --limit at most; more must be asked for explicitly.
MAX_LIST_WITHOUT_LIMIT = 1000
#: The state bound of the plan-set search (as glide_plan.planning.search.DEFAULT_MAX_STATES,
#: written here so that --help does not import the planner).
DEFAULT_MAX_STATES = 2_000_000
#: The options of this command a refusal of the plan-set search may advise.
PLANS_OPTIONS = ("--max-states", "--slack")


@app.command("plans")
@reports_errors
def plans(
    problem: ProblemOpt,
    domain: DomainOpt = None,
    count: Annotated[bool, typer.Option("--count", help="Print only the number of plans.")] = False,
    limit: Annotated[
        int | None,
        typer.Option("--limit", min=1, max=lim.MAX_LIST_LIMIT, help="List at most N plans."),
    ] = None,
    slack: SlackOpt = 0,
    sample: Annotated[
        int | None,
        typer.Option(
            "--sample", min=1, max=lim.MAX_PLAN_SAMPLES, help="Draw N plans uniformly at random."
        ),
    ] = None,
    seed: Annotated[
        int, typer.Option("--seed", min=0, max=lim.MAX_SEED, help="Seed of --sample.")
    ] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Write the plans as JSON.")] = False,
    roles: RolesOpt = None,
    max_states: Annotated[
        int,
        typer.Option(
            "--max-states", min=1, max=lim.MAX_STATES, help="Give up after this many states."
        ),
    ] = DEFAULT_MAX_STATES,
) -> None:
    """List the plan set P_T of a task as (action object location) steps.

    Without a roles file (none given, none beside the domain) each step is its
    grounded PDDL action.
    """
    from glide_plan.task.loading import load_plan_set

    # only on a terminal: listing plans into a pipe loads no rich
    with progress_bar("grounding the PDDL task", enabled=sys.stderr.isatty()) as progress:
        task = load_plan_set(
            domain,
            problem,
            roles,
            slack=slack,
            max_states=max_states,
            options=PLANS_OPTIONS,
            progress=progress,
        )
    graph = task.graph
    total = graph.count()
    has_roles = task.roles is not None
    costs: list[float | None] | None = None
    if task.strips.has_costs:
        costs = [op.cost for op in graph.task.operators]
    if count:
        typer.echo(f"{total}")
        return
    if sample is not None:
        import numpy as np

        rng = np.random.default_rng(seed)
        chosen = [graph.sample(rng) for _ in range(sample)]
        selection, status = "sample", "complete"
    else:
        if limit is None and total > MAX_LIST_WITHOUT_LIMIT:
            raise OptionError(
                f"{total:,} plans: too many to list; use --limit N, --sample N or --count",
                problem,
            )
        if not as_json:  # text: operator indices to cached step texts, one write
            _echo_plans(graph, limit, total, has_roles, costs)
            return
        listed = graph.list_plans(limit)
        chosen = listed.plans
        selection = "all" if listed.status.value == "complete" else "first"
        status = listed.status.value
    if as_json:
        from glide_plan.planning.plan_list import PlanListModel, StepModel

        cost_of = {op.name: op.cost for op in graph.task.operators}
        plan_costs = None
        if costs is not None:
            plan_costs = [sum(cost_of[s.pddl] or 0.0 for s in plan) for plan in chosen]
        model = PlanListModel(
            domain=str(task.files.domain),
            problem=str(task.files.problem),
            count=total,
            shortest_length=graph.shortest_length,
            slack=slack,
            selection=selection,
            status=status,
            seed=seed if sample is not None else None,
            plans=[[StepModel.of(s, has_roles, cost_of[s.pddl]) for s in plan] for plan in chosen],
            **({} if plan_costs is None else {"costs": plan_costs}),
        )
        typer.echo(model.model_dump_json(indent=2, exclude_unset=True))
        return
    for plan in chosen:
        text = " ".join(str(s) if has_roles else s.pddl for s in plan)
        if costs is not None:
            costed = {op.name: float(op.cost or 0.0) for op in graph.task.operators}
            text += f"  ; cost {_number(sum(costed[s.pddl] for s in plan))}"
        typer.echo(text)
    what = "sampled uniformly" if sample is not None else status
    typer.echo(
        f"# {len(chosen)} of {total:,} plans ({what}); shortest plan {graph.shortest_length} steps",
        err=True,
    )


def _number(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


def _echo_plans(
    graph: Any,
    limit: int | None,
    total: int,
    has_roles: bool = True,
    costs: list[float | None] | None = None,
) -> None:
    """Print up to ``limit`` plans of a plan graph, one per line, and the summary line.

    Each operator's step text is formatted once and the plans are written in one go
    (formatting every step of every plan was most of the listing's time). Without
    roles a step is its grounded action; with ``costs`` (per operator) each line ends
    with ``; cost C``.
    """
    texts = [str(op.step) if has_roles else op.name for op in graph.task.operators]
    lines: list[str] = []
    for ops in graph.iter_plan_ops():
        if limit is not None and len(lines) >= limit:
            break
        line = " ".join([texts[i] for i in ops])
        if costs is not None:
            line += f"  ; cost {_number(sum(costs[i] or 0.0 for i in ops))}"
        lines.append(line)
    if lines:
        typer.echo("\n".join(lines))
    status = "complete" if len(lines) == total else "truncated"
    shortest = graph.shortest_length
    typer.echo(
        f"# {len(lines)} of {total:,} plans ({status}); shortest plan {shortest} steps", err=True
    )
