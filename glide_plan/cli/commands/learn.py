"""``glide learn``: learn each grounded instance's appearance from images of the scene."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import command_app, reports_errors
from perception.errors import OptionError


def register(app: typer.Typer) -> None:
    """Add ``glide learn`` to the ``glide`` app."""

    @app.command()
    @reports_errors
    def learn(
        grounded: Annotated[Path, typer.Argument(help="Grounded plan JSON (from glide ground).")],
        out: Annotated[Path, typer.Option("--out", help="Folder to write.")],
        image: Annotated[
            list[Path] | None,
            typer.Option("--image", help="Image of the table before the demo (repeatable)."),
        ] = None,
        camera: Annotated[
            list[Path] | None,
            typer.Option(
                "--camera",
                help="Camera file (TOML/JSON: intrinsics, pose in the table frame): one for "
                "all images, or one per --image.",
            ),
        ] = None,
        frames: Annotated[
            Path | None,
            typer.Option(
                "--frames",
                help="Scene-frames folder: the eye tracker's frames with their head poses "
                "(camera.toml, frames.csv; see docs/guide/appearance.md).",
            ),
        ] = None,
        fixations: Annotated[
            Path | None,
            typer.Option("--fixations", help="Fixation program (default: the plan's)."),
        ] = None,
        attributes: Annotated[
            Path | None,
            typer.Option(
                "--attributes",
                help='Declared colours (TOML: [colour] blue-1 = "blue"); each must be seen.',
            ),
        ] = None,
    ) -> None:
        """Learn what each grounded instance looks like: colour, size, mean crop, Fig. 8."""
        from glide_plan.learning.appearance_job import (
            check_declared_colours,
            learn_appearances,
            write_learnt,
        )
        from glide_plan.learning.learnt_file import read_declared_colours

        image, camera = image or [], camera or []
        if not image and frames is None:
            raise OptionError("give --image with --camera (a static camera), or --frames")
        if image and len(camera) not in (1, len(image)):
            raise OptionError(
                f"give one --camera for all images or one per --image "
                f"({len(image)} images, {len(camera)} cameras)"
            )
        if camera and not image:
            raise OptionError("--camera goes with --image")
        pairs = list(zip(image, camera * len(image) if len(camera) == 1 else camera, strict=True))
        declared = read_declared_colours(attributes) if attributes is not None else {}
        job = learn_appearances(grounded, pairs, fixations, frames=frames)
        check_declared_colours(job, declared, attributes or "")
        write_learnt(out, job)
        learnt = [i for i in job.model.instances.values() if i.status == "learnt"]
        n = len(job.views)
        typer.echo(
            f"learnt {len(learnt)} of {len(job.model.instances)} instances from "
            f"{n} image{'s' if n != 1 else ''} -> {out}",
            err=True,
        )


#: ``glide learn`` alone: the app the ``glide`` group loads when the command is invoked.
app = command_app()
register(app)
