"""A synthetic demonstrator: fixation programs with ground truth, for tests and examples.

The person stands at ``person_xy_m`` and carries out a plan: for each step they
dwell on the step's item (the cube to pick, the place to put it), then make a
sparse transition to the next item. Samples come at ``rate_hz``; every duration
(dwells, transitions, glances, outlier bursts, the dwell's slow drift) is drawn in
seconds, so changing the rate changes only how densely the same behaviour is
sampled. The dwell cluster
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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from grounding.plans import Step
from perception.labels import FixationLabel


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
        0.0, ge=0, description="no object closer than this to the table centre (a robot's base)"
    )
    tower_drift: bool = True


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


class LayoutError(ValueError):
    """The objects do not fit on the table (its radius, the keep-out, their spacing)."""


def random_layout(
    symbols: Sequence[str],
    config: SimConfig,
    rng: np.random.Generator,
    near: Sequence[str] = (),
) -> dict[str, np.ndarray]:
    """Positions on the table at least ``min_separation_m`` apart (uniform by area).

    Symbols in ``near`` (destinations: where the person builds) are placed on the
    half of the table nearer the person, so a growing tower's drift stays on it.

    Raises:
        LayoutError: they do not fit, even with the spacing relaxed.
    """
    usable = config.table_radius_m - config.cube_size_m
    towards = np.asarray(config.person_xy_m) / max(np.linalg.norm(config.person_xy_m), 1e-9)
    for separation in (config.min_separation_m, config.min_separation_m * 0.7, 0.0):
        placed: dict[str, np.ndarray] = {}
        for symbol in symbols:
            for _ in range(500):
                r = usable * math.sqrt(rng.random())
                a = 2 * math.pi * rng.random()
                p = np.array([r * math.cos(a), r * math.sin(a)])
                if symbol in near and (float(p @ towards) < 0.1 or r > 0.8 * usable):
                    continue
                if r < config.keep_out_m:
                    continue
                if all(np.linalg.norm(p - q) >= separation for q in placed.values()):
                    placed[symbol] = p
                    break
            else:
                break
        if len(placed) == len(symbols):
            return placed
    raise LayoutError("cannot place the objects on the table")


def _project(point_xy: np.ndarray, height_m: float, config: SimConfig) -> np.ndarray:
    """Where the view ray through a point ``height_m`` above the table meets the table."""
    if not config.tower_drift or height_m <= 0:
        return point_xy
    eye = np.asarray(config.person_xy_m)
    scale = config.eye_height_m / max(config.eye_height_m - height_m, 0.05)
    return np.asarray(eye + (point_xy - eye) * scale)


def simulate(
    plan: Sequence[Step],
    config: SimConfig,
    rng: np.random.Generator,
    layout: dict[str, np.ndarray] | None = None,
) -> SimulatedDemo:
    """Simulate a person carrying out ``plan`` while wearing eye-tracking glasses.

    Args:
        plan: the plan to execute.
        config: the demonstrator.
        rng: the random generator.
        layout: where each symbol is at the start (default: a random layout).
    """
    symbols = symbols_needing_places(plan)
    names = [*symbols, *(f"distractor-{i + 1}" for i in range(config.distractors))]
    places = (
        layout if layout is not None else random_layout(names, config, rng, near=destinations(plan))
    )
    distractors = {n: places[n] for n in names if n.startswith("distractor-")}
    positions = {s: places[s].copy() for s in symbols}
    where = dict(positions)  # current position of each symbol
    level: dict[str, int] = {s: 0 for s in symbols}  # stack level of each object
    height_at: dict[str, int] = {}  # objects placed on each location
    objects = [s for s in symbols if any(st.object == s for st in plan)]
    picked: set[str] = set()  # objects picked up so far (no longer on the table)
    dt = 1.0 / config.rate_hz
    xs: list[np.ndarray] = []
    labels: list[int] = []
    targets = []
    segments = []

    def samples(span_s: tuple[float, float], at_least: int) -> int:
        """Samples covering a duration drawn uniformly from ``span_s`` (seconds)."""
        return max(at_least, int(rng.uniform(*span_s) * config.rate_hz))

    def dwell(centre: np.ndarray, n: int, label: int) -> None:
        offset = rng.normal(0.0, config.bias_m, 2)
        # a slow drift of the look, in metres per second (27 mm/s std at the default jitter)
        drift_per_s = rng.normal(0.0, config.jitter_m * 6.0, 2)
        for i in range(n):
            xs.append(centre + offset + drift_per_s * i * dt + rng.normal(0.0, config.jitter_m, 2))
            labels.append(label)

    def transition(a: np.ndarray, b: np.ndarray) -> None:
        n = samples(config.transition_s, 1)
        curved = rng.random() < config.curved_fraction
        normal = np.array([-(b - a)[1], (b - a)[0]])
        bend = rng.uniform(-0.4, 0.4) if curved else 0.0
        for i in range(1, n + 1):
            u = i / (n + 1)
            p = a + (b - a) * u + normal * bend * 4 * u * (1 - u)
            xs.append(p + rng.normal(0.0, 0.005, 2))
            labels.append(FixationLabel.TRANSITION)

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
            look_height = height_at.get(item, 0) * config.cube_size_m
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
                    transition(last, g)
                dwell(g, samples(config.glance_s, 2), FixationLabel.GLANCE)
                last = g
        if step.looks_at == "object":
            picked.add(item)
        seen = _project(np.asarray(target, dtype=float), look_height, config)
        if last is not None:
            transition(last, seen)
        n = samples(config.dwell_s, 3)
        start = len(xs)
        dwell(seen, n, j)
        if rng.random() < config.outlier_burst_prob:
            at = start + int(rng.integers(1, n - 1))
            k = samples(config.outlier_burst_s, 1)
            far = rng.uniform(-config.table_radius_m, config.table_radius_m, 2)
            for i in range(at, min(at + k, len(xs))):
                xs[i] = far + rng.normal(0.0, 0.01, 2)
                labels[i] = FixationLabel.OUTLIER
        segments.append((j, start * dt, (len(xs) - 1) * dt))
        last = seen
        if step.moves and step.looks_at == "location":
            dest = where.get(step.location, positions.get(step.location))
            assert dest is not None
            where[step.object] = np.asarray(dest, dtype=float).copy()
            level[step.object] = height_at.get(step.location, 0)
            height_at[step.location] = height_at.get(step.location, 0) + 1
    xy = np.asarray(xs, dtype=float)
    lab = np.asarray(labels, dtype=np.int64)
    t_len = xy.shape[0]
    # Off-table samples (looking at the hands, the room) and missing samples (blinks).
    off = rng.random(t_len) < config.off_table_fraction
    angle = rng.uniform(0, 2 * math.pi, t_len)
    radius = config.table_radius_m * rng.uniform(1.05, 1.6, t_len)
    xy[off] = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)[off]
    lab[off] = FixationLabel.OFF_TABLE
    missing = rng.random(t_len) < config.missing_fraction
    xy[missing] = np.nan
    lab[missing] = FixationLabel.MISSING
    t_s = np.arange(t_len) * dt
    return SimulatedDemo(
        t_s=t_s,
        table_xy_m=xy,
        labels=lab,
        plan=tuple(plan),
        positions_m=positions,
        targets_m=np.asarray(targets),
        distractors_m=distractors,
        segments=segments,
    )
