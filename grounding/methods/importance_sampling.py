"""The paper's Algorithm 1 (importance sampling), kept faithfully as the reference method.

Plans drawn uniformly from P_T, boundaries from a symmetric Dirichlet with alpha =
2L, importance weights from the likelihood of eqs. 3-5, the weighted average of the
boundaries, then a Gaussian with diagonal covariance per item of interest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grounding.model.instances import beliefs, instance_keys, summarise
from grounding.model.likelihood import pair_loglik
from grounding.model.params import PAPER, ModelParams
from grounding.model.plan_protocol import PlanSet, Step
from grounding.model.preparation import prepare
from grounding.posterior.grounding_result import Grounding, Progress
from grounding.posterior.plan_posterior import PlanScore
from grounding.segmentation.feasibility import check_length
from grounding.segmentation.segment_bounds import item_weights, labels_from_bounds
from perception.fixations.program import FixationProgram


@dataclass(frozen=True)
class ISOptions:
    """The importance-sampling method's options (:func:`ground_is` takes them as keywords).

    Attributes:
        n_samples: N_samples, the number of importance samples.
        seed: seed of the sampler.
        top_k: plans kept in the posterior summary (by summed weight).
    """

    n_samples: int = 10_000
    seed: int = 0
    top_k: int = 5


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
        n_samples: see :class:`ISOptions`.
        seed: see :class:`ISOptions`.
        top_k: see :class:`ISOptions`.
        progress: called as ``progress(done, total)`` every chunk of samples.

    Raises:
        GroundingError: fewer usable fixations than segments.
    """
    return run_is(program, plan_set, params, ISOptions(n_samples, seed, top_k), progress)


def run_is(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    options: ISOptions,
    progress: Progress | None = None,
) -> Grounding:
    """:func:`ground_is` with its options as one :class:`ISOptions` (as the registry calls it).

    Raises:
        GroundingError: fewer usable fixations than segments.
    """
    n_samples, seed, top_k = options.n_samples, options.seed, options.top_k
    rng = np.random.default_rng(seed)
    check_length(program, max(plan_set.plan_lengths()))
    program = prepare(program, params)
    xy = program.table_xy_m
    t_len = len(program)
    check_length(program, max(plan_set.plan_lengths()))
    pairs = pair_loglik(xy, program.table.d_max_m, params.likelihood)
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
    summary = summarise(item_weights(bounds, xy, params.instances.trim), xy)
    instances = beliefs(plan, summary, xy, tower_drift=params.instances.tower_drift)
    ess = float(weights.sum() ** 2 / (weights**2).sum())
    log_evidence = float(np.log(weights.mean()) + log_ws.max())
    return Grounding(
        method="is",
        params=params,
        program=program,
        plan=plan,
        step_bounds=bounds[0::2].copy(),
        labels=labels_from_bounds(bounds, t_len),
        summary=summary,
        instances=instances,
        step_keys=instance_keys(plan),
        top=top,
        num_plans=plan_set.count(),
        log_evidence=log_evidence,
        details={"n_samples": n_samples, "seed": seed, "effective_sample_size": ess},
    )
