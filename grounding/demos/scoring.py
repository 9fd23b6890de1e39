"""Scoring a grounding against a demonstration's ground truth."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from grounding.demos.demo_folder import DemoTruth
from grounding.model.instances import instance_keys
from grounding.model.plan_protocol import Step
from grounding.posterior.grounding_result import Grounding


@dataclass(frozen=True)
class DemoScore:
    """How well one demonstration was grounded.

    Attributes:
        object_errors_m: per picked object, in pick order: distance from the
            instance mean of the k-th picked object to the true position of the
            k-th object the person picked (metres).
        location_errors_m: per location instance looked at while placing.
        plan_exact: the MAP plan is the executed plan.
        plan_equivalent: the MAP plan groups the steps into instances as the
            executed plan does (the most gaze can tell without appearance: cubes
            or bins that swap names leave the fixations the same).
        boundary_error_s: median absolute error of the item segments' start and
            end times against the labelled ones (seconds).
        object_symbol_errors_m: per object symbol the grounding binds (its first
            instance, where it was when first looked at): the distance from that
            instance's mean to where the truth puts the symbol at the start (metres,
            table frame). By name: a grounding that swaps two cubes' names scores
            their distance apart, where ``object_errors_m`` (up to renaming) does not.
        location_symbol_errors_m: the same per location symbol (a bin, a coaster).
    """

    object_errors_m: list[float]
    location_errors_m: list[float]
    plan_exact: bool
    plan_equivalent: bool
    boundary_error_s: float
    object_symbol_errors_m: dict[str, float] = field(default_factory=dict)
    location_symbol_errors_m: dict[str, float] = field(default_factory=dict)


def partition(steps: Sequence[Step]) -> frozenset[frozenset[int]]:
    """Which steps look at the same instance, as a set of groups of step indices."""
    groups: dict[tuple[str, int], set[int]] = {}
    for j, key in enumerate(instance_keys(steps)):
        groups.setdefault(key, set()).add(j)
    return frozenset(frozenset(g) for g in groups.values())


def score_demo(grounding: Grounding, truth: DemoTruth, executed: Sequence[Step]) -> DemoScore:
    """Compare a grounding with the truth of its demonstration.

    Args:
        grounding: the result.
        truth: the demonstration's truth file.
        executed: the executed plan as steps (from ``truth.plan``).
    """
    picks_true = [j for j, s in enumerate(executed) if s.looks_at == "object"]
    picks_est = [j for j, s in enumerate(grounding.plan) if s.looks_at == "object"]
    obj_err = []
    for jt, je in zip(picks_true, picks_est, strict=False):
        mean = grounding.instances[grounding.step_keys[je]].mean_m
        obj_err.append(float(np.linalg.norm(mean - np.asarray(truth.targets_m[jt]))))
    loc_err = []
    seen = set()
    for j, step in enumerate(grounding.plan):
        key = grounding.step_keys[j]
        if step.looks_at == "location" and key not in seen and j < len(truth.targets_m):
            seen.add(key)
            true_xy = truth.positions_m.get(step.item, truth.targets_m[j])
            mean = grounding.instances[key].mean_m
            loc_err.append(float(np.linalg.norm(mean - np.asarray(true_xy))))
    exact = [s.pddl for s in grounding.plan] == list(truth.plan)
    equivalent = len(grounding.plan) == len(executed) and partition(grounding.plan) == partition(
        executed
    )
    t = grounding.program.t_s
    errs = []
    for seg in truth.segments:
        if seg.step < len(grounding.step_bounds):
            a, b = grounding.step_bounds[seg.step]
            errs += [abs(float(t[int(a)]) - seg.t_start_s), abs(float(t[int(b)]) - seg.t_end_s)]
    objects = {s.object for s in executed}
    by_name: dict[str, dict[str, float]] = {"object": {}, "location": {}}
    for (symbol, version), instance in grounding.instances.items():
        if version != 0 or symbol not in truth.positions_m:
            continue
        error = float(np.linalg.norm(instance.mean_m - np.asarray(truth.positions_m[symbol])))
        by_name["object" if symbol in objects else "location"][symbol] = error
    return DemoScore(
        obj_err,
        loc_err,
        exact,
        equivalent,
        float(np.median(errs)) if errs else float("nan"),
        dict(sorted(by_name["object"].items())),
        dict(sorted(by_name["location"].items())),
    )


@dataclass(frozen=True)
class Summary:
    """Scores over many demonstrations."""

    n_demos: int
    n_objects: int
    within_10cm: float
    within_5cm: float
    median_error_m: float
    plan_exact_rate: float
    plan_equivalent_rate: float
    median_boundary_error_s: float
    errors_m: list[float]
    n_object_symbols: int = 0
    object_symbol_within_10cm: float = float("nan")
    object_symbol_median_error_m: float = float("nan")
    n_location_symbols: int = 0
    location_symbol_within_10cm: float = float("nan")
    location_symbol_median_error_m: float = float("nan")


def summarise_scores(scores: Sequence[DemoScore]) -> Summary:
    """Pool per-demo scores.

    The object figures without a prefix (``within_10cm``, ``median_error_m``) are up
    to renaming (the k-th pick against the k-th true pick); the ``*_symbol_*`` ones
    are by name, for objects and locations (errors in metres).
    """
    errors = [e for s in scores for e in s.object_errors_m]
    e = np.asarray(errors)
    obj = np.asarray([v for s in scores for v in s.object_symbol_errors_m.values()])
    loc = np.asarray([v for s in scores for v in s.location_symbol_errors_m.values()])
    return Summary(
        n_demos=len(scores),
        n_objects=len(errors),
        within_10cm=float(np.mean(e < 0.10)) if e.size else float("nan"),
        within_5cm=float(np.mean(e < 0.05)) if e.size else float("nan"),
        median_error_m=float(np.median(e)) if e.size else float("nan"),
        plan_exact_rate=float(np.mean([s.plan_exact for s in scores])),
        plan_equivalent_rate=float(np.mean([s.plan_equivalent for s in scores])),
        median_boundary_error_s=float(np.nanmedian([s.boundary_error_s for s in scores])),
        errors_m=errors,
        n_object_symbols=int(obj.size),
        object_symbol_within_10cm=float(np.mean(obj < 0.10)) if obj.size else float("nan"),
        object_symbol_median_error_m=float(np.median(obj)) if obj.size else float("nan"),
        n_location_symbols=int(loc.size),
        location_symbol_within_10cm=float(np.mean(loc < 0.10)) if loc.size else float("nan"),
        location_symbol_median_error_m=float(np.median(loc)) if loc.size else float("nan"),
    )
