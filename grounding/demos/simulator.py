"""A synthetic demonstrator: fixation programs with ground truth, for tests and examples.

The person stands at ``person_xy_m`` and carries out a plan: for each step they
dwell on the step's item (the cube to pick, the place to put it), then make a
sparse transition to the next item. What they do is drawn first, in continuous
time (:func:`draw_behaviour`: every look, glance, saccade and outlier burst with its
start and end in seconds, and a seed for the tracker's noise), and only then
sampled at ``rate_hz`` (:func:`sample_behaviour`): the same seed at two rates is the
same behaviour seen by two trackers, so a difference between rates is the rate's
effect (paired). The dwell cluster
is biased off the object's centre (a grasp point), jitters with a mean step near
the paper's 0.81 cm, and is projected onto the table along the view ray from the
eye, so fixations on a growing tower drift away from the person. Options add
outlier bursts, off-table samples, missing samples, searching glances at other
cubes before a pick (as people search: before about half of the picks, one or two
looks of 0.2-0.45 s at cubes still on the table, those picked later included, and at
distractors), and distractor objects on the table. Everything is drawn from one
seeded generator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from grounding.model.plan_protocol import Step
from perception.fixations.labels import FixationLabel
from perception.geometry.robot_base import PANDA_WORKSPACE, RobotPose, default_robot_pose

#: Objects are kept this far inside the arm's reach (metres): room for gaze bias.
REACH_MARGIN_M = 0.07


class SimConfig(BaseModel):
    """How the synthetic person looks (lengths in metres, durations in seconds)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    table_radius_m: float = Field(0.6, gt=0)
    rate_hz: float = Field(60.0, gt=0)
    person_xy_m: tuple[float, float] = (0.0, -0.75)
    eye_height_m: float = Field(0.8, gt=0, description="eye above the table top")
    cube_size_m: float = Field(0.065, gt=0)
    min_separation_m: float = Field(0.15, ge=0)
    dwell_s: tuple[float, float] = (0.6, 1.4)
    jitter_m: float = Field(0.0045, ge=0, description="per-sample std inside a dwell")
    bias_m: float = Field(0.012, ge=0, description="std of a dwell's offset from the centre")
    transition_s: tuple[float, float] = Field(
        (2 / 60, 7 / 60), description="duration of a transition between looks (s)"
    )
    curved_fraction: float = Field(0.3, ge=0, le=1)
    outlier_burst_prob: float = Field(0.15, ge=0, le=1, description="per dwell")
    outlier_burst_s: tuple[float, float] = Field(
        (1 / 60, 5 / 60), description="duration of an outlier burst (s)"
    )
    off_table_fraction: float = Field(0.02, ge=0, le=1)
    missing_fraction: float = Field(0.02, ge=0, le=1)
    glances: int = Field(0, ge=0, description="max searching glances before a pick")
    glance_fraction: float = Field(
        0.5, ge=0, le=1, description="share of picks preceded by 1..glances glances"
    )
    glance_s: tuple[float, float] = Field((0.2, 0.45), description="duration of a glance (s)")
    distractors: int = Field(0, ge=0, description="objects on the table that no step uses")
    keep_out_m: float = Field(
        0.25, ge=0, description="no object closer than this to the robot's base axis"
    )
    max_reach_m: float | None = Field(
        PANDA_WORKSPACE.max_radius_m - REACH_MARGIN_M,
        gt=0,
        description="no object farther than this from the robot's base axis (None: anywhere "
        "on the table)",
    )
    robot: RobotPose | None = Field(
        None,
        description="the robot base's pose in the table frame (None: on the table's edge on "
        "the person's side, facing the centre: default_robot_pose)",
    )
    tower_drift: bool = True

    def robot_pose(self) -> RobotPose:
        """Where the robot stands: ``robot``, or the table's edge on the person's side."""
        if self.robot is not None:
            return self.robot
        return default_robot_pose(self.table_radius_m, self.person_xy_m)

    @model_validator(mode="after")
    def _spans_in_order(self) -> SimConfig:
        for name in ("dwell_s", "transition_s", "outlier_burst_s", "glance_s"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"{name} must be (shortest, longest), 0 <= shortest <= longest")
        if self.dwell_s[1] <= 0:
            raise ValueError("dwell_s must allow a look longer than 0 s")
        return self


@dataclass(frozen=True)
class SimulatedDemo:
    """A simulated demonstration.

    Attributes:
        t_s: shape ``(T,)``, seconds.
        table_xy_m: shape ``(T, 2)``, metres (NaN rows are missing samples; some
            rows are off the table).
        labels: shape ``(T,)``: the step index of an item dwell, or a negative code.
        plan: the executed plan.
        positions_m: where each symbol is at the start.
        targets_m: the true position of each step's item, shape ``(L, 2)``.
        distractors_m: positions of the distractor objects.
        segments: ``(step, t_start_s, t_end_s)`` per item dwell.
    """

    t_s: np.ndarray
    table_xy_m: np.ndarray
    labels: np.ndarray
    plan: tuple[Step, ...]
    positions_m: dict[str, np.ndarray]
    targets_m: np.ndarray
    distractors_m: dict[str, np.ndarray]
    segments: list[tuple[int, float, float]]


def symbols_needing_places(plan: Sequence[Step]) -> list[str]:
    """Symbols that need a position: every object, and every location looked at."""
    out: list[str] = []
    for step in plan:
        for symbol in (step.object, step.item):
            if symbol not in out:
                out.append(symbol)
    return out


def destinations(plan: Sequence[Step]) -> list[str]:
    """Locations that objects are put on or into (a tower base, a bin)."""
    out: list[str] = []
    for step in plan:
        if step.looks_at == "location" and step.location not in out:
            out.append(step.location)
    return out


@dataclass(frozen=True)
class StartPlace:
    """Where the problem's initial state puts an object.

    Attributes:
        support: the symbol it starts at, on or in: a location (a coaster, a slot,
            a bin) or another object (a plate).
        level: its stack level there (0: on the table or the location; 1: on an
            object that stands on the table; ...).
    """

    support: str
    level: int = 0


def start_root(symbol: str, starts: Mapping[str, StartPlace]) -> str:
    """The symbol at the bottom of ``symbol``'s chain of supports (itself without one)."""
    seen = {symbol}
    while symbol in starts and starts[symbol].support not in seen:
        symbol = starts[symbol].support
        seen.add(symbol)
    return symbol


def start_layout(
    names: Sequence[str],
    config: SimConfig,
    rng: np.random.Generator,
    near: Sequence[str] = (),
    starts: Mapping[str, StartPlace] | None = None,
    fixed: Mapping[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Start positions of ``names``: drawn, except where the initial state puts them.

    An object with a :class:`StartPlace` starts where its support does, so a location
    is placed once and everything starting at, on or in it shares its position. One
    position is drawn per chain of supports, in the order of ``names``; without
    ``starts`` the draws are :func:`random_layout`'s.

    Args:
        names: the symbols that need a position, in drawing order.
        config: the demonstrator (table radius, spacing, keep-out; metres).
        rng: the random generator.
        near: symbols to place on the person's half of the table (destinations).
        starts: where the initial state puts objects (object -> its start place).
        fixed: positions already decided (fixed locations shared by several demos;
            table frame, metres).

    Returns:
        Each of ``names``, of their supports and of ``fixed``: its start position,
        shape ``(2,)``, table frame, metres.

    Raises:
        LayoutError: they do not fit on the table.
    """
    if not starts:
        return random_layout(names, config, rng, near=near, fixed=fixed)
    roots: list[str] = []
    for name in names:
        root = start_root(name, starts)
        if root not in roots:
            roots.append(root)
    placed = random_layout(
        roots, config, rng, near=[start_root(s, starts) for s in near], fixed=fixed
    )
    out = dict(placed)
    for name in names:
        symbol = name
        while True:
            out[symbol] = placed[start_root(symbol, starts)]
            if symbol not in starts or starts[symbol].support in out:
                break
            symbol = starts[symbol].support
    return out


class LayoutError(ValueError):
    """The objects do not fit on the table (its radius, the keep-out, their spacing)."""


def random_layout(
    symbols: Sequence[str],
    config: SimConfig,
    rng: np.random.Generator,
    near: Sequence[str] = (),
    fixed: Mapping[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Positions on the table at least ``min_separation_m`` apart (uniform by area).

    Symbols in ``near`` (destinations: where the person builds) are placed on the
    half of the table nearer the person, so a growing tower's drift stays on it. Every
    position lies in the robot's reach: from ``keep_out_m`` to ``max_reach_m`` from its
    base axis (:meth:`SimConfig.robot_pose`).

    Args:
        symbols: the symbols to place.
        config: the demonstrator (table radius, spacing, the robot's reach; metres).
        rng: the random generator.
        near: symbols to place on the person's half of the table.
        fixed: positions already decided (table frame, metres): kept, not drawn, and
            kept apart from as the drawn ones are (without them, the draws are those
            of the same call without ``fixed``).

    Returns:
        Every symbol of ``symbols`` and of ``fixed``: its position, shape ``(2,)``,
        table frame, metres.

    Raises:
        LayoutError: they do not fit, even with the spacing relaxed.
    """
    usable = config.table_radius_m - config.cube_size_m
    base = np.asarray(config.robot_pose().base_xy_m, dtype=float)
    far = config.max_reach_m if config.max_reach_m is not None else math.inf
    towards = np.asarray(config.person_xy_m) / max(np.linalg.norm(config.person_xy_m), 1e-9)
    given = {k: np.asarray(v, dtype=float) for k, v in (fixed or {}).items()}
    symbols = [s for s in symbols if s not in given]
    for separation in (config.min_separation_m, config.min_separation_m * 0.7, 0.0):
        placed: dict[str, np.ndarray] = dict(given)
        for symbol in symbols:
            for _ in range(500):
                r = usable * math.sqrt(rng.random())
                a = 2 * math.pi * rng.random()
                p = np.array([r * math.cos(a), r * math.sin(a)])
                if symbol in near and (float(p @ towards) < 0.1 or r > 0.8 * usable):
                    continue
                from_base = float(np.hypot(*(p - base)))
                if from_base < config.keep_out_m or from_base > far:
                    continue
                if all(np.linalg.norm(p - q) >= separation for q in placed.values()):
                    placed[symbol] = p
                    break
            else:
                break
        if len(placed) == len(symbols) + len(given):
            return placed
    raise LayoutError("cannot place the objects on the table")


def _project(point_xy: np.ndarray, height_m: float, config: SimConfig) -> np.ndarray:
    """Where the view ray through a point ``height_m`` above the table meets the table."""
    if not config.tower_drift or height_m <= 0:
        return point_xy
    eye = np.asarray(config.person_xy_m)
    scale = config.eye_height_m / max(config.eye_height_m - height_m, 0.05)
    return np.asarray(eye + (point_xy - eye) * scale)


@dataclass(frozen=True)
class Look:
    """A dwell of the gaze in continuous time: a step's item or a searching glance.

    Attributes:
        start_s: when it starts (s).
        end_s: when it ends (s, exclusive).
        centre_m: the point looked at (projected onto the table), shape ``(2,)``, metres.
        offset_m: the look's offset from the centre (a grasp point), shape ``(2,)``.
        drift_m_per_s: its slow drift, shape ``(2,)``, metres per second.
        label: the step index, or :attr:`FixationLabel.GLANCE`.
    """

    start_s: float
    end_s: float
    centre_m: np.ndarray
    offset_m: np.ndarray
    drift_m_per_s: np.ndarray
    label: int


@dataclass(frozen=True)
class Saccade:
    """A transition from one look to the next, in continuous time.

    Attributes:
        start_s: when it starts (s).
        end_s: when it ends (s, exclusive).
        from_m: where it leaves, shape ``(2,)``, metres.
        to_m: where it arrives, shape ``(2,)``, metres.
        bend: sideways bow of its path, as a share of its length (0: straight).
    """

    start_s: float
    end_s: float
    from_m: np.ndarray
    to_m: np.ndarray
    bend: float


@dataclass(frozen=True)
class Burst:
    """An outlier burst inside a step's look: the tracker reports a far point.

    Attributes:
        start_s: when it starts (s).
        end_s: when it ends (s, exclusive; within its look).
        far_m: where the samples land, shape ``(2,)``, metres.
    """

    start_s: float
    end_s: float
    far_m: np.ndarray


@dataclass(frozen=True)
class Behaviour:
    """What the synthetic person does, in continuous time, before any sampling.

    Attributes:
        looks: the looks (step items and glances) in time order.
        saccades: the transitions between them, in time order.
        bursts: the outlier bursts.
        duration_s: the demonstration's length (s).
        plan: the executed plan.
        positions_m: where each symbol is at the start.
        targets_m: the true position of each step's item, shape ``(L, 2)``.
        distractors_m: positions of the distractor objects.
        segments: ``(step, t_start_s, t_end_s)`` per item dwell.
        noise_seed: the seed of the tracker's noise (jitter, off-table and missing
            samples), drawn with the behaviour so that every rate shares it.
    """

    looks: tuple[Look, ...]
    saccades: tuple[Saccade, ...]
    bursts: tuple[Burst, ...]
    duration_s: float
    plan: tuple[Step, ...]
    positions_m: dict[str, np.ndarray]
    targets_m: np.ndarray
    distractors_m: dict[str, np.ndarray]
    segments: list[tuple[int, float, float]]
    noise_seed: int


def draw_behaviour(
    plan: Sequence[Step],
    config: SimConfig,
    rng: np.random.Generator,
    layout: dict[str, np.ndarray] | None = None,
    *,
    starts: Mapping[str, StartPlace] | None = None,
    fixed: Mapping[str, np.ndarray] | None = None,
) -> Behaviour:
    """Draw what the person does while carrying out ``plan``, in continuous time.

    Nothing here depends on ``config.rate_hz``: the same generator state gives the
    same looks, glances, saccades and bursts (and the same noise seed) at any rate.

    Args:
        plan: the plan to execute.
        config: the demonstrator (its ``rate_hz`` is not used).
        rng: the random generator.
        layout: where each symbol is at the start (default: :func:`start_layout`).
        starts: where the problem's initial state puts objects (at a location, on
            another object, in a container): they start at their support's position,
            at their level (default: every object drawn on its own).
        fixed: positions already decided, table frame, metres (the fixed locations
            of several demos of one task); the rest is drawn around them.

    Raises:
        LayoutError: the objects do not fit on the table.
    """
    starts = starts or {}
    symbols = symbols_needing_places(plan)
    names = [*symbols, *(f"distractor-{i + 1}" for i in range(config.distractors))]
    places = (
        layout
        if layout is not None
        else start_layout(names, config, rng, destinations(plan), starts, fixed)
    )
    distractors = {n: places[n] for n in names if n.startswith("distractor-")}
    supports = [
        s
        for s in places
        if s not in symbols and s not in distractors and s in _chained(symbols, starts)
    ]
    positions = {s: places[s].copy() for s in [*symbols, *supports]}
    where = dict(positions)  # current position of each symbol
    level: dict[str, int] = {s: 0 for s in positions}  # stack level of each object
    height_at: dict[str, int] = {}  # objects placed on each location
    at_place: dict[str, str] = {}  # the location each object stands at
    for s, start in starts.items():
        if s in level:
            level[s] = start.level
            root = start_root(s, starts)
            at_place[s] = root
            height_at[root] = max(height_at.get(root, 0), start.level + 1)
    objects = [s for s in symbols if any(st.object == s for st in plan)]

    def height(location: str) -> int:
        """The stack level of what is put at ``location`` now."""
        if location in height_at:
            return height_at[location]
        return level[location] + 1 if location in objects else 0

    picked: set[str] = set()  # objects picked up so far (no longer on the table)
    looks: list[Look] = []
    saccades: list[Saccade] = []
    bursts: list[Burst] = []
    targets = []
    segments = []
    now_s = 0.0

    def look(centre: np.ndarray, span_s: tuple[float, float], label: int) -> Look:
        nonlocal now_s
        duration = float(rng.uniform(*span_s))
        offset = rng.normal(0.0, config.bias_m, 2)
        # a slow drift of the look, in metres per second (27 mm/s std at the default jitter)
        drift_per_s = rng.normal(0.0, config.jitter_m * 6.0, 2)
        made = Look(now_s, now_s + duration, np.asarray(centre, float), offset, drift_per_s, label)
        looks.append(made)
        now_s += duration
        return made

    def saccade(a: np.ndarray, b: np.ndarray) -> None:
        nonlocal now_s
        duration = float(rng.uniform(*config.transition_s))
        curved = rng.random() < config.curved_fraction
        bend = float(rng.uniform(-0.4, 0.4)) if curved else 0.0
        saccades.append(Saccade(now_s, now_s + duration, a, b, bend))
        now_s += duration

    last: np.ndarray | None = None
    for j, step in enumerate(plan):
        item = step.item
        if step.looks_at == "object":
            target = where[item]
            look_height = (level[item] + 0.5) * config.cube_size_m
        else:
            found = where.get(item, positions.get(item))
            assert found is not None
            target = found
            look_height = height(item) * config.cube_size_m
        targets.append(np.asarray(target, dtype=float).copy())
        if step.looks_at == "object" and config.glances > 0:
            # cubes still on the table (those picked later too) and the distractors
            others = [where[s] for s in objects if s != item and s not in picked] + list(
                distractors.values()
            )
            n_glances = (
                int(rng.integers(1, config.glances + 1))
                if rng.random() < config.glance_fraction
                else 0
            )
            # one or two other cubes: distinct ones
            chosen = rng.permutation(len(others))[: min(n_glances, len(others))]
            for g in (others[int(i)] for i in chosen):
                if last is not None:
                    saccade(last, g)
                look(g, config.glance_s, FixationLabel.GLANCE)
                last = g
        if step.looks_at == "object":
            picked.add(item)
        seen = _project(np.asarray(target, dtype=float), look_height, config)
        if last is not None:
            saccade(last, seen)
        dwell = look(seen, config.dwell_s, j)
        if rng.random() < config.outlier_burst_prob:
            at = dwell.start_s + float(rng.uniform(0.05, 0.95)) * (dwell.end_s - dwell.start_s)
            end = min(at + float(rng.uniform(*config.outlier_burst_s)), dwell.end_s)
            far = rng.uniform(-config.table_radius_m, config.table_radius_m, 2)
            bursts.append(Burst(at, end, far))
        segments.append((j, dwell.start_s, dwell.end_s))
        last = seen
        if step.moves and step.looks_at == "location":
            dest = where.get(step.location, positions.get(step.location))
            assert dest is not None
            where[step.object] = np.asarray(dest, dtype=float).copy()
            base = height(step.location)
            left = at_place.pop(step.object, None)
            if left is not None and left != step.location:
                height_at[left] = max(height_at.get(left, 1) - 1, 0)
            level[step.object] = base
            height_at[step.location] = base + 1
            at_place[step.object] = step.location
    return Behaviour(
        looks=tuple(looks),
        saccades=tuple(saccades),
        bursts=tuple(bursts),
        duration_s=now_s,
        plan=tuple(plan),
        positions_m=positions,
        targets_m=np.asarray(targets),
        distractors_m=distractors,
        segments=segments,
        noise_seed=int(rng.integers(2**62)),
    )


def _chained(symbols: Sequence[str], starts: Mapping[str, StartPlace]) -> set[str]:
    """The supports of ``symbols``' start places, down to the bottom of each chain."""
    out: set[str] = set()
    for symbol in symbols:
        while symbol in starts and starts[symbol].support not in out:
            symbol = starts[symbol].support
            out.add(symbol)
    return out


def sample_behaviour(behaviour: Behaviour, config: SimConfig) -> SimulatedDemo:
    """What an eye tracker at ``config.rate_hz`` records of ``behaviour``.

    Samples fall at ``k / rate_hz`` seconds while the demonstration lasts. Each takes
    the gaze at its time (a look's centre, offset and drift; a point along a
    saccade's path; a burst's far point) plus the tracker's noise, drawn per sample
    from the behaviour's own noise seed with the same spread at every rate (``jitter_m``
    on looks, 5 mm on saccades, 1 cm in bursts); each sample is off the table with
    probability ``off_table_fraction`` and missing with ``missing_fraction``.

    Args:
        behaviour: from :func:`draw_behaviour`.
        config: the demonstrator (its ``rate_hz`` and noise settings).
    """
    rate = config.rate_hz
    t_len = max(math.ceil(behaviour.duration_s * rate - 1e-9), 1)
    t_s = np.arange(t_len) / rate
    noise = np.random.default_rng(behaviour.noise_seed)
    unit = noise.normal(0.0, 1.0, (t_len, 2))
    xy = np.full((t_len, 2), np.nan)
    lab = np.full(t_len, int(FixationLabel.TRANSITION), dtype=np.int64)

    def span(start_s: float, end_s: float) -> slice:
        return slice(
            int(np.searchsorted(t_s, start_s, "left")), int(np.searchsorted(t_s, end_s, "left"))
        )

    for lk in behaviour.looks:
        at = span(lk.start_s, lk.end_s)
        since = t_s[at, None] - lk.start_s
        xy[at] = lk.centre_m + lk.offset_m + lk.drift_m_per_s * since + config.jitter_m * unit[at]
        lab[at] = lk.label
    for sc in behaviour.saccades:
        at = span(sc.start_s, sc.end_s)
        u = ((t_s[at] - sc.start_s) / (sc.end_s - sc.start_s))[:, None]
        d = sc.to_m - sc.from_m
        normal = np.array([-d[1], d[0]])
        xy[at] = sc.from_m + d * u + normal * sc.bend * 4 * u * (1 - u) + 0.005 * unit[at]
        lab[at] = FixationLabel.TRANSITION
    for bu in behaviour.bursts:
        at = span(bu.start_s, bu.end_s)
        xy[at] = bu.far_m + 0.01 * unit[at]
        lab[at] = FixationLabel.OUTLIER
    # Off-table samples (looking at the hands, the room) and missing samples (blinks).
    off = noise.random(t_len) < config.off_table_fraction
    angle = noise.uniform(0, 2 * math.pi, t_len)
    radius = config.table_radius_m * noise.uniform(1.05, 1.6, t_len)
    xy[off] = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)[off]
    lab[off] = FixationLabel.OFF_TABLE
    missing = noise.random(t_len) < config.missing_fraction
    xy[missing] = np.nan
    lab[missing] = FixationLabel.MISSING
    return SimulatedDemo(
        t_s=t_s,
        table_xy_m=xy,
        labels=lab,
        plan=behaviour.plan,
        positions_m=behaviour.positions_m,
        targets_m=behaviour.targets_m,
        distractors_m=behaviour.distractors_m,
        segments=behaviour.segments,
    )


def simulate(
    plan: Sequence[Step],
    config: SimConfig,
    rng: np.random.Generator,
    layout: dict[str, np.ndarray] | None = None,
    *,
    starts: Mapping[str, StartPlace] | None = None,
    fixed: Mapping[str, np.ndarray] | None = None,
) -> SimulatedDemo:
    """Simulate a person carrying out ``plan`` while wearing eye-tracking glasses.

    The behaviour is drawn first, in continuous time (:func:`draw_behaviour`), then
    sampled at ``config.rate_hz`` (:func:`sample_behaviour`): the same generator
    state at two rates gives the same behaviour, recorded by two trackers.

    Args:
        plan: the plan to execute.
        config: the demonstrator.
        rng: the random generator.
        layout: where each symbol is at the start (default: a random layout).
        starts: where the initial state puts objects (see :func:`draw_behaviour`).
        fixed: positions already decided (table frame, metres).

    Raises:
        LayoutError: the objects do not fit on the table.
    """
    behaviour = draw_behaviour(plan, config, rng, layout, starts=starts, fixed=fixed)
    return sample_behaviour(behaviour, config)
