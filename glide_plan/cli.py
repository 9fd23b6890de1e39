"""The ``glide`` command line: parse, call one library function, render.

A :class:`~perception.errors.GlideError` becomes one line on stderr and exit code 1;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from perception.errors import GlideError, OptionError

app = typer.Typer(
    name="glide",
    help="GLIDE: ground PDDL plan symbols to table-top instances from eye-tracking demos.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])

#: Plans listed without --limit at most; more must be asked for explicitly.
MAX_LIST_WITHOUT_LIMIT = 1000


def reports_errors(func: F) -> F:
    """Turn a GlideError raised by ``func`` into one line on stderr and exit 1."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except GlideError as err:
            typer.echo(f"glide: {err}", err=True)
            raise typer.Exit(1) from None

    return wrapper  # type: ignore[return-value]


@app.callback()
def main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress details.")] = False,
) -> None:
    """GLIDE command line."""
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )


DomainArg = Annotated[Path, typer.Argument(help="PDDL domain file.")]
ProblemArg = Annotated[Path, typer.Argument(help="PDDL problem file.")]
RolesOpt = Annotated[
    Path | None, typer.Option("--roles", help="Roles file [default: roles.toml beside DOMAIN].")
]
SlackOpt = Annotated[
    int, typer.Option("--slack", min=0, help="Admit plans up to K steps longer than the shortest.")
]


@app.command()
@reports_errors
def plans(
    domain: DomainArg,
    problem: ProblemArg,
    count: Annotated[bool, typer.Option("--count", help="Print only the number of plans.")] = False,
    limit: Annotated[
        int | None, typer.Option("--limit", min=1, help="List at most N plans.")
    ] = None,
    slack: SlackOpt = 0,
    sample: Annotated[
        int | None, typer.Option("--sample", min=1, help="Draw N plans uniformly at random.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of --sample.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Write the plans as JSON.")] = False,
    roles: RolesOpt = None,
) -> None:
    """List the plan set P_T of a task as (action object location) steps."""
    import numpy as np

    from glide_plan.planner import load_plan_set
    from glide_plan.plans_json import PlanListModel, StepModel

    loaded = load_plan_set(domain, problem, roles, slack=slack)
    graph = loaded.graph
    total = graph.count()
    if count:
        typer.echo(f"{total}")
        return
    if sample is not None:
        rng = np.random.default_rng(seed)
        chosen = [graph.sample(rng) for _ in range(sample)]
        selection, status = "sample", "complete"
    else:
        if limit is None and total > MAX_LIST_WITHOUT_LIMIT:
            raise OptionError(
                f"{total:,} plans: too many to list; use --limit N, --sample N or --count",
                problem,
            )
        listed = graph.list_plans(limit)
        chosen = listed.plans
        selection = "all" if listed.status.value == "complete" else "first"
        status = listed.status.value
    if as_json:
        model = PlanListModel(
            domain=str(domain),
            problem=str(problem),
            count=total,
            shortest_length=graph.shortest_length,
            slack=slack,
            selection=selection,  # type: ignore[arg-type]
            status=status,  # type: ignore[arg-type]
            seed=seed if sample is not None else None,
            plans=[[StepModel.of(s) for s in plan] for plan in chosen],
        )
        typer.echo(model.model_dump_json(indent=2))
        return
    for plan in chosen:
        typer.echo(" ".join(str(s) for s in plan))
    what = "sampled uniformly" if sample is not None else status
    typer.echo(
        f"# {len(chosen)} of {total:,} plans ({what}); shortest plan {graph.shortest_length} steps",
        err=True,
    )
