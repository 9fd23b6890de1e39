"""Searching glances inside transitions: exact inference over a segment graph.

People search before they act: between one step's look and the next they glance at
other things (cubes to be picked later, distractors) for a few tenths of a second.
In the plain segment chain (:mod:`grounding.segmentation.segment_chain`) such a glance either sits
in a transition, where every one of its samples pays the transition density, or is
taken for an item, and the true item is then merged with its neighbour: the
segmentation slips by one step. Here a transition may hold up to ``max_glances``
glances, each an item-like dwell of its own:

    item_j  trans  [glance  trans]  [glance  trans]  item_{j+1}

A glance's pairs are scored by the item density; entering it costs the prior
``log(glance_prob)``, once per glance whatever its length, and it lasts
exponentially long in seconds (mean ``glance_mean_s``: each pair pays
``dt / glance_mean_s``), so a long look is more likely a step's item than a glance,
at any sample rate. With free ends, the look-around before the first and after the
last item may hold glances too.

The segments form a small graph (a chain with optional detours), and the posterior
over its paths is exact by forward-backward over the graph's nodes in order, each
node a cumulative log-sum-exp over the fixations as in the chain. The prior over
segmentations is uniform over the chain's boundaries with the glances' prior
factors, normalised by the same pass with every likelihood set to zero. The result
is a :class:`~grounding.segmentation.segment_chain.Segmentation` of the usual ``2L - 1``
segments, each glance counted in the transition that holds it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.errors import InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik
from grounding.segmentation.segment_chain import Segmentation, chain_size
from grounding.segmentation.segment_graph import GraphNode, GraphPass
from grounding.segmentation.segment_options import SegmentationOptions

logger = logging.getLogger(__name__)

_NEG = -np.inf

#: Nodes with equal keys score alike: kind, bonus, rising stage, continuation, glance
#: prior, stages skipped.
_Key = tuple[str, int, bool, bool, float, int]


@dataclass(frozen=True)
class _Node:
    """One segment of the graph (or one stage of an item's look).

    Attributes:
        kind: ``"item"``, ``"trans"`` or ``"glance"``.
        segment: the index ``0 .. 2L-2`` of the chain segment it belongs to (-1: the
            look-around before the first item, -2: after the last).
        preds: nodes it may follow (earlier in the list).
        initial: may start at the first fixation.
        final: may end at the last fixation.
        bonus: index into the item bonuses (items only), else -1.
        rise: a rising stage of an item's look (see ``item_rise_s``).
        cont: continues the look of the node before it (its entering pair is a pair
            of that look, not a jump).
        before: glances only: the step the transition leads to (-1: none, the
            look-around after the last item).
        skipped: items only: rising stages passed at once on entering this one.
    """

    kind: str
    segment: int
    preds: tuple[int, ...]
    initial: bool
    final: bool
    bonus: int = -1
    rise: bool = False
    cont: bool = False
    before: int = -1
    skipped: int = 0


def _graph(num_steps: int, free_ends: bool, max_glances: int, rise_stages: int = 0) -> list[_Node]:
    """The segment graph of a plan of ``num_steps`` steps, in topological order."""
    nodes: list[_Node] = []

    def look_around(
        segment: int, after: tuple[int, ...], initial: bool, final: bool, before: int
    ) -> list[int]:
        """A transition with up to ``max_glances`` glances; returns its exits."""
        nodes.append(_Node("trans", segment, after, initial, final))
        last = len(nodes) - 1
        exits = [last]
        for _ in range(max_glances):
            nodes.append(_Node("glance", segment, (last,), False, False, before=before))
            nodes.append(_Node("trans", segment, (len(nodes) - 1,), False, final))
            last = len(nodes) - 1
            exits.append(last)
        return exits

    prev = tuple(look_around(-1, (), True, False, 0)) if free_ends else ()
    for j in range(num_steps):
        last_step = j == num_steps - 1
        # the first item may start at the first fixation (with free ends too: an
        # empty look-around); the last may end at the last one. An item's look may
        # pass rising stages first (a soft minimum duration), then its main stage.
        # From the look-around the look enters its first stage, or a later one with
        # the stages before passed at once (at their leaving factors: a sparse
        # program keeps every split the plain chain has).
        entry: tuple[int, ...] = prev
        stage_exits: tuple[int, ...] = ()
        for stage in range(rise_stages + 1):
            main = stage == rise_stages
            here: list[int] = []
            nodes.append(
                _Node(
                    "item",
                    2 * j,
                    entry,
                    j == 0 and stage == 0,
                    last_step and main,
                    bonus=j,
                    rise=not main,
                    skipped=stage,
                )
            )
            here.append(len(nodes) - 1)
            if stage > 0:
                nodes.append(
                    _Node(
                        "item",
                        2 * j,
                        stage_exits,
                        False,
                        last_step and main,
                        bonus=j,
                        rise=not main,
                        cont=True,
                    )
                )
                here.append(len(nodes) - 1)
            stage_exits = tuple(here)
        item = stage_exits
        if not last_step:
            prev = tuple(look_around(2 * j + 1, item, False, False, j + 1))
        elif free_ends:
            look_around(-2, item, False, True, -1)
    return nodes


@dataclass(frozen=True)
class _Scores:
    """A node's scores: within [a, b] is ``f[b] - g[a]``, entering at a ``enters[a-1]``.

    ``g``, ``f`` (T,) and ``enters`` (T-1,) hold likelihood and prior together;
    ``pg``, ``pf`` and ``penters`` the prior alone (for the count of segmentations;
    ``None``: zero, a number: the same for every pair). Arrays are shared where
    nodes score alike, not copied: a long recording's rows are 4 MB each.
    """

    g: np.ndarray
    f: np.ndarray
    enters: np.ndarray
    pg: np.ndarray | None
    pf: np.ndarray | None
    penters: np.ndarray | float


@dataclass(frozen=True)
class LagTerms:
    """Lagged pairs inside dwells: a look stays at one place, two looks merged do not.

    The consecutive-pair likelihood hardly sees two looks 10 cm apart joined by a
    saccade smeared over a few samples (each step a few centimetres), nor one that
    crosses in a single sample at a low rate. Each fixation of a dwell (an item or a
    glance) is also compared with the first one ``lag_s`` later, by the log ratio of
    "the same look" (exponential distance of mean ``same_m``, with an outlier share)
    to "unrelated points" (mean ``apart_m``): a composite-likelihood term counted
    per fixation.

    Attributes:
        lag_s: the lag (s); dwells last at least this long.
        same_m: mean distance between a look's fixations ``lag_s`` apart (m).
        apart_m: mean distance between unrelated fixations (m).
        outlier_weight: share of outliers in "the same look".
        d_max_m: D_max, the table's diameter or diagonal (m).
    """

    lag_s: float
    same_m: float
    apart_m: float
    outlier_weight: float
    d_max_m: float

    def log_ratio(self, d_m: np.ndarray) -> np.ndarray:
        """Log ratio of same-look to unrelated, per distance (metres), shape as ``d_m``."""
        same = -math.log(self.same_m) - d_m / self.same_m
        if self.outlier_weight > 0:
            same = np.logaddexp(
                math.log1p(-self.outlier_weight) + same,
                math.log(self.outlier_weight / self.d_max_m),
            )
        apart = -math.log(self.apart_m) - d_m / self.apart_m
        return np.asarray(same - apart)


def segment_with_glances(
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray,
    options: SegmentationOptions | None = None,
    max_glances: int = 2,
    glance_prob: float = 0.2,
    glance_mean_s: float = 0.3,
    lag: LagTerms | None = None,
    table_xy_m: np.ndarray | None = None,
    glance_min_s: float = 0.0,
    item_rise_s: float = 0.0,
    item_rise_stages: int = 0,
    glance_prob_before: Sequence[float] | None = None,
) -> Segmentation:
    """The exact posterior over the 2L-1 segments when transitions may hold glances.

    Args:
        pairs: per-pair log-likelihoods of a program of T fixations.
        num_steps: L, the number of plan steps.
        t_s: sample times, shape ``(T,)``, seconds.
        options: free ends, minimum durations, per-fixation bonuses
            (:class:`~grounding.segmentation.segment_options.SegmentationOptions`;
            default: the paper's chain); ``min_item_s`` bounds an item's main look
            (after its rising stages, if any), ``trans_bonus`` applies inside glances too.
        max_glances: most glances in one transition.
        glance_prob: prior factor of each glance (entering one costs its log).
        glance_mean_s: mean duration of a glance (s): each pair inside one costs
            ``dt / glance_mean_s``.
        lag: optional lagged-pair terms of dwells (:class:`LagTerms`); glances and
            items' main stages then last at least ``lag.lag_s``.
        table_xy_m: the fixations, shape ``(T, 2)``, metres (needed with ``lag``).
        glance_min_s: a glance lasts at least this long (s).
        item_rise_s: with ``item_rise_stages``, the mean duration of each rising
            stage of an item's look (s): a soft minimum duration. A look of ``d``
            seconds has prior weight ``P(Erlang(stages, item_rise_s) < d)`` (as
            ``1 - exp(-d / item_rise_s)`` for one stage), in the sampled form:
            each pair inside a stage costs ``dt / item_rise_s``, leaving it
            ``log(1 - exp(-dt / item_rise_s))``. Long looks are not penalised.
        item_rise_stages: how many rising stages (0: off).
        glance_prob_before: optional prior factor of a glance by the step it comes
            before, L values in (0, 1] (such as fewer glances before a place than
            before a pick: people search for what to pick); ``glance_prob`` after
            the last step, and for every step when ``None``.

    Returns:
        The :class:`~grounding.segmentation.segment_chain.Segmentation` of the ``2L - 1`` chain
        segments (a glance belongs to the transition that holds it).

    Raises:
        InfeasibleSegmentation: fewer fixations than segments, or no split meets the
            minimum durations.
    """
    opts = options if options is not None else SegmentationOptions()
    free_ends, min_item_s = opts.free_ends, opts.min_item_s
    min_head_s, t0_s = opts.min_head_s, opts.t0_s
    item_bonus, trans_bonus = opts.item_bonus, opts.trans_bonus
    t_len, k_len = chain_size(pairs, num_steps)
    if min_head_s > 0 and not free_ends:
        raise ValueError("min_head_s needs free_ends")
    if not 0 < glance_prob <= 1 or glance_mean_s <= 0 or max_glances < 0:
        raise ValueError("glance_prob must be in (0, 1], glance_mean_s > 0, max_glances >= 0")
    if item_rise_stages < 0 or (item_rise_stages > 0 and item_rise_s <= 0):
        raise ValueError("item_rise_stages must be >= 0, and item_rise_s > 0 with stages")
    nodes = _graph(num_steps, free_ends, max_glances, item_rise_stages)
    dt = np.diff(t_s)
    within_of = {
        "item": pairs.item,
        "trans": pairs.trans,
        "glance": pairs.item - dt / glance_mean_s,
    }
    enters_of = {
        "item": pairs.enters_item,
        "trans": pairs.enters_trans,
        "glance": pairs.enters_item,
    }
    if glance_prob_before is not None:
        if len(glance_prob_before) != num_steps or not all(0 < q <= 1 for q in glance_prob_before):
            raise ValueError("glance_prob_before needs one value in (0, 1] per step")
        log_glance_before = [math.log(q) for q in glance_prob_before]
    else:
        log_glance_before = [math.log(glance_prob)] * num_steps
    log_glance = math.log(glance_prob)
    if item_rise_stages > 0:
        rise_stay = -dt / item_rise_s
        with np.errstate(divide="ignore"):
            rise_leave = np.log(-np.expm1(-dt / item_rise_s))

    # Lagged pairs: r[i] scores fixation i against the first one lag_s later; a dwell
    # [a, b] holds the pairs i = a .. last_lagged[b], so its score is separable:
    # R[last_lagged[b] + 1] - R[a].
    lag_end = np.zeros(t_len)
    lag_start = np.zeros(t_len)
    if lag is not None:
        if table_xy_m is None:
            raise ValueError("lag needs table_xy_m")
        partner = np.searchsorted(t_s, t_s + lag.lag_s, side="left")
        has = partner < t_len
        r = np.zeros(t_len)
        r[has] = lag.log_ratio(np.linalg.norm(table_xy_m[partner[has]] - table_xy_m[has], axis=1))
        cum_r = np.concatenate([[0.0], np.cumsum(r)])
        last_lagged = np.searchsorted(partner, np.arange(t_len), side="right") - 1
        lag_end = cum_r[last_lagged + 1]
        lag_start = cum_r[:-1]
    lag_s = lag.lag_s if lag is not None else 0.0

    def min_s(node: _Node) -> float:
        """The shortest duration of a node (s)."""
        if node.kind == "item":
            return 0.0 if node.rise else max(min_item_s, lag_s)
        return max(glance_min_s, lag_s) if node.kind == "glance" else 0.0

    def arrays(node: _Node) -> _Scores:
        bonus = (
            item_bonus[node.bonus]
            if node.kind == "item" and item_bonus is not None
            else trans_bonus
            if node.kind != "item"
            else None
        )
        within = within_of[node.kind]
        enters = within_of[node.kind] if node.cont else enters_of[node.kind]
        if bonus is not None:
            within, enters = within + bonus[1:], enters + bonus[1:]
        prior_enters: np.ndarray | float
        if node.cont:  # leaving the rising stage before
            prior_enters = rise_leave
        elif node.skipped:  # entering after rising stages passed at once
            prior_enters = node.skipped * rise_leave
        else:
            log_prob = log_glance_before[node.before] if node.before >= 0 else log_glance
            prior_enters = log_prob if node.kind == "glance" else 0.0
        c = np.concatenate([[0.0], np.cumsum(within)])
        pc = None
        if node.rise:
            pc = np.concatenate([[0.0], np.cumsum(rise_stay)])
            c += pc
        no_prior = not isinstance(prior_enters, np.ndarray) and prior_enters == 0.0
        total_enters = enters if no_prior else enters + prior_enters
        if node.kind == "trans":
            return _Scores(c, c, total_enters, pc, pc, prior_enters)
        # a dwell's lagged pairs: from its first stage's start to its main stage's end
        g = c if node.cont or lag is None else c + lag_start
        f = c if node.rise or lag is None else c + lag_end
        return _Scores(g, f, total_enters, pc, pc, prior_enters)

    # latest start of a node ending at b, earliest end of one starting at a
    shortest = sorted({min_s(n) for n in nodes} - {0.0})
    latest = {v: np.searchsorted(t_s, t_s - v, side="right") - 1 for v in shortest}
    earliest = {v: np.searchsorted(t_s, t_s + v, side="left") for v in shortest}
    head_ok = np.ones(t_len, dtype=bool)
    if min_head_s > 0:
        start_s = float(t_s[0]) if t0_s is None else t0_s
        head_ok = t_s - start_s >= min_head_s
        if not head_ok[: t_len - k_len + 1].any():
            raise InfeasibleSegmentation(
                f"no {k_len} segments fit after the first {min_head_s:g} s (min_head_s)"
            )

    cache: dict[_Key, _Scores] = {}

    def key_of(node: _Node) -> _Key:
        """Nodes with the same key have the same arrays."""
        bonus = node.bonus if node.kind == "item" and item_bonus is not None else -1
        log_prob = (
            (log_glance_before[node.before] if node.before >= 0 else log_glance)
            if node.kind == "glance"
            else 0.0
        )
        return node.kind, bonus, node.rise, node.cont, log_prob, node.skipped

    def scored_arrays(node: _Node) -> _Scores:
        key = key_of(node)
        if key not in cache:
            cache[key] = arrays(node)
        return cache[key]

    # The forward sums, the prior-weighted count of the segmentations (the same with
    # every likelihood zero: the glances' and rising stages' prior factors only) and
    # the Viterbi maxima: one pass over the graph, in memory that does not grow with
    # it (grounding.segmentation.segment_graph).
    def graph_node(node: _Node) -> GraphNode:
        sc = scored_arrays(node)
        shortest_s = min_s(node)
        return GraphNode(
            preds=node.preds,
            initial=node.initial,
            final=node.final,
            g=sc.g,
            f=sc.f,
            enters=sc.enters,
            count_g=sc.pg if sc.pg is not None and sc.pg.any() else None,
            count_f=sc.pf if sc.pf is not None and sc.pf.any() else None,
            count_enters=sc.penters,
            latest=latest[shortest_s] if shortest_s > 0 else None,
            earliest=earliest[shortest_s] if shortest_s > 0 else None,
            start_ok=head_ok
            if node.kind == "item" and node.segment == 0 and not node.cont and min_head_s > 0
            else None,
        )

    lattice = GraphPass([graph_node(n) for n in nodes])
    log_z = lattice.log_z
    if not np.isfinite(log_z):
        raise InfeasibleSegmentation(
            f"no way to split {t_len} fixations into {k_len} segments with items of at "
            f"least {min_item_s:g} s" + (f" after the first {min_head_s:g} s" if min_head_s else "")
        )
    log_prior = -lattice.log_count
    bounds = np.zeros((k_len, 2), dtype=np.int64)
    seen: set[int] = set()
    for node_i, a, b in lattice.path:
        k = nodes[node_i].segment
        if k < 0:
            continue
        if k not in seen:
            bounds[k] = (a, b)
            seen.add(k)
        else:
            bounds[k, 1] = b

    def backward() -> tuple[np.ndarray, np.ndarray]:
        # a segment starts at a node none of whose predecessors is in it (an item's
        # later stages, a glance and the transition after it continue their segment)
        first_of_segment = [
            n.segment
            if n.segment >= 0 and all(nodes[p].segment != n.segment for p in n.preds)
            else -1
            for n in nodes
        ]
        last_end = [n.kind == "item" and n.final for n in nodes]
        return lattice.posterior(first_of_segment, last_end, k_len)

    return Segmentation(k_len, log_z + log_prior, bounds, backward)
