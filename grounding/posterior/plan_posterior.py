"""The posterior over plans, computed on the plan graph without listing the plans.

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

The merged states depend on the plan graph only, not on the evidence, so they are
laid out first (:mod:`grounding.posterior.state_lattice`), layer by layer, and counted: an
exact pass past its bound refuses before any evidence is computed. The pass then
runs one layer at a time with numpy over all its (state, step) pairs: the evidence
once per distinct look, a log-sum-exp and plan count per merged state, and each
state's ``top_k`` best partial plans as parent pointers into the layer before (the
plans are spelled out at the end). Among plans of exactly equal score, the one the
plan graph lists first (``glide plans`` order) ranks first.

When steps share few instances in any order (ten cubes into four bins), the merged
states still grow combinatorially. With ``beam``, each node keeps only its ``beam``
partial plans of highest summed probability: an approximation (beam search over the
merged states) whose ``log_z`` is a lower bound and whose best plan may be missed;
the result says it was pruned.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from grounding.errors import GroundingError
from grounding.model.instances import SegmentSummary, instance_keys
from grounding.model.plan_protocol import PlanSet, Step
from grounding.posterior.state_lattice import StateCount, StateLattice, Transition, lattice_of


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


#: Pads the best-plan grids of states holding fewer than ``top_k`` partial plans.
_NONE = -1


def _too_large(
    num_plans: int, max_states: int, counted: StateCount | None = None
) -> PosteriorTooLarge:
    """The refusal of a pass past ``max_states``: it names ``beam``, which makes one fit."""
    where = ""
    if counted is not None:
        where = (
            f"counted on the plan graph before any evidence: {counted.states:,} by step "
            f"{counted.depth} of {counted.length}; "
        )
    return PosteriorTooLarge(
        f"the posterior over {num_plans:,} plans needs more than "
        f"{max_states:,} partial-plan states ({where}steps share instances in too many "
        "ways); ground with {param} (approximate, e.g. 10), the 'is' method, or a task "
        "with fewer shared locations",
        parameter="beam",
    )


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


def state_lattice(
    plan_set: PlanSet, length: int, max_states: int | None = DEFAULT_MAX_STATES
) -> StateLattice | None:
    """The lattice of merged states for ``length``-step plans, counted before any evidence.

    Args:
        plan_set: the plan graph.
        length: L.
        max_states: refuse past this many merged states (the exact pass's bound);
            ``None``: do not count (for a pass with a beam).

    Raises:
        PosteriorTooLarge: the exact pass would visit more than ``max_states``
            merged states, counted on the plan graph alone (the message names
            ``beam`` and the count so far).

    Returns:
        The lattice to hand to :func:`plan_posterior` (``lattice=``), which then does
        not count again; ``None`` for a one-plan set (no pass is run). The last few
        are kept (:func:`~grounding.posterior.state_lattice.lattice_of`), so the next demo of the
        same task does not lay it out again.
    """
    if plan_set.count() == 1:
        return None
    lattice = lattice_of(plan_set, length)  # (kept for the next demo of the task)
    if max_states is not None:
        counted = lattice.count_states(max_states)
        if not counted.complete:
            raise _too_large(plan_set.count(), max_states, counted)
    return lattice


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
    lattice: StateLattice | None = None,
) -> PlanPosterior:
    """Sum and rank the plans of ``length`` steps by their instance evidence.

    The pass runs layer by layer (one plan step at a time) over the merged states of
    :mod:`grounding.posterior.state_lattice`, with numpy over all the states of a layer: their
    log-sum-exp, plan counts and ``top_k`` best partial plans (kept as parent
    pointers and spelled out at the end). Among plans of exactly equal score (plans
    that gaze cannot tell apart, such as two same-coloured cubes swapped), the one
    the plan graph lists first (``glide plans`` order) ranks first.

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
            (without ``beam``); the exact pass counts them on the plan graph first, so
            it refuses before computing any evidence.
        beam: keep at most this many partial plans per node, the most probable
            (approximate; ``None``: exact). Of states with exactly equal summed
            probability at the cut, those whose best plan is listed first are kept.
        progress: called as ``progress(done, total)`` with plan-graph nodes done,
            once per plan step.
        lattice: the :class:`~grounding.posterior.state_lattice.StateLattice` of ``plan_set``
            and ``length`` (made with no ``accept``), when the caller has counted its
            states already (:func:`state_lattice`); made here otherwise.

    Raises:
        PosteriorTooLarge: without ``beam``, the plans share instances in too many
            ways to merge (for instance many cubes into few bins, in any order).

    Returns:
        The :class:`PlanPosterior`; ``num_plans`` is 0 if no plan has that length.
    """
    if beam is not None and beam < 1:
        raise ValueError("beam must be at least 1")
    if top_k < 1:
        raise ValueError("top_k must be at least 1")
    if plan_set.count() == 1:
        return _single_plan(plan_set, length, group_log_evidence, accept, same_groups_as)
    wanted: dict[int, tuple[int, ...]] | None = None
    if same_groups_as is not None:
        wanted = {j: g for _, g in _groups(same_groups_as) for j in g}
    if lattice is None or accept is not None:
        lattice = StateLattice(plan_set, length, accept)
    elif lattice.length != length:
        raise ValueError(f"the lattice is for {lattice.length} steps, not {length}")
    if lattice.empty:
        return PlanPosterior(length, 0, -math.inf, [], 0)
    exact: list[Transition] | None = None
    if beam is None and wanted is None:
        counted = lattice.count_states(max_states)
        if not counted.complete:
            raise _too_large(plan_set.count(), max_states, counted)
        found = lattice.exact_transitions()
        exact = None if found is None else found[0]
    elif beam is None and wanted is not None:  # the MAP class: from the counted lattice
        exact = lattice.class_transitions(wanted)
    pass_ = _Pass(lattice, group_log_evidence, top_k, plan_set.count() >= 2**62)
    states = lattice.start()
    groups: list[tuple[int, ...]] = [()]
    num_states, pruned = 1, False
    done = 0
    for j in range(length):
        if progress is not None:
            progress(done, lattice.num_nodes)
        done += lattice.nodes_at[j]
        if exact is not None:
            transition = exact[j]
        else:
            transition, states = lattice.expand(j, states, groups, wanted)
        pass_.step(j, transition)
        if beam is not None and pass_.num_states > 0:
            keep = pass_.beam_keep(states.node, beam)
            if keep is not None:
                pass_.subset(keep)
                states = states.subset(keep)
                pruned = True
        num_states += pass_.num_states
        if beam is None and num_states > max_states:
            raise _too_large(plan_set.count(), max_states)
        if pass_.num_states == 0:
            break
    if progress is not None:
        progress(lattice.num_nodes, lattice.num_nodes)
    if pass_.num_states == 0:
        return PlanPosterior(length, 0, -math.inf, [], num_states, pruned)
    log_z, num_plans, top = pass_.result()
    return PlanPosterior(length, num_plans, log_z, top, num_states, pruned)


def _places(grouped: np.ndarray) -> np.ndarray:
    """Each element's place in its run of equal values (``grouped``: sorted, shape (n,))."""
    n = len(grouped)
    index = np.arange(n)
    if n == 0:
        return index
    first = np.empty(n, dtype=bool)
    first[0] = True
    np.not_equal(grouped[1:], grouped[:-1], out=first[1:])
    return index - np.maximum.accumulate(np.where(first, index, 0))


class _Pass:
    """The numeric side of the forward pass: arrays over the states of one layer.

    ``log_sum`` (S,): log of the summed probability of the partial plans merged in
    each state; ``count`` (S,): how many; ``score`` / ``key`` (S, K): the best
    partial plans, best first, with their rank in the plan graph's plan order among
    the layer's kept partial plans (``_NONE`` pads). ``history`` holds, per layer,
    each kept partial plan's parent (a flat index into the previous layer's grid), its
    edge, the layer's steps and the previous grid's width.
    """

    def __init__(
        self, lattice: StateLattice, evidence: InstanceEvidence, top_k: int, big: bool
    ) -> None:
        self.lattice = lattice
        self.evidence = evidence
        self.top_k = top_k
        self.dtype: type | np.dtype = object if big else np.int64
        self.log_sum = np.zeros(1)
        self.count = np.ones(1, dtype=self.dtype)
        self.score = np.zeros((1, 1))
        self.key = np.zeros((1, 1), dtype=np.int64)
        self.history: list[tuple[np.ndarray, np.ndarray, list[Step], int]] = []

    @property
    def num_states(self) -> int:
        return len(self.log_sum)

    def step(self, j: int, tr: Transition) -> None:
        """Move the layer's partial plans along ``tr`` to the next layer."""
        ev = self.evidence
        deltas = np.array([ev(s, after) - ev(s, before) for s, before, after in tr.looks])
        delta = deltas[tr.look] if len(deltas) else np.zeros(0)
        n = tr.num_children
        child, src = tr.child, tr.src
        # log-sum-exp per merged state
        v = self.log_sum[src] + delta
        top = np.full(n, -math.inf)
        np.maximum.at(top, child, v)
        finite = top > -math.inf
        shift = np.where(finite, top, 0.0)
        total = np.bincount(child, weights=np.exp(v - shift[child]), minlength=n)
        with np.errstate(divide="ignore"):
            log_sum = np.where(finite, shift + np.log(total), -math.inf)
        count = np.zeros(n, dtype=self.dtype)
        np.add.at(count, child, self.count[src])
        # the top_k best partial plans per merged state
        width = self.score.shape[1]
        cand = self.score[src] + delta[:, None]
        ok = self.key[src] != _NONE
        if width >= self.top_k:  # a pair's k-th plan bounds its state's k-th from below
            floor = np.full(n, -math.inf)
            np.maximum.at(floor, child, np.where(ok[:, -1], cand[:, -1], -math.inf))
            ok &= cand >= floor[child][:, None]
        pair, rank_in = np.nonzero(ok)
        score = cand[pair, rank_in]
        where = child[pair]
        edge = tr.edge[pair]
        edges = self.lattice.layers[j]
        key = self.key[src[pair], rank_in] * self.lattice.max_position + edges.position[edge]
        order = np.lexsort((key, -score, where))
        place = _places(where[order])
        chosen = place < self.top_k
        sel, place = order[chosen], place[chosen]
        k_new = int(place.max()) + 1 if len(place) else 1
        new_score = np.full((n, k_new), -math.inf)
        new_key = np.full((n, k_new), _NONE, dtype=np.int64)
        parent = np.full((n, k_new), _NONE, dtype=np.int64)
        via = np.full((n, k_new), _NONE, dtype=np.int64)
        at = where[sel]
        new_score[at, place] = score[sel]
        rank = np.empty(len(sel), dtype=np.int64)
        rank[np.argsort(key[sel], kind="stable")] = np.arange(len(sel))
        new_key[at, place] = rank
        parent[at, place] = src[pair[sel]] * width + rank_in[sel]
        via[at, place] = edge[sel]
        self.log_sum, self.count, self.score, self.key = log_sum, count, new_score, new_key
        self.history.append((parent, via, edges.steps, width))

    def beam_keep(self, node: np.ndarray, beam: int) -> np.ndarray | None:
        """The states a beam keeps per node (ascending), or None if none is dropped."""
        order = np.lexsort((self.key[:, 0], -self.log_sum, node))
        place = _places(node[order])
        if place.max() < beam:
            return None
        return np.sort(order[place < beam])

    def subset(self, keep: np.ndarray) -> None:
        """Keep only the states at ``keep`` (ascending)."""
        parent, via, steps, width = self.history[-1]
        self.history[-1] = (parent[keep], via[keep], steps, width)
        self.log_sum, self.count = self.log_sum[keep], self.count[keep]
        self.score, self.key = self.score[keep], self.key[keep]

    def result(self) -> tuple[float, int, list[PlanScore]]:
        """``log_z``, the number of plans and the best plans, from the last layer."""
        log_z = float(np.logaddexp.reduce(self.log_sum))
        num_plans = int(self.count.sum())
        width = self.score.shape[1]
        flat_score, flat_key = self.score.ravel(), self.key.ravel()
        valid = np.flatnonzero(flat_key != _NONE)
        order = valid[np.lexsort((flat_key[valid], -flat_score[valid]))][: self.top_k]
        top = []
        for flat in order.tolist():
            steps: list[Step] = []
            index, cur_width = flat, width
            for parent, via, layer_steps, before in reversed(self.history):
                state, rank = divmod(index, cur_width)
                steps.append(layer_steps[int(via[state, rank])])
                index, cur_width = int(parent[state, rank]), before
            score = float(flat_score[flat])
            top.append(PlanScore(tuple(reversed(steps)), score, score - log_z))
        return log_z, num_plans, top
