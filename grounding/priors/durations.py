"""Step durations: a semi-Markov prior on the time between consecutive item ends.

In an assembly the hand sets the rhythm: each pick is followed by a place, and the
time from one item look's end (the grasp, the release) to the next one's is regular
within a demonstration. The plain segment chain (:mod:`grounding.segmentation.segment_chain`) puts
a uniform prior on segmentations, so nothing stops it from drifting by one step for
several picks (ending each pick look on the previous block). This module adds, for
every step ``k >= 1``, a prior on the *interval* ``t(end of item k) - t(end of item
k-1)`` (the transition before item ``k`` and item ``k`` itself), in seconds::

    log(interval / tempo) ~ (1 - w) N(mu_role, sd_role²) + w U(log range)

``role`` is what step ``k`` looks at (``object``: a pick, ``location``: a place),
``tempo`` is the demonstration's own median interval, estimated without labels from
its gaze (:func:`tempo_s`: the median interval of a first segmentation, an EM-like
step), and ``mu``, ``sd`` are learnt from labelled demonstrations
(:func:`fit_durations`). The head (before the first item) and the tail keep free
lengths, as with ``free_ends``.

Inference stays exact: a forward pass over the L item ends, each step summing over
the previous item's end (up to ``max_ratio`` tempos back) and, inside, over where
the item starts (a windowed log-sum-exp), ``O(T D L)`` for ``D`` samples in the
longest interval. The prior is normalised by the same recursion with every
likelihood zero, so evidences stay comparable across plan lengths. Only the MAP
segmentation is provided (posterior memberships raise).

The passes work on ``(D, T)`` tables, one row per interval length. The best pass keeps
maxima only (the chosen interval is found again along the MAP path); steps with the
same item bonus share their windows of item starts; what depends on the sample times,
the tempo and the prior alone (the interval priors, the normaliser) is kept for the
next segmentation of the same program (the gaze offset removed, the self-refinement).
Log-sums leave out terms more than 50 nats below their largest (each weighs less than
``exp(-50)`` of it). A pass that does not need the evidence (``evidence=False``) runs
the best pass alone.
"""

from __future__ import annotations

import logging
import math
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik
from grounding.model.params import Durations
from grounding.segmentation.segment_chain import Segmentation
from grounding.segmentation.segment_options import SegmentationOptions

logger = logging.getLogger(__name__)

_NEG = -np.inf
#: Shortest interval the outlier component of the prior spans (s).
MIN_INTERVAL_S = 0.05
#: Log-sums leave out terms this far below their largest (nats).
NEGLIGIBLE = 50.0
#: The likelihood-free pass runs in linear space while its values span less (nats).
LINEAR_SPAN = 600.0


#: The duration prior's default constraints: free ends, nothing else.
FREE_ENDS = SegmentationOptions(free_ends=True)


def tempo_s(t_s: np.ndarray, bounds: np.ndarray) -> float | None:
    """A demonstration's tempo: the median time between consecutive item ends (s).

    Args:
        t_s: sample times, shape ``(T,)``, seconds.
        bounds: a segmentation, shape ``(2L - 1, 2)``, inclusive sample indices.

    Returns:
        The median interval, or ``None`` with fewer than two items.
    """
    ends = t_s[np.asarray(bounds)[0::2, 1]]
    if ends.shape[0] < 2:
        return None
    return float(np.median(np.diff(ends)))


def interval_log_prior(
    interval_s: np.ndarray, tempo: float, log_mean: float, log_sd: float, params: Durations
) -> np.ndarray:
    """Log density of ``log(interval)`` under the prior, same shape as ``interval_s``.

    Intervals of at most 0 s or beyond ``max_ratio`` tempos are impossible (-inf).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (np.log(interval_s) - math.log(tempo) - log_mean) / log_sd
    normal = -0.5 * z * z - math.log(log_sd * math.sqrt(2 * math.pi))
    top = params.max_ratio * tempo
    span = math.log(top / MIN_INTERVAL_S) if top > MIN_INTERVAL_S else 1.0
    w = params.outlier_weight
    out = np.logaddexp(math.log1p(-w) + normal, math.log(w) - math.log(span)) if w > 0 else normal
    out = params.weight * out
    return np.where((interval_s > 0) & (interval_s <= top), out, _NEG)


def _windows(values: np.ndarray, width: int, before: float = _NEG) -> np.ndarray:
    """``out[o, b] = values[b - o]`` for ``o < width`` (``before`` before index 0).

    Shape ``(width, T)``, each row contiguous: a read-only view (callers that mask copy it).
    """
    t_len = values.shape[0]
    padded = np.concatenate([np.full(width, before), values])
    view = sliding_window_view(padded, t_len)  # view[i] = padded[i : i + T]
    # values[b - o] = padded[width + b - o]: row o is view[width - o]
    return view[width:0:-1]


def _logsumexp0(x: np.ndarray) -> np.ndarray:
    """``log(sum(exp(x), axis=0))``, shape ``(T,)`` of ``(n, T)``; overwrites ``x``.

    Terms more than :data:`NEGLIGIBLE` below their column's largest are left out: each
    weighs less than ``exp(-50)`` of it, far below the rounding of a float.
    """
    top = np.max(x, axis=0)
    shift = np.where(np.isfinite(top), top, 0.0)
    np.subtract(x, shift, out=x)
    kept = np.flatnonzero(x > -NEGLIGIBLE)
    sums = np.bincount(kept % x.shape[1], np.exp(x.ravel()[kept]), minlength=x.shape[1])
    with np.errstate(divide="ignore"):
        return np.log(sums) + shift


@dataclass
class _Geometry:
    """What every pass over one program shares: it depends on the sample times alone.

    Attributes:
        width: W, the most samples an interval between item ends spans, plus one.
        latest: shape ``(T,)``: the latest start of an item that ends at each sample.
        too_late: shape ``(R, T)``: ``too_late[o, b]``: an item ending at ``b`` cannot
            start at ``b - o`` (the rows past ``R`` mask nothing).
        prior: role -> shape ``(W - 2, T)``: the prior of the interval ending at ``b``
            that began ``D = 2 + row`` samples before (an interval holds an item
            and a transition, so ``D >= 2``).
        count: role -> the same plus the log number of item starts inside each
            interval (the likelihood-free pass that normalises the prior), made on
            first use.
        log_count: the normaliser of each set of constraints and roles, made on first use.
    """

    width: int
    latest: np.ndarray
    too_late: np.ndarray
    prior: dict[str, np.ndarray]
    count: dict[str, np.ndarray] = field(default_factory=dict)
    log_count: dict[tuple[object, ...], float] = field(default_factory=dict)


#: The geometries of the programs grounded last (a program is segmented several times:
#: the gaze offset removed, the self-refinement), newest last.
_GEOMETRIES: OrderedDict[tuple[object, ...], _Geometry] = OrderedDict()
_GEOMETRIES_KEPT = 4
_GEOMETRIES_LOCK = threading.Lock()


def _geometry(t_s: np.ndarray, tempo: float, params: Durations, min_item_s: float) -> _Geometry:
    """The shared tables of :func:`segment_with_durations` (cached on their inputs)."""
    key = (t_s.tobytes(), tempo, params.model_dump_json(), min_item_s)
    with _GEOMETRIES_LOCK:
        cached = _GEOMETRIES.get(key)
        if cached is not None:
            _GEOMETRIES.move_to_end(key)
            return cached
    t_len = t_s.shape[0]
    if min_item_s > 0:
        latest = np.searchsorted(t_s, t_s - min_item_s, side="right") - 1
    else:
        latest = np.arange(t_len)
    top_s = params.max_ratio * tempo
    earliest_prev = np.searchsorted(t_s, t_s - top_s, side="left")
    width = max(int(np.max(np.arange(t_len) - earliest_prev)), 2) + 1  # D = 0 .. width - 1
    width = min(width, t_len)
    # dt[D, b] = t_b - t_{b-D}; the prior per role
    with np.errstate(invalid="ignore"):
        dt = t_s[None, :] - _windows(t_s, width)[2:]
    dt = np.where(np.isfinite(dt), dt, np.inf)
    prior = {
        role: interval_log_prior(dt, tempo, mean, sd, params)
        for role, mean, sd in (
            ("object", params.object_log_mean, params.object_log_sd),
            ("location", params.location_log_mean, params.location_log_sd),
        )
    }
    # an item starting at a = b - o needs o >= b - latest(b)
    late = np.arange(t_len) - latest
    rows = int(min(max(int(np.max(late)), 0), width))
    too_late = np.arange(rows)[:, None] < late[None, :]
    geometry = _Geometry(width, latest, too_late, prior)
    with _GEOMETRIES_LOCK:
        _GEOMETRIES[key] = geometry
        while len(_GEOMETRIES) > _GEOMETRIES_KEPT:
            _GEOMETRIES.popitem(last=False)
    return geometry


def _count_table(geo: _Geometry, role: str) -> np.ndarray:
    """``prior[role]`` plus the log number of item starts inside each interval."""
    table = geo.count.get(role)
    if table is None:
        t_len = geo.latest.shape[0]
        # starts a of an item ending at b inside an interval of D samples:
        # max(1, b - D + 2) <= a <= latest(b)
        b = np.arange(t_len)[None, :]
        first = np.maximum(b - np.arange(2, geo.width)[:, None] + 2, 1)
        n = geo.latest[None, :] - first + 1
        with np.errstate(divide="ignore"):
            table = geo.prior[role] + np.where(n > 0, np.log(np.maximum(n, 1)), _NEG)
        geo.count[role] = table
    return table


def segment_with_durations(
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray,
    tempo: float,
    roles: Sequence[str] | None,
    params: Durations,
    options: SegmentationOptions = FREE_ENDS,
    evidence: bool = True,
) -> Segmentation:
    """The MAP segmentation and evidence of the segment chain with a step-duration prior.

    Args:
        pairs: per-pair log-likelihoods of a program of T fixations.
        num_steps: L, the number of plan steps.
        t_s: sample times, shape ``(T,)``, seconds, increasing.
        tempo: the demonstration's median interval between item ends (s).
        roles: what each step looks at (``"object"``, ``"location"``), L entries;
            ``None``: every interval takes the object prior.
        params: the duration prior.
        options: free ends, minimum durations, per-fixation bonuses
            (:class:`~grounding.segmentation.segment_options.SegmentationOptions`;
            default: free ends, nothing else).
        evidence: ``False``: the MAP segmentation alone (its ``log_evidence`` is NaN;
            the two summing passes, most of the cost, are skipped).

    Raises:
        InfeasibleSegmentation: no segmentation meets the constraints (too few
            fixations, an interval longer than ``max_ratio`` tempos).
    """
    free_ends, min_item_s = options.free_ends, options.min_item_s
    min_head_s, t0_s = options.min_head_s, options.t0_s
    item_bonus, trans_bonus = options.item_bonus, options.trans_bonus
    if not (tempo > 0 and math.isfinite(tempo)):
        raise InfeasibleSegmentation(f"tempo {tempo!r} s is not a positive duration")
    t_len = pairs.item.shape[0] + 1
    k_len = 2 * num_steps - 1
    if t_len < k_len:
        raise InfeasibleSegmentation(f"{t_len} fixations cannot fill {k_len} segments")
    geo = _geometry(np.ascontiguousarray(t_s, dtype=np.float64), tempo, params, min_item_s)
    latest = geo.latest
    zero = np.zeros(t_len)
    trans_b = zero if trans_bonus is None else trans_bonus
    c_t = np.concatenate([[0.0], np.cumsum(pairs.trans + trans_b[1:])])
    n_t = pairs.enters_trans + trans_b[1:]
    # steps whose item bonus is the same share their item terms (a role prior gives
    # one bonus per role)
    variant_of: list[int] = []
    items: list[tuple[np.ndarray, np.ndarray]] = []
    seen: dict[bytes, int] = {}
    for k in range(num_steps):
        bonus = zero if item_bonus is None else item_bonus[k]
        key = np.asarray(bonus, dtype=np.float64).tobytes()
        if key not in seen:
            seen[key] = len(items)
            c_i = np.concatenate([[0.0], np.cumsum(pairs.item + bonus[1:])])
            items.append((c_i, pairs.enters_item + bonus[1:]))
        variant_of.append(seen[key])
    # head[a]: everything before item 0 when it starts at a, minus C_0[a]
    c0, n0 = items[variant_of[0]]
    head = np.full(t_len, _NEG)
    head[0] = 0.0
    tail = np.full(t_len, _NEG)
    tail[-1] = 0.0
    if free_ends:
        head[1:] = c_t[:-1] + n0 - c0[1:]
        tail[:-1] = n_t + c_t[-1] - c_t[1:]
        if min_head_s > 0:
            start_s = float(t_s[0]) if t0_s is None else t0_s
            head[t_s - start_s < min_head_s] = _NEG
    role_of = list(roles) if roles is not None else ["object"] * num_steps
    rows, sums = _forward(geo, c_t, n_t, items, variant_of, role_of, head, evidence)
    best = float(np.max(rows[-1] + tail))
    if not np.isfinite(best):
        raise InfeasibleSegmentation(
            f"no split of {t_len} fixations into {k_len} segments has every interval "
            f"between item ends within {params.max_ratio:g} x the tempo {tempo:.2f} s"
        )
    log_evidence = math.nan
    if sums is not None:
        log_z = float(np.logaddexp.reduce(sums[-1] + tail))
        head_ok, tail_ok = np.isfinite(head), np.isfinite(tail)
        count_key = (tuple(role_of), head_ok.tobytes(), tail_ok.tobytes())
        log_count = geo.log_count.get(count_key)
        if log_count is None:
            log_count = _log_count(geo, role_of, head_ok, tail_ok)
            geo.log_count[count_key] = log_count
        log_evidence = log_z - log_count
    bounds = np.zeros((k_len, 2), dtype=np.int64)
    end = int(np.argmax(rows[-1] + tail))
    for k in range(num_steps - 1, -1, -1):
        c_i, n_i = items[variant_of[k]]
        if k == 0:
            lim = int(latest[end])
            window = head[: lim + 1][::-1]
            start = lim - int(np.argmax(window))
            bounds[0] = (start, end)
            break
        role_prior = geo.prior[role_of[k]]
        d = _best_interval(geo, rows[k - 1], c_t, n_t, items[variant_of[k]], role_prior, end)
        prev = end - d
        lim = int(latest[end])
        cand = np.arange(prev + 2, lim + 1)
        g = c_t[cand - 1] + n_i[cand - 1] - c_i[cand]
        start = int(cand[::-1][np.argmax(g[::-1])])
        bounds[2 * k] = (start, end)
        bounds[2 * k - 1] = (prev + 1, start - 1)
        end = prev

    def no_backward() -> tuple[np.ndarray, np.ndarray]:
        raise GroundingError(
            "posterior memberships are not available with segmentation.durations "
            "(use the MAP estimate)"
        )

    return Segmentation(k_len, log_evidence, bounds, no_backward)


def _item_starts(c_t: np.ndarray, item: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``g[a]``: an item starting at ``a >= 1`` after the transition, shape ``(T,)``."""
    c_i, n_i = item
    g = np.full(c_i.shape[0], _NEG)
    g[1:] = c_t[:-1] + n_i - c_i[1:]
    return g


def _start_windows(
    geo: _Geometry, g: np.ndarray, out: np.ndarray, num_rows: int | None = None
) -> np.ndarray:
    """``out[o, b] = g[b - o]`` where an item ending at ``b`` can start there, else -inf.

    Shape ``(W - 2, T)`` (written into ``out``; its first ``num_rows`` rows only, if
    given): the starts inside an interval of ``D = o + 2`` samples.
    """
    width = geo.width
    n = width - 2 if num_rows is None else num_rows
    np.copyto(out[:n], _windows(g, width)[:n])
    rows = min(geo.too_late.shape[0], n)
    out[:rows][geo.too_late[:rows]] = _NEG
    return out


def _running_max(geo: _Geometry, g: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The running maximum over ``o`` of :func:`_start_windows` (written into ``out``).

    Row by row (a loop of ``W`` vector maxima is faster than ``maximum.accumulate``
    along the first axis), the windows read as it goes.
    """
    width = geo.width
    windows = _windows(g, width)[: width - 2]
    rows = min(max(geo.too_late.shape[0], 1), width - 2)
    _start_windows(geo, g, out[:rows], rows)
    np.maximum.accumulate(out[:rows], axis=0, out=out[:rows])
    maximum, prev = np.maximum, out[rows - 1]
    for o in range(rows, width - 2):
        row = out[o]
        maximum(prev, windows[o], out=row)
        prev = row
    return out


def _forward(
    geo: _Geometry,
    c_t: np.ndarray,
    n_t: np.ndarray,
    items: list[tuple[np.ndarray, np.ndarray]],
    variant_of: list[int],
    role_of: list[str],
    head: np.ndarray,
    evidence: bool,
) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """The forward passes over the item ends: best scores and, with ``evidence``, sums.

    Returns:
        Per step, shape ``(T,)``: the best score of the steps so far with the item
        ending at each sample; with ``evidence``, the log sums over every
        segmentation instead of the best (else ``None``).
    """
    latest, width = geo.latest, geo.width
    t_len = latest.shape[0]
    c_first = items[variant_of[0]][0]
    ends = np.maximum.accumulate(head)[np.maximum(latest, 0)] + c_first
    ends[latest < 0] = _NEG
    rows = [ends]
    sums: list[np.ndarray] | None = None
    if evidence:
        ends_sum = np.logaddexp.accumulate(head)[np.maximum(latest, 0)] + c_first
        ends_sum[latest < 0] = _NEG
        sums = [ends_sum]
    first_use = {v: variant_of.index(v) for v in set(variant_of)}
    last_use = {v: k for k, v in enumerate(variant_of)}
    inner_max: dict[int, np.ndarray] = {}
    inner_sum: dict[int, np.ndarray] = {}
    # the tables of a step, and the windows of a variant used by one step only, are
    # written into the same arrays from step to step
    shape = (width - 2, t_len)
    total = np.empty(shape)
    once_max = np.empty(shape)
    once_sum = np.empty(shape) if evidence else None
    for k in range(1, len(variant_of)):
        v = variant_of[k]
        c_i = items[v][0]
        if v not in inner_max:
            # inner[o, b]: the item ending at b starts somewhere in b - o .. latest(b)
            once = first_use[v] == last_use[v]
            g = _item_starts(c_t, items[v])
            if evidence:
                out = once_sum if once and once_sum is not None else np.empty(shape)
                starts = _start_windows(geo, g, out)
                inner_sum[v] = np.logaddexp.accumulate(starts, axis=0, out=starts)
            inner_max[v] = _running_max(geo, g, once_max if once else np.empty(shape))
        prior = geo.prior[role_of[k]]
        f = np.full(t_len, _NEG)
        f[:-1] = rows[-1][:-1] + n_t - c_t[1:]
        np.add(_windows(f, width)[2:], prior, out=total)
        total += inner_max[v]
        rows.append(np.max(total, axis=0) + c_i)
        if sums is not None:
            f_sum = np.full(t_len, _NEG)
            f_sum[:-1] = sums[-1][:-1] + n_t - c_t[1:]
            np.add(_windows(f_sum, width)[2:], prior, out=total)
            total += inner_sum[v]
            sums.append(_logsumexp0(total) + c_i)
        if last_use[v] == k:
            inner_max.pop(v)
            inner_sum.pop(v, None)
    return rows, sums


def _best_interval(
    geo: _Geometry,
    row: np.ndarray,
    c_t: np.ndarray,
    n_t: np.ndarray,
    item: tuple[np.ndarray, np.ndarray],
    prior: np.ndarray,
    end: int,
) -> int:
    """The interval (in samples) the best score of an item ending at ``end`` takes.

    The column ``end`` of :func:`_forward`'s best pass, computed again the same way.
    """
    width = geo.width
    d = np.arange(2, width)
    prev = end - d
    inside = prev >= 0
    f = np.full(d.shape[0], _NEG)
    e = prev[inside]  # at most T - 3: a transition and an item follow
    f[inside] = row[e] + n_t[e] - c_t[e + 1]
    g = _item_starts(c_t, item)
    a = end - np.arange(width - 2)
    starts = np.where(a >= 0, g[np.maximum(a, 0)], _NEG)
    starts[a > geo.latest[end]] = _NEG
    inner = np.maximum.accumulate(starts)
    total = f + prior[:, end]
    total += inner
    return int(np.argmax(total)) + 2


def _count_weights(geo: _Geometry, role: str) -> np.ndarray:
    """``exp`` of :func:`_count_table`, shape ``(W - 2, T)`` (made on first use)."""
    key = f"exp {role}"
    table = geo.count.get(key)
    if table is None:
        table = np.exp(_count_table(geo, role))
        geo.count[key] = table
    return table


def _log_count(
    geo: _Geometry, role_of: list[str], head_ok: np.ndarray, tail_ok: np.ndarray
) -> float:
    """The log total prior weight of every segmentation (every likelihood zero).

    Each step sums in linear space, scaled by the largest value so far, while the
    values span less than :data:`LINEAR_SPAN` (no weight underflows), else in log space.
    """
    latest, width = geo.latest, geo.width
    t_len = latest.shape[0]
    h0 = np.where(head_ok, 0.0, _NEG)
    ends = np.logaddexp.accumulate(h0)[np.maximum(latest, 0)]
    ends[latest < 0] = _NEG
    for role in role_of[1:]:
        f = np.full(t_len, _NEG)
        f[:-1] = ends[:-1]
        finite = f[np.isfinite(f)]
        if finite.size and float(np.max(finite) - np.min(finite)) < LINEAR_SPAN:
            top = float(np.max(finite))
            weights = _windows(np.exp(f - top), width, 0.0)[2:] * _count_weights(geo, role)
            with np.errstate(divide="ignore"):
                ends = np.log(np.sum(weights, axis=0)) + top
        else:
            ends = _logsumexp0(_windows(f, width)[2:] + _count_table(geo, role))
    return float(np.logaddexp.reduce(ends + np.where(tail_ok, 0.0, _NEG)))


def interval_samples(
    t_s: np.ndarray, labels: np.ndarray, roles: Sequence[str]
) -> tuple[list[float], list[str]]:
    """The log intervals between consecutive labelled item ends, over the demo's tempo.

    Args:
        t_s: sample times, shape ``(T,)``, seconds.
        labels: per-sample step index (``>= 0``: that step's item) or a negative code.
        roles: what each step looks at.

    Returns:
        ``log(interval / tempo)`` of each step after the first whose item and the
        previous one are labelled, and the step's role.
    """
    steps = np.unique(labels[labels >= 0])
    ends = {int(s): float(t_s[np.flatnonzero(labels == s)[-1]]) for s in steps}
    pairs = [(k, ends[k] - ends[k - 1]) for k in sorted(ends) if k - 1 in ends]
    gaps = [g for _, g in pairs if g > 0]
    if len(gaps) < 2:
        return [], []
    tempo = float(np.median(gaps))
    out, out_roles = [], []
    for k, gap in pairs:
        if gap > 0 and k < len(roles):
            out.append(math.log(gap / tempo))
            out_roles.append(roles[k])
    return out, out_roles


def fit_durations(
    samples: Sequence[tuple[Sequence[float], Sequence[str]]], base: Durations
) -> Durations:
    """The duration prior's means and spreads, learnt from labelled demonstrations.

    Args:
        samples: per demonstration, :func:`interval_samples`.
        base: the prior whose other settings (outlier weight, range, weight) are kept.

    Raises:
        GlideError: fewer than two intervals of a role.
    """
    from perception.errors import GlideError

    update: dict[str, float] = {}
    for role in ("object", "location"):
        values = np.asarray(
            [v for logs, rs in samples for v, r in zip(logs, rs, strict=True) if r == role]
        )
        if values.size < 2:
            raise GlideError(f"fewer than 2 labelled intervals ending at a {role} look")
        update[f"{role}_log_mean"] = float(np.mean(values))
        update[f"{role}_log_sd"] = float(max(np.std(values), 0.05))
    return base.model_copy(update=update)


def with_durations(
    first: Segmentation,
    params: Durations,
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray,
    roles: Sequence[str] | None,
    options: SegmentationOptions,
    evidence: bool = True,
) -> Segmentation:
    """Segment again with the duration prior, the tempo taken from ``first``'s MAP.

    ``options``: those ``first`` was segmented with; ``evidence``: as
    :func:`segment_with_durations`.

    ``params.iterations`` rounds, each re-estimating the tempo from the last MAP
    segmentation (unsupervised, from the gaze). Falls back to ``first`` when the
    plan has a single step or no split fits the prior (logged).
    """
    seg = first
    for _ in range(params.iterations):
        tempo = tempo_s(t_s, seg.map_bounds)
        if tempo is None or tempo <= 0:
            return seg
        try:
            seg = segment_with_durations(
                pairs,
                num_steps,
                t_s,
                tempo,
                roles,
                params,
                options,
                evidence,
            )
        except InfeasibleSegmentation as err:
            logger.warning("step durations: %s; the segmentation without them is kept", err)
            return seg
    return seg
