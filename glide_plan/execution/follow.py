"""Acting on ``glide live`` updates as they come: an assistant that commits to done steps.

:func:`follow_updates` reads the JSON Lines file ``glide live --out`` writes while a
person works (one update per line; it stops at a line ``end`` or after an idle
timeout, as ``glide live --follow`` does). A step ``i`` is committed once a later step
is under way with probability ``step_p`` at least the threshold and the update's plan
so far (``prefix``) agrees on the steps committed before: steps are committed in order,
each once. At ``glide live``'s end record (``"end": true``, the stream has ended) the
rest of its final plan is committed, with its final instances; at a bare line ``end``
(the person is done) the rest of the last update's plan, with the steps only one plan
of the task goes on with (a last look not yet reported). Following stops there. A
committed step's pick/place targets come from that update's instance means, with the
world state of the steps committed before it
(:func:`~glide_plan.execution.targets.targets_of_steps`). A later prefix that revises
a committed step is reported, not undone.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from glide_plan.execution.targets import Target, TargetPlan, sizes_from, targets_of_steps
from grounding.model.plan_protocol import PlanSet, Step
from grounding.report.grounded_plan import GeometryRecord, GroundedStep, Instance
from perception.errors import InputFileError
from perception.fixations.stream import END_MARKER
from perception.geometry.robot_base import RobotPose
from perception.geometry.shapes import ObjectShape

if TYPE_CHECKING:
    from glide_plan.task.loading import Task


@dataclass(frozen=True)
class Update:
    """The fields of one update line the robot acts on.

    Attributes:
        line: the line's number in the file (1-based).
        t_s: the sample's time on the demo clock (s).
        step: index of the step under way.
        step_p: its probability.
        prefix: the MAP plan so far, step texts ``(action object location)``.
        instances: instance beliefs by name (table frame; mean m, covariance m²).
    """

    line: int
    t_s: float
    step: int
    step_p: float
    prefix: tuple[str, ...]
    instances: dict[str, Instance]


@dataclass(frozen=True)
class EndRecord:
    """The last line ``glide live`` writes: the stream has ended, the final plan.

    Attributes:
        line: the line's number in the file (1-based).
        t_s: the last sample's time (s).
        plan: the final plan, step texts ``(action object location)``.
        plan_p: its posterior probability (``None``: not scored).
        instances: the final instance beliefs by name (table frame; mean m, covariance m²).
    """

    line: int
    t_s: float
    plan: tuple[str, ...]
    plan_p: float | None
    instances: dict[str, Instance]


@dataclass(frozen=True)
class Commit:
    """A step the robot acted on.

    Attributes:
        step: its index in the plan.
        text: ``(action object location)``.
        t_s: the update's time when it was committed (demo clock, s).
        line: the update line that committed it.
        targets: its pick/place targets.
        at_end: committed at the line ``end`` (the person done), not while working.
    """

    step: int
    text: str
    t_s: float
    line: int
    targets: list[Target]
    at_end: bool = False


@dataclass
class Follower:
    """The commitments made so far, fed one update at a time.

    Attributes:
        steps: the task's steps by text (``str(step)``).
        threshold: the ``step_p`` a later step needs for the steps before it to commit.
        plan_set: the task's plans: a prefix none of them starts with is refused, and at
            the end a plan so far that only one way completes is completed.
        make_plan: targets of the steps so far from their instances
            (:func:`~glide_plan.execution.targets.targets_of_steps` with the robot's frame).
        commits: the committed steps, in order.
        warnings: one line per committed step a later prefix revised.
    """

    steps: Mapping[str, Step]
    threshold: float
    make_plan: Callable[[list[GroundedStep], dict[str, Instance]], TargetPlan]
    commits: list[Commit] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    _started_s: dict[int, float] = field(default_factory=dict)
    _revised: set[int] = field(default_factory=set)
    plan_set: PlanSet | None = None
    _last: Update | None = None

    def feed(self, update: Update, source: str) -> list[Commit]:
        """Take one update; returns the steps it commits (in order, maybe none).

        Raises:
            InputFileError: a step text the task has no step for.
            ExecutorError: a committed step whose instance the update lacks.
        """
        for text in update.prefix:
            if text not in self.steps:
                raise InputFileError(
                    f"line {update.line}: step '{text}' is no step of the task", source
                )
        if self.plan_set is not None and self._walk(update.prefix) is None:
            raise InputFileError(
                f"line {update.line}: no plan of the task starts with the plan so far "
                f"({' '.join(update.prefix)})",
                source,
            )
        self._started_s.setdefault(update.step, update.t_s)
        disagree = self._disagreeing(update)
        for c in disagree:
            if c.step not in self._revised:
                self._revised.add(c.step)
                self.warnings.append(
                    f"warning: step {c.step} {c.text} was acted on at t={c.t_s:g} s; the "
                    f"plan so far now has {update.prefix[c.step]} there (line {update.line})"
                )
        self._last = update
        if update.step_p < self.threshold or disagree:  # no step after a revised one
            return []
        return self._commit_until(min(update.step, len(update.prefix)), update)

    def _disagreeing(self, update: Update) -> list[Commit]:
        """The committed steps ``update``'s plan so far has another step in place of."""
        return [
            c
            for c in self.commits
            if c.step < len(update.prefix) and update.prefix[c.step] != c.text
        ]

    def finish(self, end: EndRecord | None = None, source: str = "<updates>") -> list[Commit]:
        """The person is done: commit the rest of the plan.

        With ``glide live``'s end record, the rest of its final plan, with its final
        instances; with a bare line ``end``, the rest of the last update's plan (with
        the steps only one plan of the task goes on with).

        Raises:
            InputFileError: an end record with a step text the task has no step for.
        """
        last = self._last
        if end is not None:
            for text in end.plan:
                if text not in self.steps:
                    raise InputFileError(
                        f"line {end.line}: step '{text}' is no step of the task", source
                    )
            final = Update(end.line, end.t_s, len(end.plan) - 1, 1.0, end.plan, end.instances)
            if self._disagreeing(final):
                self.warnings.append(
                    f"warning: steps {len(self.commits)} and after not acted on: the final "
                    f"plan (line {end.line}) revises steps already acted on"
                )
                return []
            self._last = final
            return self._commit_until(len(end.plan), final, at_end=True)
        if last is None:
            return []
        if self._disagreeing(last):
            self.warnings.append(
                f"warning: steps {len(self.commits)} and after not acted on: the plan so far "
                f"at the end (line {last.line}) revises steps already acted on"
            )
            return []
        prefix = last.prefix + tuple(self._completion(last.prefix))
        return self._commit_until(len(prefix), replace(last, prefix=prefix), at_end=True)

    def _walk(self, prefix: Sequence[str]) -> int | None:
        """The plan-set node ``prefix`` leads to (``None``: no plan starts with it)."""
        assert self.plan_set is not None
        node = self.plan_set.root
        for text in prefix:
            nxt = next((c for step, c in self.plan_set.successors(node) if str(step) == text), None)
            if nxt is None:
                return None
            node = nxt
        return node

    def _completion(self, prefix: Sequence[str]) -> list[str]:
        """The steps after ``prefix`` while only one plan goes on (none: not known)."""
        if self.plan_set is None:
            return []
        node = self._walk(prefix)
        rest: list[str] = []
        while node is not None and not self.plan_set.is_final(node):
            texts = {str(step): child for step, child in self.plan_set.successors(node)}
            if len(texts) != 1:
                break
            ((text, node),) = texts.items()
            rest.append(text)
        return rest

    def _commit_until(self, stop: int, update: Update, at_end: bool = False) -> list[Commit]:
        """Commit the steps before ``stop`` not yet committed, from ``update``."""
        new: list[Commit] = []
        while len(self.commits) < stop:
            i = len(self.commits)
            texts = [c.text for c in self.commits] + [update.prefix[i]]
            grounded = [self._grounded(j, t, update) for j, t in enumerate(texts)]
            plan = self.make_plan(grounded, update.instances)
            commit = Commit(
                step=i,
                text=texts[i],
                t_s=update.t_s,
                line=update.line,
                targets=[t for t in plan.targets if t.step == i],
                at_end=at_end,
            )
            self.commits.append(commit)
            new.append(commit)
        return new

    def _grounded(self, index: int, text: str, update: Update) -> GroundedStep:
        """Step ``index`` as a grounded step bound to the update's instance that looks at it."""
        step = self.steps[text]
        names = [name for name, inst in update.instances.items() if index in inst.steps]
        t_s = self._started_s.get(index, update.t_s)
        return GroundedStep(
            index=index,
            action=step.action,
            object=step.object,
            location=step.location,
            kind="pick" if step.looks_at == "object" else "place",
            moves=step.moves,
            source=step.source,
            item=step.item,
            instance=names[0] if names else step.item,
            pddl=step.pddl,
            t_start_s=t_s,
            t_end_s=t_s,
            n_fixations=0.0,
        )


def parse_update(text: str, line: int, source: str) -> Update:
    """One update line of ``glide live --out``.

    Raises:
        InputFileError: not a JSON object with the fields, or a non-finite number.
    """
    parsed = parse_line(text, line, source)
    if isinstance(parsed, EndRecord):
        raise InputFileError(f"line {line}: the end record, not an update", source)
    return parsed


def parse_line(text: str, line: int, source: str) -> Update | EndRecord:
    """One line of ``glide live --out``: an update, or the end record (``"end": true``).

    Raises:
        InputFileError: not a JSON object with the fields, or a non-finite number.
    """

    def bad(problem: str) -> InputFileError:
        return InputFileError(f"line {line}: {problem}", source)

    try:
        raw = json.loads(text)
    except json.JSONDecodeError as err:
        raise bad(f"not a JSON update ({err.msg})") from None
    if not isinstance(raw, dict):
        raise bad("not a JSON object")
    if raw.get("end") is True:
        return _end_record(raw, line, bad)
    for key in ("t_s", "step", "step_p", "prefix", "instances"):
        if key not in raw:
            raise bad(f"no field '{key}'")
    try:
        t_s, step_p, step = float(raw["t_s"]), float(raw["step_p"]), raw["step"]
        if not (math.isfinite(t_s) and 0.0 <= step_p <= 1.0):
            raise bad("t_s must be finite and step_p a probability (0 to 1)")
        if not isinstance(step, int) or isinstance(step, bool) or step < -1:
            raise bad(f"step must be a step index (-1: none yet, 0, 1, ...), got {step!r}")
        prefix = raw["prefix"]
        if not isinstance(prefix, list) or not all(isinstance(p, str) for p in prefix):
            raise bad("prefix must be a list of step texts")
        instances = _instances(raw["instances"])
    except InputFileError:
        raise
    except (TypeError, ValueError, KeyError) as err:
        problem = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise bad(f"bad instances ({problem})") from None
    return Update(line, t_s, step, step_p, tuple(prefix), instances)


def _instances(items: Any) -> dict[str, Instance]:
    """The ``instances`` of a line, by name (raises TypeError, ValueError, KeyError)."""
    instances: dict[str, Instance] = {}
    for item in items:
        name = str(item["name"])
        symbol, _, version = name.partition("@")
        instances[name] = Instance(
            symbol=symbol,
            version=int(version or 0),
            mean=tuple(float(v) for v in item["mean_m"]),
            cov=tuple(tuple(float(v) for v in row) for row in item["cov_m2"]),
            n_fixations=0.0,
            steps=[int(s) for s in item["steps"]],
            segments_s=[],
        )
    return instances


def _end_record(raw: dict[str, Any], line: int, bad: Callable[[str], InputFileError]) -> EndRecord:
    """The end record's fields (``bad`` makes the one-line error)."""
    for key in ("t_s", "plan", "instances"):
        if key not in raw:
            raise bad(f"end record without '{key}'")
    plan = raw["plan"]
    if not isinstance(plan, list) or not all(isinstance(p, str) for p in plan):
        raise bad("the end record's plan must be a list of step texts")
    try:
        t_s = float(raw["t_s"])
        plan_p = None if raw.get("plan_p") is None else float(raw["plan_p"])
        instances = _instances(raw["instances"])
    except (TypeError, ValueError, KeyError) as err:
        problem = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise bad(f"bad end record ({problem})") from None
    if not math.isfinite(t_s) or (plan_p is not None and not 0.0 <= plan_p <= 1.0):
        raise bad("the end record's t_s must be finite and plan_p a probability (0 to 1)")
    return EndRecord(line, t_s, tuple(plan), plan_p, instances)


def follow_lines(
    path: str | Path,
    idle_timeout_s: float = 5.0,
    poll_s: float = 0.02,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[tuple[int, str]]:
    """The complete, non-blank lines of a file another program appends to, numbered.

    Stops after a line ``end`` (yielded as :data:`END_MARKER`) or when nothing new has
    come for ``idle_timeout_s`` (the file need not exist at first: it is waited for as
    long).

    Raises:
        InputFileError: the file never came.
    """
    path = Path(path)
    last = clock()
    while not path.is_file():
        if clock() - last > idle_timeout_s:
            raise InputFileError(f"no such file after waiting {idle_timeout_s:g} s", path)
        sleep(poll_s)
    pending = ""
    number = 0
    with path.open("r", encoding="utf-8", newline="") as f:
        while True:
            chunk = f.read()
            if chunk:
                last = clock()
                pending += chunk
                *complete, pending = pending.split("\n")
                for line in complete:
                    number += 1
                    if line.strip().lower() == END_MARKER:
                        yield number, END_MARKER
                        return
                    if line.strip():
                        yield number, line
                continue
            if clock() - last > idle_timeout_s:
                return
            sleep(poll_s)


def follow_updates(
    path: str | Path,
    steps: Mapping[str, Step],
    *,
    threshold: float = 0.9,
    idle_timeout_s: float = 5.0,
    world_from_table: np.ndarray | None = None,
    sizes: dict[str, float],
    shapes: dict[str, ObjectShape] | None = None,
    containers: dict[str, ObjectShape] | None = None,
    frame_id: str = "world",
    max_sigma_m: float | None = None,
    strict: bool = False,
    robot: RobotPose | None = None,
    on_commit: Callable[[Commit], None] | None = None,
    on_warning: Callable[[str], None] | None = None,
    poll_s: float = 0.02,
    plan_set: PlanSet | None = None,
) -> Follower:
    """Follow a ``glide live`` updates file, committing to steps as they are done.

    Args:
        path: the JSON Lines file of updates.
        steps: the task's steps by text (``(action object location)``).
        threshold: a later step's ``step_p`` needed to commit the steps before it.
        idle_timeout_s: stop after this long without a new line (s).
        world_from_table: 4x4 transform, table frame to the robot's world.
        sizes: object sizes (m), ``"*"`` the default.
        shapes: shapes of named objects.
        containers: locations that are bins, with their shapes.
        frame_id: the world frame's name in the poses.
        max_sigma_m: the uncertainty threshold (m; default: half the object's size).
        strict: refuse a committed step whose instance is too uncertain.
        robot: the robot pose ``world_from_table`` came from.
        on_commit: called with each commitment as it is made.
        on_warning: called with each warning line as it comes.
        poll_s: how often to look for new lines (s).
        plan_set: the task's plans (``task.plan_set``): a plan so far none of them starts
            with is refused, and at the line ``end`` a plan so far only one way completes
            (its last look not yet reported) is completed.

    Returns:
        The follower, its ``commits`` and ``warnings``.

    Raises:
        InputFileError: the file never came, a malformed line, a step the task lacks.
        ExecutorError: a committed step whose instance the update lacks.
    """
    source = str(path)

    def make_plan(grounded: list[GroundedStep], instances: dict[str, Instance]) -> TargetPlan:
        return targets_of_steps(
            grounded,
            instances,
            world_from_table,
            sizes,
            frame_id=frame_id,
            max_sigma_m=max_sigma_m,
            strict=strict,
            robot=robot,
            shapes=shapes,
            containers=containers,
        )

    follower = Follower(steps, threshold, make_plan, plan_set=plan_set)
    for number, line in follow_lines(path, idle_timeout_s, poll_s):
        warned = len(follower.warnings)
        parsed = None if line == END_MARKER else parse_line(line, number, source)
        if isinstance(parsed, Update):
            made = follower.feed(parsed, source)
        else:  # the end record, or a bare line ``end``
            made = follower.finish(parsed, source)
        for commit in made:
            if on_commit is not None:
                on_commit(commit)
        if on_warning is not None:
            for text in follower.warnings[warned:]:
                on_warning(text)
        if not isinstance(parsed, Update):
            break
    return follower


def committed_plan(
    commits: Sequence[Commit],
    world_from_table: np.ndarray | None,
    sizes: dict[str, float],
    **options: Any,
) -> TargetPlan:
    """The targets of ``commits`` as one target plan (in the frame and sizes followed).

    Args:
        commits: committed steps (one, to execute it; all, to write them).
        world_from_table: 4x4 transform, table frame to world.
        sizes: object sizes (m), ``"*"`` the default.
        **options: the other arguments of
            :func:`~glide_plan.execution.targets.targets_of_steps` the targets were made
            with.
    """
    empty = targets_of_steps([], {}, world_from_table, sizes, **options)
    targets = [t for c in commits for t in c.targets]
    flagged = sorted({t.step for t in targets if t.uncertain})
    return empty.model_copy(update={"targets": targets, "uncertain_steps": flagged})


def task_steps(task: Task) -> dict[str, Step]:
    """The task's steps by text, ``(action object location)`` (the first of a repeated text)."""
    steps: dict[str, Step] = {}
    for op in task.strips.operators:
        steps.setdefault(str(op.step), op.step)
    return steps


def task_geometry(
    task: Task, object_size_m: float | None = None
) -> tuple[dict[str, float], dict[str, ObjectShape], dict[str, ObjectShape]]:
    """The task's object sizes (m, ``"*"``: the default), shapes and bins, for targets.

    Args:
        task: the task (its ``geometry.toml``).
        object_size_m: every object of this size instead (``--object-size``).

    Raises:
        OptionError: ``object_size_m`` not a size in metres.
    """
    geometry = task.geometry
    record = GeometryRecord(
        default_size_m=geometry.default_size_m, sizes_m=geometry.sizes_m, shapes={}
    )
    sizes = sizes_from(record, object_size_m)
    shapes = {k: v for k, v in task.object_shapes.items() if v.kind != "bin"}
    containers = {k: v for k, v in task.object_shapes.items() if v.kind == "bin"}
    return sizes, shapes, containers


def commit_line(commit: Commit) -> str:
    """One line for a committed step: index, text, when, targets (world frame, m)."""
    where = "; ".join(
        f"{t.kind} {t.object} at ({t.pose.pose.position.x:.3f}, "
        f"{t.pose.pose.position.y:.3f}, {t.pose.pose.position.z:.3f})"
        for t in commit.targets
    )
    when = f"t={commit.t_s:g} s" + (" (end)" if commit.at_end else "")
    return f"step {commit.step:2d} {commit.text} at {when}: {where}"
