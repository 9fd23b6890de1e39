"""Many demonstrations as independent tasks: serially, or on a Dask cluster.

A lab's corpus (hundreds of recordings) is evaluated demo by demo; each demo is one
task (read its truth, ground it, score it) that needs only its folder and the
model. :func:`evaluate_corpus` runs them in this process, on a local Dask cluster (one
worker process per core), or on an existing cluster given by its scheduler's address
(``dask scheduler`` and ``dask worker ADDRESS`` started by hand or by a batch
system; the workers need GLIDE installed and the demo folders at the same paths).
Results come back in the folders' order whatever order the tasks finish in, so a
distributed run reports exactly what the serial run reports. A demo that fails is
reported by its folder and its one-line error; the others go on.

Dask (``dask.distributed``) is the optional extra ``cluster``
(``pip install 'glide[cluster]'``); it is imported only when a cluster is asked for.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from glide_plan.demos import TaskCache, demo_dirs
from grounding.evaluate import DemoScore
from grounding.methods import MethodName
from grounding.params import ModelParams
from perception.errors import GlideError, OptionError

logger = logging.getLogger(__name__)

Progress = Callable[[int, int], None]

#: ``scheduler`` values that are not an address: this process, or a local cluster.
SERIAL, LOCAL = "serial", "local"


@dataclass(frozen=True)
class DemoOutcome:
    """One demonstration of a corpus run.

    Attributes:
        folder: the demo folder.
        score: its score against its truth (``None`` if it failed).
        grounded_json: its grounded-plan file text (task paths absolute; ``None`` if
            it failed).
        error: the one-line error of a failed demo (``None`` if it succeeded).
    """

    folder: Path
    score: DemoScore | None
    grounded_json: str | None
    error: str | None = None


#: Tasks loaded in this process (a worker keeps its own across the demos it runs).
_TASKS = TaskCache()


def evaluate_one(
    folder: Path, method: MethodName, params: ModelParams | None, beam: int | None, samples: int
) -> DemoOutcome:
    """Ground and score one demo (the task a worker runs); a GlideError is its outcome."""
    from glide_plan.grounder import ground, grounded_for
    from grounding.demo import read_truth
    from grounding.evaluate import score_demo

    try:
        truth = read_truth(folder / "truth.json")
        task = _TASKS.of(truth, folder)
        result = ground(
            task,
            folder / "fixations.csv",
            truth.table.outline(),
            method,
            params,
            beam=beam,
            samples=samples,
        )
        score = score_demo(result.grounding, truth, task.steps_of(truth.plan))
    except GlideError as err:
        return DemoOutcome(folder, None, None, str(err))
    text = grounded_for(result.model, None).model_dump_json(indent=2) + "\n"
    return DemoOutcome(folder, score, text)


def _client(scheduler: str, workers: int | None) -> Any:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:
        raise OptionError(
            "a Dask cluster needs dask.distributed: pip install 'glide[cluster]'"
        ) from err
    if scheduler == LOCAL:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.WARNING,
        )
        return Client(cluster)
    try:
        return Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as err:
        raise OptionError(f"--scheduler {scheduler}: cannot connect ({err})") from err


def run_tasks(
    func: Callable[..., DemoOutcome],
    folders: Sequence[Path],
    args: tuple[Any, ...],
    scheduler: str = SERIAL,
    workers: int | None = None,
    progress: Progress | None = None,
) -> list[DemoOutcome]:
    """``func(folder, *args)`` for every folder, in their order.

    Args:
        func: a module-level function (a worker imports it by name).
        folders: the demo folders.
        args: the other arguments, the same for every folder.
        scheduler: ``"serial"`` (this process), ``"local"`` (a local cluster of
            ``workers`` processes, default one per core) or a scheduler address
            (``tcp://host:8786``).
        workers: local-cluster size.
        progress: called as ``progress(done, total)`` as demos finish.
    """
    total = len(folders)
    if scheduler == SERIAL:
        out = []
        for i, folder in enumerate(folders):
            out.append(func(folder, *args))
            if progress is not None:
                progress(i + 1, total)
        return out
    from dask.distributed import as_completed

    client = _client(scheduler, workers)
    try:
        futures = client.map(func, list(folders), *[[a] * total for a in args], pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[DemoOutcome | None] = [None] * total
        for done, (future, value) in enumerate(
            as_completed(futures, with_results=True, raise_errors=False), start=1
        ):
            i = index[future.key]
            if future.status == "error":
                err = future.exception()
                value = DemoOutcome(folders[i], None, None, f"{type(err).__name__}: {err}")
            results[i] = value
            if progress is not None:
                progress(done, total)
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None and scheduler == LOCAL:
            cluster.close()
    return [r for r in results if r is not None]


def evaluate_corpus(
    folder: str | Path,
    method: MethodName = "exact",
    params: ModelParams | None = None,
    *,
    beam: int | None = None,
    samples: int = 10_000,
    scheduler: str = SERIAL,
    workers: int | None = None,
    progress: Progress | None = None,
) -> list[DemoOutcome]:
    """Ground and score every demonstration under ``folder`` as independent tasks.

    Args:
        folder: a demo folder, or a folder of them.
        method: the inference method.
        params: the model (default: each task's).
        beam: ``exact``: the plan posterior's beam width.
        samples: ``is``: importance samples.
        scheduler: ``"serial"``, ``"local"`` or a Dask scheduler address
            (:func:`run_tasks`).
        workers: local-cluster size (default: one per core).
        progress: called as ``progress(done, total)``.

    Returns:
        One :class:`DemoOutcome` per demo, in folder order (failed demos included).

    Raises:
        InputFileError: no demonstrations under ``folder``.
        OptionError: Dask is not installed, or the scheduler cannot be reached.
    """
    dirs = demo_dirs(folder)
    return run_tasks(
        evaluate_one, dirs, (method, params, beam, samples), scheduler, workers, progress
    )


def write_grounded_dir(out: Path, root: Path, outcomes: Sequence[DemoOutcome]) -> int:
    """Write each succeeded demo's grounded plan to ``out/<demo path>/grounded.json``.

    The folder is written beside ``out`` under a temporary name and renamed into
    place, so a failed write leaves nothing. Returns the number of files written.

    Raises:
        OptionError: ``out`` exists already.
    """
    if out.exists():
        raise OptionError(f"--grounded-dir {out}: exists already (choose a new folder)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    n = 0
    try:
        for o in outcomes:
            if o.grounded_json is None:
                continue
            rel = o.folder.resolve().relative_to(root.resolve())
            dest = tmp / rel / "grounded.json"
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(o.grounded_json, encoding="utf-8")
            n += 1
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return n
