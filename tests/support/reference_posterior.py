"""A reference plan posterior, the tests' oracle: partial plans merged state by state.

It computes what :mod:`grounding.posterior.plan_posterior` computes, in plain Python
dictionaries and without the state lattice, so that tests can check the product's pass
against an independent, simpler one (the same posterior, the same top plans). Only the
tests import it.

The posterior over plans, computed on the plan graph without listing the plans.

Given the item segments of a fixation program (one per step), a plan says which
segments look at the same instance (:mod:`grounding.model.instances`). Its score is the
sum over its instances of the log marginal likelihood of their segment means
(:class:`GroupEvidence`), which is what tells plans apart: a
plan that drops two cubes into one bin predicts that those two drop segments are
at one place.

The sum over plans runs forward over the graph's layers. A partial plan is
summarised by its node and a *signature*: for each symbol that a step below the
node may still look at, the steps that looked at its current instance (a move
starts a new instance with no steps). Partial plans with equal node and
signature have the same future, so they are merged (their probabilities add;
the best ``top_k`` are kept). Symbols that no later step looks at are dropped
from the signature, which is what keeps factorial plan sets (``sort-8``: 40,320
plans) small.

When steps share few instances in any order (ten cubes into four bins), the merged
states still grow combinatorially. With ``beam``, each node keeps only its ``beam``
partial plans of highest summed probability: an approximation (beam search over the
merged states) whose ``log_z`` is a lower bound and whose best plan may be missed;
the result says it was pruned.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from grounding.errors import GroundingError
from grounding.model.instances import SegmentSummary, instance_keys
from grounding.model.plan_protocol import PlanSet, Step

Signature = tuple[tuple[str, tuple[int, ...]], ...]


class InstanceEvidence(Protocol):
    """Log marginal likelihood of the looks at one instance of a plan symbol."""

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        """``symbol``: what the steps look at; ``group``: their step indices (``()``: 0)."""
        ...


#: Draws the plan of a one-plan set (any draw gives it; one generator, made once).
_ANY = np.random.default_rng(0)

#: Merged (node, signature) states the forward pass may visit before giving up.
DEFAULT_MAX_STATES = 300_000


class PosteriorTooLarge(GroundingError):
    """The plan posterior cannot be computed exactly within the state bound."""


class GroupEvidence:
    """Log marginal likelihood of the segment means that one instance explains.

    Each look ``j`` at an instance at ``mu`` gives a segment mean
    ``m_j ~ N(mu, v_j I)`` with ``v_j = revisit_sigma² + var_j / n_j``, and ``mu`` is
    uniform over the table (density ``1 / area``). Integrating ``mu`` out:
    ``log(1/area) + sum_j log N-terms``, in closed form.
    """

    def __init__(self, summary: SegmentSummary, revisit_sigma_m: float, area_m2: float) -> None:
        v = revisit_sigma_m**2 + summary.var_m2 / np.maximum(summary.n_eff, 1.0)
        self.log_uniform = -math.log(area_m2)
        # plain floats: groups are a handful of steps, where numpy calls cost more.
        # Per step: w = 1/v, w*m, w*|m|^2 and log(2 pi v), so that a group's terms are sums.
        w = 1.0 / v
        self._w = w.tolist()
        self._wx = (w * summary.mean_m[:, 0]).tolist()
        self._wy = (w * summary.mean_m[:, 1]).tolist()
        self._wsq = (w * (summary.mean_m**2).sum(axis=1)).tolist()
        self._lognorm = np.log(2 * math.pi * v).tolist()
        self._cache: dict[tuple[int, ...], float] = {(): 0.0}

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        """Log marginal of the steps in ``group`` (step indices) sharing one instance.

        ``symbol``: the plan symbol the steps look at (unused here: the instance's
        position is uniform over the table whatever its name).
        """
        found = self._cache.get(group)
        if found is not None:
            return found
        if len(group) == 1:
            value = self.log_uniform
        else:
            total = sum(self._w[j] for j in group)
            sx = sum(self._wx[j] for j in group)
            sy = sum(self._wy[j] for j in group)
            # sum_j w_j |m_j - centre|^2, with centre the w-weighted mean
            sq = sum(self._wsq[j] for j in group) - (sx * sx + sy * sy) / total
            value = (
                self.log_uniform
                - sum(self._lognorm[j] for j in group)
                + math.log(2 * math.pi / total)
                - 0.5 * max(sq, 0.0)
            )
        self._cache[group] = value
        return value


@dataclass(frozen=True)
class PlanScore:
    """One plan and its log posterior (unnormalised score and probability)."""

    steps: tuple[Step, ...]
    score: float
    log_prob: float


@dataclass(frozen=True)
class PlanPosterior:
    """The posterior over the plans of one length.

    Attributes:
        length: the number of steps L.
        num_plans: how many plans of that length the plan set holds.
        log_z: log of the sum of ``exp(score)`` over those plans.
        top: the best plans, best first.
        num_states: merged (node, signature) states the forward pass visited.
        pruned: the beam dropped partial plans (``log_z`` is then a lower bound,
            ``num_plans`` counts the plans kept, and ``top`` may miss better plans).
    """

    length: int
    num_plans: int
    log_z: float
    top: list[PlanScore]
    num_states: int
    pruned: bool = False


@dataclass
class _Entry:
    log_sum: float
    count: int
    best: list[tuple[float, int, tuple[Step, ...]]] = field(default_factory=list)


def _future_items(plan_set: PlanSet, length: int) -> tuple[dict[int, frozenset[str]], list[int]]:
    """The symbols later steps look at, for nodes that can end a plan of ``length`` steps.

    Also returns those nodes in forward (depth) order.
    """
    order: list[int] = []
    seen = {plan_set.root}
    frontier = [plan_set.root]
    while frontier:
        order.extend(frontier)
        nxt = []
        for node in frontier:
            if plan_set.is_final(node) or plan_set.depth(node) >= length:
                continue
            for _, child in plan_set.successors(node):
                if child not in seen:
                    seen.add(child)
                    nxt.append(child)
        frontier = nxt
    future: dict[int, frozenset[str]] = {}
    for node in reversed(order):
        if plan_set.is_final(node):
            if plan_set.depth(node) == length:
                future[node] = frozenset()
            continue
        items: set[str] = set()
        ok = False
        for step, child in plan_set.successors(node):
            if child in future:
                ok = True
                items.add(step.item)
                items |= future[child]
        if ok:
            future[node] = frozenset(items)
    return future, [n for n in order if n in future]


def _logaddexp(a: float, b: float) -> float:
    """``log(exp(a) + exp(b))`` for plain floats (a numpy scalar call costs ~1 µs)."""
    if a < b:
        a, b = b, a
    if b == -math.inf:
        return a
    return a + math.log1p(math.exp(b - a))


def _groups(steps: Sequence[Step]) -> list[tuple[str, tuple[int, ...]]]:
    """The symbol and step indices of each instance of a plan, in order of first look."""
    groups: dict[tuple[str, int], list[int]] = {}
    for j, key in enumerate(instance_keys(steps)):
        groups.setdefault(key, []).append(j)
    return [(key[0], tuple(g)) for key, g in groups.items()]


def _single_plan(
    plan_set: PlanSet,
    length: int,
    group_log_evidence: InstanceEvidence,
    accept: Callable[[int, Step], bool] | None,
    same_groups_as: Sequence[Step] | None,
) -> PlanPosterior:
    """The posterior when P_T holds one plan: its score, without the forward pass."""
    plan = tuple(plan_set.sample(_ANY))  # the one plan, whatever the draw
    groups = _groups(plan)
    if (
        len(plan) != length
        or (accept is not None and not all(accept(j, s) for j, s in enumerate(plan)))
        or (
            same_groups_as is not None
            and sorted(g for _, g in _groups(same_groups_as)) != sorted(g for _, g in groups)
        )
    ):
        return PlanPosterior(length, 0, -math.inf, [], 0)
    score = sum(group_log_evidence(symbol, g) for symbol, g in groups)
    return PlanPosterior(length, 1, score, [PlanScore(plan, score, 0.0)], length + 1)


def plan_posterior(
    plan_set: PlanSet,
    length: int,
    group_log_evidence: InstanceEvidence,
    top_k: int = 5,
    accept: Callable[[int, Step], bool] | None = None,
    same_groups_as: Sequence[Step] | None = None,
    max_states: int = DEFAULT_MAX_STATES,
    beam: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> PlanPosterior:
    """Sum and rank the plans of ``length`` steps by their instance evidence.

    Args:
        plan_set: the plan graph.
        length: L; only plans of exactly this many steps are scored.
        group_log_evidence: log marginal of the steps (a tuple of step indices)
            that look at one instance of a symbol, ``(symbol, steps) -> float``
            (no steps must give 0).
        top_k: how many best plans to keep.
        accept: optional filter ``(step index, step) -> bool`` on the steps.
        same_groups_as: keep only plans whose steps share instances exactly as in
            this plan (its class of plans that gaze alone cannot tell apart).
        max_states: give up (``PosteriorTooLarge``) past this many merged states
            (without ``beam``).
        beam: keep at most this many partial plans per node, the most probable
            (approximate; ``None``: exact).
        progress: called as ``progress(done, total)`` with plan-graph nodes done,
            about a hundred times over the pass.

    Raises:
        PosteriorTooLarge: without ``beam``, the plans share instances in too many
            ways to merge (for instance many cubes into few bins, in any order).

    Returns:
        The :class:`PlanPosterior`; ``num_plans`` is 0 if no plan has that length.
    """
    if beam is not None and beam < 1:
        raise ValueError("beam must be at least 1")
    if plan_set.count() == 1:
        return _single_plan(plan_set, length, group_log_evidence, accept, same_groups_as)
    wanted: dict[int, tuple[int, ...]] | None = None
    if same_groups_as is not None:
        wanted = {j: g for _, g in _groups(same_groups_as) for j in g}
    future, order = _future_items(plan_set, length)
    if plan_set.root not in future:
        return PlanPosterior(length, 0, -math.inf, [], 0)
    layers: dict[int, dict[Signature, _Entry]] = {
        plan_set.root: {(): _Entry(0.0, 1, [(0.0, 0, ())])}
    }
    finals: list[_Entry] = []
    tie = 0
    num_states = 0
    pruned = False
    every = max(len(order) // 100, 1)
    for done, node in enumerate(order):
        if progress is not None and done % every == 0:
            progress(done, len(order))
        entries = layers.pop(node, None)
        if entries is None:
            continue
        if beam is not None and len(entries) > beam:
            kept = heapq.nlargest(beam, entries.items(), key=lambda kv: kv[1].log_sum)
            entries, pruned = dict(kept), True
        num_states += len(entries)
        if beam is None and num_states > max_states:
            raise PosteriorTooLarge(
                f"the posterior over {plan_set.count():,} plans needs more than "
                f"{max_states:,} partial-plan states (steps share instances in too many "
                "ways); ground with --beam N (approximate, e.g. 10), --method is, or a task with "
                "fewer shared locations"
            )
        if plan_set.is_final(node):
            finals.extend(entries.values())
            continue
        j = plan_set.depth(node)
        for step, child in plan_set.successors(node):
            if child not in future or (accept is not None and not accept(j, step)):
                continue
            live = future[child]
            target = layers.setdefault(child, {})
            for sig, entry in entries.items():
                table = dict(sig)
                group = table.get(step.item, ())
                new_group = (*group, j)
                if wanted is not None and new_group != tuple(x for x in wanted[j] if x <= j):
                    continue
                delta = group_log_evidence(step.item, new_group) - group_log_evidence(
                    step.item, group
                )
                table[step.item] = new_group
                if step.moves:
                    table.pop(step.object, None)
                new_sig: Signature = tuple(sorted((s, g) for s, g in table.items() if s in live))
                out = target.get(new_sig)
                if out is None:
                    out = _Entry(-math.inf, 0)
                    target[new_sig] = out
                out.log_sum = _logaddexp(out.log_sum, entry.log_sum + delta)
                out.count += entry.count
                for score, _, path in entry.best:
                    tie += 1
                    item = (score + delta, tie, (*path, step))
                    if len(out.best) < top_k:
                        heapq.heappush(out.best, item)
                    elif item[0] > out.best[0][0]:
                        heapq.heapreplace(out.best, item)
    if progress is not None:
        progress(len(order), len(order))
    if not finals:
        return PlanPosterior(length, 0, -math.inf, [], num_states, pruned)
    log_z = float(np.logaddexp.reduce([e.log_sum for e in finals]))
    best = heapq.nlargest(top_k, (b for e in finals for b in e.best))
    top = [PlanScore(path, score, score - log_z) for score, _, path in best]
    return PlanPosterior(length, sum(e.count for e in finals), log_z, top, num_states, pruned)
