"""How an API parameter is spelled on the command line.

The lower layers name a parameter by its Python name (``GlideError(..., parameter="table")``);
only the CLI knows the option a user typed. :func:`flag_for` maps one to the other and
:func:`message_for` renders an error with it, so ``glide`` says ``--table-radius`` where
a notebook user reads ``table=``.
"""

from __future__ import annotations

from perception.errors import GlideError

# Parameters of perception's API, by the option that sets them.
_PERCEPTION: dict[str, str] = {
    # the table outline (perception.geometry.table.parse_table; a table= argument)
    "table": "--table-radius R (metres) or --table-rect XMIN,YMIN,XMAX,YMAX",
    "table_radius_m": "--table-radius",
    "table_rect": "--table-rect",
    # importing a recording (perception.recordings, perception.gaze3d.import_on_table)
    "out_dir": "--out",
    "fixations": "--fixations",
    "viewing_distance_m": "--viewing-distance",
    "surface_size": "--surface-size W,H",
    "surface_origin": "--surface-origin X,Y",
    "surface_angle_deg": "--surface-angle",
    "surface_name": "--surface",
    "section": "--section",
    "intrinsics": "--intrinsics",
    "any_intrinsics": "--any-intrinsics",
    # tobii-pro-lab: where the Glasses export's camera model and scene video are
    "camera": "--camera",
    "recording": "--recording",
    "video": "--video",
    "markers": "--markers",
    "max_gap_frames": "--max-gap-frames",
    "max_reproj_px": "--max-reproj-px",
}

# Parameters of grounding's API, by the option that sets them.
_GROUNDING: dict[str, str] = {
    "beam": "--beam N",
    "estimate": "--estimate",
    "method": "--method",
    "places": "--places",
}

# Parameters of glide_plan's jobs and task loading, by the option that sets them.
_GLIDE_PLAN: dict[str, str] = {
    "domain": "--domain",
    "fixations_path": "--fixations",
    "grounded_dir": "--grounded-dir",
    "images": "--image with its --camera, or --frames",
    "keep_out_m": "--keep-out",
    "max_sigma_m": "--max-sigma",
    "object_size_m": "--object-size",
    "plan_index": "--plan-index",
    "scheduler": "--scheduler",
    "slack": "--slack",
    "table_pose": "--table-pose",
    "time_limit_s": "glide --time-limit SECONDS",
}

FLAG_FOR_PARAMETER: dict[str, str] = {**_PERCEPTION, **_GROUNDING, **_GLIDE_PLAN}


def flag_for(parameter: str) -> str:
    """The command-line option that sets the API parameter ``parameter``.

    Args:
        parameter: a Python parameter name, e.g. ``"table"``.

    Returns:
        The option, e.g. ``"--table-radius"``; ``parameter`` spelled as an option
        (``--`` and dashes for underscores) when no entry names it.
    """
    return FLAG_FOR_PARAMETER.get(parameter, "--" + parameter.replace("_", "-"))


def message_for(err: GlideError) -> str:
    """The one line the CLI prints for ``err``: its parameter, if any, as its option."""
    if err.parameter is None:
        return err.render()
    return err.render(flag_for(err.parameter))
