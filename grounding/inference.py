"""Grounding a fixation program against a plan set: the two inference methods.

``exact`` (default): the exact posterior over segment boundaries for each plan
length (forward-backward, :mod:`grounding.segmentation`), its MAP segmentation (or
the posterior memberships), and the posterior over plans computed on the plan
graph from which steps share an instance (:mod:`grounding.plan_posterior`). The
plan posterior is exact given the segmentation; the two stages are not iterated.

``is``: the paper's Algorithm 1, faithfully: plans drawn uniformly from P_T,
boundaries from a symmetric Dirichlet with alpha = 2L, importance weights from the
likelihood of eqs. 3-5, the weighted average of the boundaries, then a Gaussian
with diagonal covariance per item of interest.

Both return a :class:`Grounding`; methods are looked up by name in ``METHODS``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from grounding.despike import spike_mask
from grounding.instances import (
    GroupEvidence,
    InstanceBelief,
    InstanceKey,
    SegmentSummary,
    beliefs,
    dominant_dwells,
    instance_keys,
    summarise,
)
from grounding.likelihood import pair_loglik
from grounding.params import PAPER, ROBUST, ModelParams
from grounding.plan_posterior import PlanScore, PosteriorTooLarge, plan_posterior
from grounding.plans import PlanSet, Step
from grounding.segmentation import segment
from perception.errors import GlideError
from perception.fixations import FixationProgram

logger = logging.getLogger(__name__)

Progress = Callable[[int, int], None]


class GroundingError(GlideError):
    """The fixation program cannot be grounded against the plan set."""


@dataclass(frozen=True)
class Grounding:
    """The result of grounding one fixation program.

    Attributes:
        method: ``"exact"`` or ``"is"``.
        params: the model parameters used.
        program: the fixations inference ran on (after despiking, if enabled).
        plan: the chosen plan (the MAP plan).
        step_bounds: shape ``(L, 2)``: inclusive fixation index range of each step's
            item segment (MAP or weighted-average boundaries).
        labels: shape ``(T,)``: segment index ``0..2L-2`` of every fixation (even:
            the item segment of step ``k // 2``; odd: a transition).
        summary: the item segments' weights and statistics.
        instances: belief per instance.
        step_keys: the instance each step looks at.
        top: the best plans with their posterior log-probabilities.
        num_plans: size of P_T.
        log_evidence: log p(F) up to the constant of the chosen method.
        details: method-specific figures (samples, effective sample size, ...).
    """

    method: str
    params: ModelParams
    program: FixationProgram
    plan: tuple[Step, ...]
    step_bounds: np.ndarray
    labels: np.ndarray
    summary: SegmentSummary
    instances: dict[InstanceKey, InstanceBelief]
    step_keys: list[InstanceKey]
    top: list[PlanScore]
    num_plans: int
    log_evidence: float
    details: dict[str, Any] = field(default_factory=dict)


def _check_length(program: FixationProgram, length: int) -> None:
    needed = 2 * length - 1
    if len(program) < needed:
        raise GroundingError(
            f"only {len(program)} usable fixations for {needed} segments "
            f"({length} plan steps); each segment needs at least one",
            program.source,
        )


def prepare(program: FixationProgram, params: ModelParams) -> FixationProgram:
    """The program inference runs on: with ``params.despike``, outliers removed."""
    if not params.despike:
        return program
    keep = ~spike_mask(program.table_xy_m)
    if keep.all():
        return program
    return replace(program, t_s=program.t_s[keep], table_xy_m=program.table_xy_m[keep])


def roles_by_step(plan_set: PlanSet, length: int) -> list[str] | None:
    """What each step of a plan of ``length`` steps looks at, if all plans agree."""
    roles: list[set[str]] = [set() for _ in range(length)]
    frontier, seen = [plan_set.root], {plan_set.root}
    while frontier:
        nxt = []
        for node in frontier:
            d = plan_set.depth(node)
            if d >= length or plan_set.is_final(node):
                continue
            for step, child in plan_set.successors(node):
                roles[d].add(step.looks_at)
                if child not in seen:
                    seen.add(child)
                    nxt.append(child)
        frontier = nxt
    if any(len(r) != 1 for r in roles):
        return None
    return [next(iter(r)) for r in roles]


def _role_bonus(
    program: FixationProgram, plan_set: PlanSet, length: int, params: ModelParams
) -> tuple[list[np.ndarray] | None, np.ndarray | None]:
    prior = params.role_prior
    if prior is None:
        return None, None
    roles = roles_by_step(plan_set, length)
    if roles is None:
        logger.warning("plans of %d steps differ in what each step looks at: no role prior", length)
        return None, None
    xy = program.table_xy_m
    by_role = {r: prior.log_density(r, xy) for r in set(roles)}
    return [by_role[r] for r in roles], prior.log_density("transition", xy)


def _labels_from_bounds(bounds: np.ndarray, t_len: int) -> np.ndarray:
    labels = np.zeros(t_len, dtype=np.int64)
    for k, (a, b) in enumerate(bounds):
        labels[int(a) : int(b) + 1] = k
    return labels


def _indicator(
    bounds: np.ndarray, xy: np.ndarray, trim: bool, choose: str = "longest"
) -> np.ndarray:
    """Item-segment weights (L, T) from all-segment bounds (K, 2).

    With ``trim``, only the longest dwell of each segment counts.
    """
    items = bounds[0::2]
    if trim:
        return dominant_dwells(xy, items, choose=choose)
    w = np.zeros((items.shape[0], xy.shape[0]))
    for j, (a, b) in enumerate(items):
        w[j, int(a) : int(b) + 1] = 1.0
    return w


def _part(progress: Progress | None, i: int, n: int) -> Progress | None:
    """Part ``i`` of ``n`` of a progress callback counting to 1,000."""
    if progress is None:
        return None
    report = progress

    def update(done: int, total: int) -> None:
        report((1000 * i + 1000 * done // max(total, 1)) // n, 1000)

    return update


def ground_exact(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams = ROBUST,
    estimate: str = "map",
    top_k: int = 5,
    progress: Progress | None = None,
    beam: int | None = None,
) -> Grounding:
    """Ground with exact segment inference and the plan posterior on the graph.

    Args:
        program: the fixation program.
        plan_set: P_T.
        params: the model (default: GLIDE's robust model).
        estimate: ``"map"`` (instances from the MAP segmentation) or
            ``"posterior"`` (fixations weighted by their posterior membership).
        top_k: plans kept in the posterior summary.
        progress: called as ``progress(done, total)`` as the plan posterior runs,
            in thousandths of the work (plan lengths in turn).
        beam: keep at most this many partial plans per plan-graph node in the plan
            posterior (approximate, for plan sets whose steps share instances in too
            many ways; :func:`~grounding.plan_posterior.plan_posterior`). ``None``:
            exact.

    Raises:
        GroundingError: fewer usable fixations than segments, no split of them
            meets the minimum durations (``min_item_s``, ``min_head_s``), or the
            exact plan posterior needs too many states (use ``beam``).
    """
    if estimate not in ("map", "posterior"):
        raise ValueError("estimate must be 'map' or 'posterior'")
    _check_length(program, min(plan_set.plan_lengths()))
    program = prepare(program, params)
    xy = program.table_xy_m
    t_len = len(program)
    lengths = list(plan_set.plan_lengths())
    _check_length(program, lengths[0])
    pairs = pair_loglik(xy, program.table.d_max_m, params, program.t_s)
    per_length = []
    unfit: list[str] = []
    for i, length in enumerate(lengths):
        if t_len < 2 * length - 1:
            continue
        item_bonus, trans_bonus = _role_bonus(program, plan_set, length, params)
        try:
            seg = segment(
                pairs,
                length,
                free_ends=params.free_ends,
                t_s=program.t_s,
                min_item_s=params.min_item_s,
                item_bonus=item_bonus,
                trans_bonus=trans_bonus,
                min_head_s=params.min_head_s if params.free_ends else 0.0,
                t0_s=program.t0_s,
            )
        except ValueError as err:  # no split meets the minimum durations: try other lengths
            unfit.append(f"{length} plan steps: {err}")
            continue
        if estimate == "map":
            weights = _indicator(seg.map_bounds, xy, params.trim_items, params.trim_choice)
        else:
            weights = seg.membership()[0::2]
        summary = summarise(weights, xy)
        evidence = GroupEvidence(summary, params.revisit_sigma_m, program.table.area_m2)
        try:
            post = plan_posterior(
                plan_set,
                length,
                evidence,
                top_k=top_k,
                beam=beam,
                progress=_part(progress, i, len(lengths)),
            )
        except PosteriorTooLarge as err:
            raise GroundingError(err.message, program.source) from err
        per_length.append((seg, summary, post))
        if progress is not None:
            progress((i + 1) * 1000 // len(lengths), 1000)
    if not per_length:
        raise GroundingError(f"cannot segment {'; '.join(unfit)}", program.source)
    total_plans = plan_set.count()
    log_prior = -math.log(total_plans)
    totals = [seg.log_evidence + post.log_z for seg, _, post in per_length]
    log_evidence = float(np.logaddexp.reduce(totals)) + log_prior
    scored = []
    for (seg, summary, post), _total in zip(per_length, totals, strict=True):
        for p in post.top:
            log_prob = seg.log_evidence + p.score + log_prior - log_evidence
            scored.append((log_prob, seg, summary, p))
    scored.sort(key=lambda x: -x[0])
    _, seg, summary, _ = scored[0]
    top = [PlanScore(p.steps, p.score, lp) for lp, _, _, p in scored[:top_k]]
    plan = top[0].steps
    instances = beliefs(plan, summary, xy, tower_drift=params.tower_drift)
    # The MAP plan's class: the plans that group steps into instances as it does.
    same = next(post for s, _, post in per_length if s is seg)
    if same.num_plans > 1:
        evidence = GroupEvidence(summary, params.revisit_sigma_m, program.table.area_m2)
        same = plan_posterior(
            plan_set, len(plan), evidence, top_k=1, same_groups_as=plan, beam=beam
        )
    class_log_prob = seg.log_evidence + same.log_z + log_prior - log_evidence
    return Grounding(
        method="exact",
        params=params,
        program=program,
        plan=plan,
        step_bounds=seg.map_bounds[0::2].copy(),
        labels=_labels_from_bounds(seg.map_bounds, t_len),
        summary=summary,
        instances=instances,
        step_keys=instance_keys(plan),
        top=top,
        num_plans=total_plans,
        log_evidence=log_evidence,
        details={
            "estimate": estimate,
            "lengths": lengths,
            "map_class_size": same.num_plans,
            "map_class_probability": float(math.exp(min(class_log_prob, 0.0))),
            "beam": beam,
            "pruned": any(post.pruned for _, _, post in per_length) or same.pruned,
        },
    )


def ground_is(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams = PAPER,
    n_samples: int = 10_000,
    seed: int = 0,
    top_k: int = 5,
    progress: Progress | None = None,
) -> Grounding:
    """The paper's Algorithm 1 (importance sampling), as the reference method.

    Args:
        program: the fixation program.
        plan_set: P_T.
        params: the likelihood (default: the paper's).
        n_samples: N_samples.
        seed: seed of the sampler.
        top_k: plans kept in the posterior summary (by summed weight).
        progress: called as ``progress(done, total)`` every chunk of samples.

    Raises:
        GroundingError: fewer usable fixations than segments.
    """
    rng = np.random.default_rng(seed)
    _check_length(program, max(plan_set.plan_lengths()))
    program = prepare(program, params)
    xy = program.table_xy_m
    t_len = len(program)
    _check_length(program, max(plan_set.plan_lengths()))
    pairs = pair_loglik(xy, program.table.d_max_m, params, program.t_s)
    cum_item = np.concatenate([[0.0], np.cumsum(pairs.item)])
    cum_trans = np.concatenate([[0.0], np.cumsum(pairs.trans)])
    single = plan_set.count() == 1
    fixed_plan = tuple(plan_set.sample(rng)) if single else None
    chunk = 1000
    # Bookkeeping in arrays: each sample's plan is an index into ``distinct`` and its
    # boundaries are kept per plan length, so the per-sample cost is the draw itself.
    distinct: list[tuple[Step, ...]] = [fixed_plan] if fixed_plan is not None else []
    index_of: dict[tuple[Step, ...], int] = {}
    plan_idx = np.empty(n_samples, dtype=np.int64)
    sample_len = np.empty(n_samples, dtype=np.int64)
    log_ws = np.empty(n_samples)
    rows_by_len: dict[int, list[np.ndarray]] = {}
    bounds_by_len: dict[int, list[np.ndarray]] = {}
    done = 0
    while done < n_samples:
        n = min(chunk, n_samples - done)
        # Step 1: plans drawn uniformly from P_T.
        if fixed_plan is not None:
            plan_idx[done : done + n] = 0
        else:
            for i in range(done, done + n):
                plan = tuple(plan_set.sample(rng))
                j = index_of.setdefault(plan, len(distinct))
                if j == len(distinct):
                    distinct.append(plan)
                plan_idx[i] = j
        plan_len = np.fromiter((len(p) for p in distinct), np.int64, len(distinct))
        sample_len[done : done + n] = plan_len[plan_idx[done : done + n]]
        lengths = sample_len[done : done + n]
        for length in np.unique(lengths):
            rows = np.flatnonzero(lengths == length)
            k_len = 2 * int(length) - 1
            # Step 2: boundaries from a symmetric Dirichlet(alpha = 2L), scaled to T.
            props = rng.dirichlet(np.full(k_len, 2.0 * int(length)), size=rows.size)
            cum_props = np.concatenate([np.zeros((rows.size, 1)), np.cumsum(props, axis=1)], axis=1)
            edges = np.rint(cum_props * t_len).astype(np.int64)
            edges[:, -1] = t_len
            starts, ends = edges[:, :-1], edges[:, 1:] - 1  # segment k: fixations [s_k, l_k]
            # Step 3: eqs. 3-5: pairs inside a segment get their likelihood, others 1.
            hi = np.maximum(ends, starts)
            log_w = np.zeros(rows.size)
            for k in range(k_len):
                cum = cum_item if k % 2 == 0 else cum_trans
                log_w += cum[hi[:, k]] - cum[starts[:, k]]
            log_ws[done + rows] = log_w
            rows_by_len.setdefault(int(length), []).append(done + rows)
            bounds_by_len.setdefault(int(length), []).append(np.stack([starts, ends], axis=2))
        done += n
        if progress is not None:
            progress(done, n_samples)
    weights = np.exp(log_ws - log_ws.max())
    # Weighted average of the boundaries, among samples of the winning length.
    by_len = {length: float(weights[sample_len == length].sum()) for length in rows_by_len}
    length = max(by_len, key=lambda k: by_len[k])
    keep = np.concatenate(rows_by_len[length])
    w_arr = weights[keep]
    bounds_arr = np.concatenate(bounds_by_len[length]).astype(float)
    mean_bounds = np.tensordot(w_arr / w_arr.sum(), bounds_arr, axes=1)
    bounds = np.rint(mean_bounds).astype(np.int64)
    bounds[:, 1] = np.maximum(bounds[:, 1], bounds[:, 0])
    # The plan: summed weight per distinct plan (plans of one length tie in eqs. 3-5).
    plan_weight = np.bincount(plan_idx[keep], weights=w_arr, minlength=len(distinct))
    total_w = float(weights.sum())
    kept_plans = np.unique(plan_idx[keep])
    ranked = sorted(kept_plans.tolist(), key=lambda j: -plan_weight[j])[:top_k]
    top = [
        PlanScore(distinct[j], math.log(plan_weight[j]), math.log(plan_weight[j] / total_w))
        for j in ranked
    ]
    plan = top[0].steps
    # Step 4: a diagonal Gaussian per item of interest.
    summary = summarise(_indicator(bounds, xy, params.trim_items, params.trim_choice), xy)
    instances = beliefs(plan, summary, xy, tower_drift=params.tower_drift)
    ess = float(weights.sum() ** 2 / (weights**2).sum())
    log_evidence = float(np.log(weights.mean()) + log_ws.max())
    return Grounding(
        method="is",
        params=params,
        program=program,
        plan=plan,
        step_bounds=bounds[0::2].copy(),
        labels=_labels_from_bounds(bounds, t_len),
        summary=summary,
        instances=instances,
        step_keys=instance_keys(plan),
        top=top,
        num_plans=plan_set.count(),
        log_evidence=log_evidence,
        details={"n_samples": n_samples, "seed": seed, "effective_sample_size": ess},
    )


class Method(Protocol):
    """An inference method: fixation program x plan set -> grounding."""

    def __call__(
        self, program: FixationProgram, plan_set: PlanSet, params: ModelParams, **options: Any
    ) -> Grounding:
        """Ground ``program`` against ``plan_set``."""
        ...


#: Inference methods by name (the CLI's ``--method`` choices).
METHODS: dict[str, Callable[..., Grounding]] = {"exact": ground_exact, "is": ground_is}
#: Each method's default model.
DEFAULT_PARAMS: dict[str, ModelParams] = {"exact": ROBUST, "is": PAPER}
