"""``glide execute``: a grounded plan as robot targets, executed by a backend."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import (
    EXIT_ROBOT_FAILED,
    DomainOpt,
    FrameIdOpt,
    MaxSigmaOpt,
    ObjectSizeOpt,
    RolesOpt,
    TablePoseOpt,
    command_app,
    is_stdout,
    reports_errors,
    write_document,
)
from perception.errors import OptionError

app = command_app()


class Backend(enum.StrEnum):
    """Robot backends."""

    dry_run = "dry-run"
    pybullet = "pybullet"
    mujoco = "mujoco"


@app.command("execute")
@reports_errors
def execute(
    grounded: Annotated[
        Path | None,
        typer.Argument(
            help="Grounded plan JSON (from glide ground), or the folder of glide ground A B ... "
            "(its demo-0.json at its fused.json). Not with --follow."
        ),
    ] = None,
    backend: Annotated[Backend, typer.Option("--backend", help="Robot backend.")] = Backend.dry_run,
    scene: Annotated[
        Path | None, typer.Option("--scene", help="Objects on the table (scene.json).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the targets (JSON; - : stdout).")
    ] = None,
    strict: Annotated[
        bool, typer.Option("--strict", help="Refuse steps whose instance is too uncertain.")
    ] = False,
    max_sigma: MaxSigmaOpt = None,
    table_pose: TablePoseOpt = None,
    frame_id: FrameIdOpt = "world",
    object_size: ObjectSizeOpt = None,
    no_refine: Annotated[
        bool, typer.Option("--no-refine", help="simulators: act on the grounded positions only.")
    ] = False,
    map_file: Annotated[
        Path | None,
        typer.Option(
            "--map",
            help="fused.json of glide ground A B ...: act on the plan at the map's places.",
        ),
    ] = None,
    follow: Annotated[
        Path | None,
        typer.Option(
            "--follow",
            help="Act on the updates glide live writes (JSONL) as they come: commit to a step "
            "once a later one is under way with --threshold; stops at glide live's end record "
            "(the rest of the final plan), a line 'end' or after --idle-timeout seconds "
            "without a new line. Needs --problem; dry-run only.",
        ),
    ] = None,
    problem: Annotated[
        Path | None, typer.Option("--problem", "-p", help="--follow: the PDDL problem file.")
    ] = None,
    domain: DomainOpt = None,
    roles: RolesOpt = None,
    threshold: Annotated[
        float,
        typer.Option(
            "--threshold",
            min=0.0,
            max=1.0,
            help="--follow: the step_p a later step needs before the steps before it are acted on.",
        ),
    ] = 0.9,
    idle_timeout: Annotated[
        float,
        typer.Option(
            "--idle-timeout", min=0.1, max=3600.0, help="--follow: stop after S idle seconds."
        ),
    ] = 5.0,
) -> None:
    """Turn a grounded plan into robot pick/place targets and execute them.

    With --follow, act on glide live's updates while the person works: one line per
    committed step (its index, text, when it was committed, its targets).

    Exit code 3: the robot failed a step (the input was fine).
    """
    import json

    from glide_plan.execution.at_map import read_plan_for_robot
    from glide_plan.execution.backends import execute as run_targets
    from glide_plan.execution.targets import make_targets, robot_frame, sizes_of
    from grounding.demos.demo_folder import read_scene

    if follow is not None:
        if grounded is not None or map_file is not None:
            raise OptionError("--follow reads glide live's updates: give no GROUNDED file or --map")
        if backend is not Backend.dry_run:
            raise OptionError("--follow runs on --backend dry-run only")
        if problem is None:
            raise OptionError("--follow needs --problem (the task the updates are steps of)")
        _follow(
            follow,
            problem,
            domain,
            roles,
            threshold,
            idle_timeout,
            scene,
            table_pose,
            frame_id,
            object_size,
            max_sigma,
            strict,
            out,
        )
        return
    if grounded is None:
        raise OptionError("give a GROUNDED plan file (or --follow UPDATES)")
    plan_file = read_plan_for_robot(grounded, map_file)
    scene_model = read_scene(scene) if scene is not None else None
    world_from_table, robot = robot_frame(scene_model, table_pose)
    targets = make_targets(
        plan_file,
        world_from_table,
        sizes_of(plan_file, object_size),
        frame_id=frame_id,
        max_sigma_m=max_sigma,
        strict=strict,
        robot=robot,
    )
    # the robot's place is known from the scene or the table pose (without either, the
    # targets are in the table frame and reach is not checked)
    placed = scene_model is not None or table_pose is not None
    report = run_targets(
        targets, backend.value, scene_model, refine=not no_refine, check_reach=placed
    )
    text = targets.model_dump_json(indent=2) + "\n"
    if out is not None:
        write_document(out, text)
    for flagged in targets.uncertain_steps:
        typer.echo(
            f"warning: step {flagged} is uncertain (instance 1-sigma above --max-sigma)", err=True
        )
    if backend is Backend.dry_run:
        if not placed:
            typer.echo(
                "note: reach not checked: the robot's place is unknown (give --scene or "
                "--table-pose)",
                err=True,
            )
        where = "" if out is None else f" -> {'stdout' if is_stdout(out) else out}"
        typer.echo(f"{len(targets.targets)} targets{where}", err=True)
        if out is None:
            typer.echo(text, nl=False)
        return
    for o in report.steps:
        status = "ok  " if o.success else "FAIL"
        typer.echo(
            f"step {o.step:2d} {o.kind:5s} {o.object:12s} {status} {o.message}", err=is_stdout(out)
        )
    post = plan_file.posterior
    tied = post.map_ties or post.map_class_size or 1
    if tied > 1:  # the robot acted on the grounded instances, not on their names
        what = "gaze and appearance" if plan_file.parameters.get("appearance") else "gaze"
        orbits = (
            f" ({post.map_orbits} up to renaming interchangeable objects)"
            if post.map_orbits is not None
            else ""
        )
        typer.echo(
            f"note: names ambiguous: {what} cannot tell this plan from {tied - 1} other(s)"
            f"{orbits}; the robot executed the demonstrated sequence of positions, on the "
            "objects found there",
            err=True,
        )
    typer.echo(
        json.dumps(
            {
                "success": report.success,
                "names_ambiguous": tied > 1,
                "message": report.message,
                "stacks": report.stacks,
                "wall_s": round(report.wall_s, 2),
                "sim_s": round(report.sim_s, 2),
            }
        ),
        err=is_stdout(out),
    )
    if not report.success:
        raise typer.Exit(EXIT_ROBOT_FAILED)


def _follow(
    updates: Path,
    problem: Path,
    domain: Path | None,
    roles: Path | None,
    threshold: float,
    idle_timeout_s: float,
    scene: Path | None,
    table_pose: str | None,
    frame_id: str,
    object_size: float | None,
    max_sigma: float | None,
    strict: bool,
    out: Path | None,
) -> None:
    """``--follow``: commit to the steps of glide live's updates on the dry-run backend."""
    from glide_plan.execution.backends import execute as run_targets
    from glide_plan.execution.follow import (
        Commit,
        commit_line,
        committed_plan,
        follow_updates,
        task_geometry,
        task_steps,
    )
    from glide_plan.execution.targets import robot_frame
    from glide_plan.task.loading import load_task
    from grounding.demos.demo_folder import read_scene

    task = load_task(domain, problem, roles)
    scene_model = read_scene(scene) if scene is not None else None
    world_from_table, robot = robot_frame(scene_model, table_pose)
    sizes, shapes, containers = task_geometry(task, object_size)
    err = is_stdout(out)
    placed = scene_model is not None or table_pose is not None
    options = {
        "frame_id": frame_id,
        "max_sigma_m": max_sigma,
        "strict": strict,
        "robot": robot,
        "shapes": shapes,
        "containers": containers,
    }

    def show(commit: Commit) -> None:
        step = committed_plan([commit], world_from_table, sizes, **options)
        run_targets(step, "dry-run", scene_model, check_reach=placed)
        typer.echo(commit_line(commit), err=err)

    follower = follow_updates(
        updates,
        task_steps(task),
        threshold=threshold,
        idle_timeout_s=idle_timeout_s,
        world_from_table=world_from_table,
        sizes=sizes,
        on_commit=show,
        on_warning=lambda line: typer.echo(line, err=True),
        plan_set=task.plan_set,
        **options,  # type: ignore[arg-type]
    )
    plan = committed_plan(follower.commits, world_from_table, sizes, **options)
    if out is not None:
        write_document(out, plan.model_dump_json(indent=2) + "\n")
    where = "" if out is None else f" -> {'stdout' if err else out}"
    typer.echo(
        f"{len(follower.commits)} steps committed, {len(plan.targets)} targets{where}", err=True
    )
    for flagged in plan.uncertain_steps:
        typer.echo(
            f"warning: step {flagged} is uncertain (instance 1-sigma above --max-sigma)", err=True
        )
    if not placed:
        typer.echo(
            "note: reach not checked: the robot's place is unknown (give --scene or --table-pose)",
            err=True,
        )
