"""``glide fit``: learn the model parameters from labelled demonstrations."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import (
    Method,
    MethodOpt,
    ParamsOpt,
    command_app,
    is_stdout,
    params_model,
    reports_errors,
    write_document,
)
from perception.errors import OptionError

app = command_app()


@app.command("fit")
@reports_errors
def fit(
    folder: Annotated[
        Path, typer.Argument(help="Labelled demos (fixations.csv with a label column).")
    ],
    out: Annotated[Path, typer.Option("--out", help="Parameter JSON to write (- : stdout).")],
    method: MethodOpt = Method.exact,
    params: ParamsOpt = None,
    role_prior: Annotated[
        bool, typer.Option("--role-prior", help="Also learn where each role's fixations fall.")
    ] = False,
    only: Annotated[
        str | None,
        typer.Option(
            "--only",
            help="Keep only these fitted parameters (comma list of dotted names such as "
            "likelihood.lambda_m_m), the rest from --params.",
        ),
    ] = None,
) -> None:
    """Learn lambda_m, lambda_s and the robust model's parameters from labelled demos."""
    from glide_plan.jobs.demo_jobs import fit as fit_demos
    from grounding.methods.registry import DEFAULT_PARAMS
    from grounding.model.params import value_at, with_values

    loaded = params_model(params)
    base = loaded if loaded is not None else DEFAULT_PARAMS[method.value]
    report = fit_demos(folder, base, role_prior=role_prior)
    p = report.params
    if only is not None:
        names = [n.strip() for n in only.split(",") if n.strip()]
        try:
            p = with_values(base, {n: value_at(report.params, n) for n in names})
        except KeyError as err:
            raise OptionError(f"--only: unknown parameter '{err.args[0]}'") from None
    write_document(out, p.model_dump_json(indent=2) + "\n")
    typer.echo(
        f"lambda_m = {p.likelihood.lambda_m_m * 100:.3f} cm, "
        f"lambda_s = {p.likelihood.lambda_s_m * 100:.3f} cm ({p.likelihood.kind} likelihood) "
        f"from {report.n_item_pairs} item and "
        f"{report.n_transition_pairs} transition steps in {report.n_dwells} dwells -> "
        f"{'stdout' if is_stdout(out) else out}",
        err=True,
    )
