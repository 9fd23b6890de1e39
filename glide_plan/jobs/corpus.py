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
from typing import Any, TypeVar

from glide_plan.jobs.demo_jobs import TaskCache, demo_dirs, evaluate_demo
from grounding.demos.scoring import DemoScore
from grounding.methods.registry import MethodName
from grounding.model.params import ModelParams
from perception.errors import GlideError, OptionError

logger = logging.getLogger(__name__)

Progress = Callable[[int, int], None]
T = TypeVar("T")
R = TypeVar("R")

#: ``scheduler`` values that are not an address: this process, or a local cluster.
SERIAL, LOCAL = "serial", "local"

#: How long ``--scheduler ADDRESS`` waits for the scheduler before giving up, in s.
CONNECT_TIMEOUT_S = 10.0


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
    folder: Path,
    method: MethodName,
    params: ModelParams | None,
    beam: int | None,
    samples: int,
    places: Path | None = None,
) -> DemoOutcome:
    """Ground and score one demo (the task a worker runs); a GlideError is its outcome.

    ``places``: a known-places file (default: the problem's own, if it has one).
    """
    from glide_plan.jobs.ground_demo import grounded_for

    try:
        done = evaluate_demo(
            folder, _TASKS, method, params, beam=beam, samples=samples, places=places
        )
    except GlideError as err:
        return DemoOutcome(folder, None, None, str(err))
    text = grounded_for(done.result.model, None).model_dump_json(indent=2) + "\n"
    return DemoOutcome(folder, done.score, text)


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
        return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:g}s")
    except (OSError, TimeoutError) as err:
        raise OptionError(
            f"{{param}} {scheduler}: cannot connect ({err})", parameter="scheduler"
        ) from err


def chunked(items: Sequence[T], n_chunks: int) -> list[list[T]]:
    """``items`` in at most ``n_chunks`` contiguous chunks of nearly equal size."""
    n = max(1, min(n_chunks, len(items)))
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for i in range(n):
        stop = start + size + (1 if i < extra else 0)
        out.append(list(items[start:stop]))
        start = stop
    return [c for c in out if c]


def _run_chunk(
    func: Callable[..., R],
    items: Sequence[T],
    args: tuple[Any, ...],
    failed: Callable[[T, str], R],
) -> list[R]:
    """``func(item, *args)`` for each item of a chunk (a worker's task).

    An exception other than a GlideError (which ``func`` turns into its outcome)
    becomes the item's failed outcome, so one demo cannot take its chunk down.
    """
    out = []
    for item in items:
        try:
            out.append(func(item, *args))
        except Exception as err:  # reported by name, the others go on
            logger.exception("task %s failed", item)
            out.append(failed(item, f"{type(err).__name__}: {err}"))
    return out


def _failed_demo(folder: Path, error: str) -> DemoOutcome:
    return DemoOutcome(folder, None, None, error)


def _cluster_threads(client: Any) -> int:
    """Worker threads on the client's cluster (at least 1)."""
    workers = client.scheduler_info().get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))


def run_tasks(
    func: Callable[..., R],
    items: Sequence[T],
    args: tuple[Any, ...],
    scheduler: str = SERIAL,
    workers: int | None = None,
    progress: Progress | None = None,
    failed: Callable[[T, str], R] = _failed_demo,  # type: ignore[assignment]
    chunks_per_worker: int = 4,
) -> list[R]:
    """``func(item, *args)`` for every item, in their order.

    On a cluster the items go in chunks (about ``chunks_per_worker`` per worker
    thread, so that per-task overhead is paid per chunk, not per demo, while the
    chunks still balance across workers), and ``args`` is sent to the workers once.

    Args:
        func: a module-level function (a worker imports it by name).
        items: the demo folders (or other work items).
        args: the other arguments, the same for every item.
        scheduler: ``"serial"`` (this process), ``"local"`` (a local cluster of
            ``workers`` processes, default one per core) or a scheduler address
            (``tcp://host:8786``).
        workers: local-cluster size.
        progress: called as ``progress(done, total)`` as items finish.
        failed: the outcome of an item whose task raised (its one-line error).
        chunks_per_worker: chunks per worker thread on a cluster.
    """
    total = len(items)
    if scheduler == SERIAL:
        out = []
        for i, item in enumerate(items):
            out.append(func(item, *args))
            if progress is not None:
                progress(i + 1, total)
        return out
    from dask.distributed import as_completed

    client = _client(scheduler, workers)
    try:
        parts = chunked(items, chunks_per_worker * _cluster_threads(client))
        [shared] = client.scatter([args], broadcast=True)
        futures = client.map(
            _run_chunk, [func] * len(parts), parts, [shared] * len(parts), [failed] * len(parts),
            pure=False,
        )  # fmt: skip
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[list[R] | None] = [None] * len(parts)
        done = 0
        for future, value in as_completed(futures, with_results=True, raise_errors=False):
            i = index[future.key]
            if future.status == "error":  # the chunk itself failed (a lost worker)
                err = future.exception()
                value = [failed(item, f"{type(err).__name__}: {err}") for item in parts[i]]
            results[i] = value
            done += len(parts[i])
            if progress is not None:
                progress(done, total)
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None and scheduler == LOCAL:
            cluster.close()
    return [r for part in results if part is not None for r in part]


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
    places: str | Path | None = None,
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
        places: a known-places file for every demo (default: each problem's own).

    Returns:
        One :class:`DemoOutcome` per demo, in folder order (failed demos included).

    Raises:
        InputFileError: no demonstrations under ``folder``.
        OptionError: Dask is not installed, or the scheduler cannot be reached.
    """
    dirs = demo_dirs(folder)
    return run_tasks(
        evaluate_one,
        dirs,
        (method, params, beam, samples, None if places is None else Path(places)),
        scheduler,
        workers,
        progress,
    )


@dataclass(frozen=True)
class HeldOut:
    """One split of a leave-one-group-out run (a participant held out).

    Attributes:
        group: the held-out folder (its demos are scored).
        params: the model fitted on the other groups (``None`` if the fit failed).
        outcomes: its demos' outcomes under that model, in folder order.
        error: the one-line error of a failed fit (``None`` if it succeeded).
    """

    group: Path
    params: ModelParams | None
    outcomes: tuple[DemoOutcome, ...]
    error: str | None = None


def held_out_one(
    split: tuple[Path, tuple[Path, ...]],
    base: ModelParams,
    role_prior: bool,
    method: MethodName,
    beam: int | None,
    samples: int,
) -> HeldOut:
    """Fit on the other groups, then ground and score the held-out one (a worker's task)."""
    from glide_plan.jobs.demo_jobs import fit

    group, others = split
    try:
        params = fit(list(others), base, role_prior=role_prior).params
    except GlideError as err:
        return HeldOut(group, None, (), str(err))
    outcomes = tuple(evaluate_one(d, method, params, beam, samples) for d in demo_dirs(group))
    return HeldOut(group, params, outcomes)


def _failed_split(split: tuple[Path, tuple[Path, ...]], error: str) -> HeldOut:
    return HeldOut(split[0], None, (), error)


def leave_one_group_out(
    groups: Sequence[Path],
    base: ModelParams,
    *,
    role_prior: bool = False,
    method: MethodName = "exact",
    beam: int | None = None,
    samples: int = 10_000,
    scheduler: str = SERIAL,
    workers: int | None = None,
    progress: Progress | None = None,
) -> list[HeldOut]:
    """Leave-one-group-out fits (e.g. one participant out): a task per held-out group.

    Each task fits the model on every other group's labelled demos
    (:func:`glide_plan.jobs.demo_jobs.fit`), then grounds and scores the held-out group's demos
    with it. Tasks take seconds, not milliseconds, so they spread well on a cluster.

    Args:
        groups: the group folders (each a folder of demos), at least two.
        base: the model whose switches the fits keep.
        role_prior: also learn where each role's fixations fall.
        method: the inference method of the scoring.
        beam: ``exact``: the plan posterior's beam width.
        samples: ``is``: importance samples.
        scheduler: ``"serial"``, ``"local"`` or a Dask scheduler address
            (:func:`run_tasks`).
        workers: local-cluster size (default: one per core).
        progress: called as ``progress(done, total)`` as splits finish.

    Returns:
        One :class:`HeldOut` per group, in the given order.

    Raises:
        OptionError: fewer than two groups, Dask is not installed, or the scheduler
            cannot be reached.
    """
    if len(groups) < 2:
        raise OptionError(f"leave-one-group-out needs two groups or more, got {len(groups)}")
    splits = [(g, tuple(o for o in groups if o != g)) for g in groups]
    args = (base, role_prior, method, beam, samples)
    return run_tasks(
        held_out_one, splits, args, scheduler, workers, progress, _failed_split, len(splits)
    )


def write_grounded_dir(out: Path, root: Path, outcomes: Sequence[DemoOutcome]) -> int:
    """Write each succeeded demo's grounded plan to ``out/<demo path>/grounded.json``.

    The folder is written beside ``out`` under a temporary name and renamed into
    place, so a failed write leaves nothing. Returns the number of files written.

    Raises:
        OptionError: ``out`` exists already.
    """
    if out.exists():
        raise OptionError(
            f"{{param}} {out}: exists already (choose a new folder)", parameter="grounded_dir"
        )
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
