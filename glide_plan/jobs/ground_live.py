"""Grounding while the person works: samples from a source, one update line each, the end.

:func:`run_live` feeds the rows of a source (:mod:`perception.fixations.stream`) to an
:class:`~grounding.methods.online.OnlineGrounder`, writes each update as one JSON line
as it comes (:class:`~perception.io.line_log.LineLog`: a consumer can follow the file),
and at the end of the stream returns the grounding, the same document ``glide ground``
writes (:func:`~glide_plan.jobs.ground_demo.document`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from glide_plan.jobs.ground_demo import GroundResult, document, exact_options_for
from glide_plan.task.loading import Task
from grounding.methods.online import OnlineGrounder
from grounding.model.params import ModelParams
from perception.errors import OptionError
from perception.fixations.stream import Row
from perception.geometry.table import TableOutline
from perception.io.line_log import LineLog


@dataclass(frozen=True)
class LiveRun:
    """What a live run did.

    Attributes:
        result: the final grounding and its file model.
        updates: how many update lines were written.
        compute_ms: each update's compute time (ms), shape ``(updates,)``.
        recomputed: the end was segmented offline (the sample rate changed while live).
    """

    result: GroundResult
    updates: int
    compute_ms: np.ndarray
    recomputed: bool


def run_live(
    task: Task,
    rows: Iterable[Row],
    table: TableOutline,
    out: str | Path,
    params: ModelParams | None = None,
    lag_s: float = 0.0,
    source: str = "<stream>",
    places: str | Path | None = None,
    use_places: bool = True,
    beam: int | None = None,
) -> LiveRun:
    """Ground a stream of samples online, writing an update line per prepared sample.

    Args:
        task: the task.
        rows: ``(t_s, x_m, y_m)`` samples in the order they come.
        table: the table outline.
        out: the JSON Lines file of updates (written as they come).
        params: the model (default: the task's shipped one, else GLIDE's robust model).
        lag_s: the smoother's lag (s).
        source: the stream's name for messages.
        places: a known-places file (online grounding refuses known places).
        use_places: ``False``: ignore the problem's known places.
        beam: keep this many merged plan states per plan-graph node (tasks too large
            for the exact plan posterior; the end is then the offline beam pass).

    Raises:
        GlideError: a bad row, a model online grounding cannot run, or a stream that
            cannot be grounded at its end.
    """
    task.require_steps()
    model_params = params if params is not None else task.params_for("exact")
    options = exact_options_for(task, places, use_places)
    if beam is not None:
        options = replace(options, beam=beam)
    grounder = OnlineGrounder(task.plan_set, table, model_params, options, lag_s, source)
    if Path(out).resolve() == Path(source).resolve():
        raise OptionError(f"--out is the stream being read ({source})")
    times: list[float] = []
    with LineLog(out) as log:
        for t, x, y in rows:
            update = grounder.feed(t, x, y)
            if update is not None:
                log.write(json.dumps(update.to_json(), separators=(",", ":")))
                times.append(update.compute_ms)
    grounding = grounder.finish()
    used = params is None and model_params is task.shipped_params
    record: dict[str, object] = {"estimate": "map", "beam": beam}
    model = document(task, grounding, grounder.as_read(), used, record)
    result = GroundResult(grounding, model, task)
    return LiveRun(result, len(times), np.array(times), grounder.recomputed)
