"""Online grounding: the step under way, the plan so far and the next target, per sample.

:class:`OnlineGrounder` takes gaze samples ``(t_s, x_m, y_m)`` one at a time, while
the person works, and keeps:

1. the program inference runs on, prepared as it comes
   (:mod:`grounding.model.online_preparation`: the same samples as offline); each
   binned sample goes into the filters at once, and when the despike rounds drop it
   (0.3 s later) the filters go back to a snapshot taken before it;
2. per plan length, a forward filter over the segment graph with glances
   (:mod:`grounding.segmentation.online_glances`): each prepared sample costs
   ``O(nodes)``, whatever the recording's length;
3. a forward filter over the merged plan states (:mod:`grounding.posterior.online_plans`),
   advanced by one layer when a step's look is known, and redone from the first look
   whose bounds changed.

What it reports (an :class:`Update` per prepared sample): the step under way is the
most probable one under the forward sums, each node's weighed by the number of
segmentations that can still complete it (the rest of the demonstration taken to go
on at its pace so far: an approximation, as the end is not known yet); the looks of
the steps so far come from the MAP path through every sample so far that is inside
that step, traced back in one step per segment (a smoother: the looks are revised as
samples come); with ``lag_s`` the step is read on that path ``lag_s`` before the newest
sample (a fixed-lag estimate). :meth:`OnlineGrounder.finish` ends the
stream and returns the :class:`~grounding.posterior.grounding_result.Grounding` of the
offline exact pass (:func:`~grounding.methods.exact.ground_exact`): the filters' own
MAP segmentations and evidence go through the same plan posterior, so the plan and
the instances are the offline ones.

Online grounding runs the model with glance segments (GLIDE's robust model) and
refuses what needs the whole recording first: the step-duration prior (the tempo is
the demonstration's median step), rising stages and lagged pairs, known places with
their gaze offset removed, self-refinement, a look prior, posterior memberships.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.methods.exact_options import ExactOptions
from grounding.methods.exact_pass import ground_segmented
from grounding.methods.step_segments import roles_by_step, segment_length
from grounding.model.instances import SegmentSummary, instance_keys, key_name
from grounding.model.likelihood import PairLogLik, pair_loglik, per_second, per_second_weight
from grounding.model.online_preparation import OnlinePreparation
from grounding.model.params import ROBUST, ModelParams
from grounding.model.plan_protocol import PlanSet, Step
from grounding.posterior.grounding_result import Grounding
from grounding.posterior.online_beam import OnlineBeamPlanFilter
from grounding.posterior.online_plans import OnlinePlanFilter
from grounding.posterior.plan_posterior import (
    DEFAULT_MAX_STATES,
    GroupEvidence,
    PosteriorTooLarge,
)
from grounding.segmentation.online_glances import OnlineGlanceGraph
from grounding.segmentation.segment_chain import Segmentation, dominant_dwells
from perception.errors import InputFileError, OptionError
from perception.fixations.program import FixationProgram
from perception.geometry.table import TableOutline

#: Prepared samples whose median interval fixes the per-second pair weight
#: (``pair_weight_hz``); the filters start once they are in.
WEIGHT_SAMPLES = 30


@dataclass(frozen=True)
class InstanceEstimate:
    """Where one instance is, from the looks of the MAP plan so far.

    Attributes:
        name: the instance (``blue-1``, ``blue-1@2`` after two moves).
        steps: the steps that looked at it.
        mean_m: shape ``(2,)``: its position, table frame, metres.
        cov_m2: shape ``(2, 2)``: the covariance of that position, m².
    """

    name: str
    steps: tuple[int, ...]
    mean_m: np.ndarray
    cov_m2: np.ndarray


@dataclass(frozen=True)
class TargetEstimate:
    """The predicted next step.

    Attributes:
        step: its index in the plan.
        text: its ``(action object location)``.
        item: the symbol the person will look at.
        xy_m: where that item was seen already (table frame, metres), or ``None``.
        probability: the probability of this step.
    """

    step: int
    text: str
    item: str
    xy_m: np.ndarray | None
    probability: float


@dataclass(frozen=True)
class Update:
    """What the online grounding estimates after one prepared sample.

    Attributes:
        t_s: the newest sample fed (s).
        at_s: the time the step estimate is about: the newest sample in the filters
            (binned, not yet despiked), less the lag (s).
        step: the step under way (index in the plan; -1: none begun yet).
        step_text: its ``(action object location)`` on the MAP plan so far.
        step_p: ``P(step under way) * P(that text | the looks so far)``.
        prefix: the MAP plan so far (the steps looked at, the last maybe going on).
        instances: the instances of the MAP plan so far.
        next_target: the predicted next step, or ``None`` after the last.
        compute_ms: the time the sample took (preparing, filtering, estimating), ms.
    """

    t_s: float
    at_s: float
    step: int
    step_text: str | None
    step_p: float
    prefix: tuple[str, ...]
    instances: tuple[InstanceEstimate, ...]
    next_target: TargetEstimate | None
    compute_ms: float

    def to_json(self) -> dict[str, Any]:
        """The update as one JSON object (numbers rounded to what they mean)."""
        nxt = self.next_target
        return {
            "t_s": round(self.t_s, 6),
            "at_s": round(self.at_s, 6),
            "step": self.step,
            "step_text": self.step_text,
            "step_p": round(self.step_p, 6),
            "prefix": list(self.prefix),
            "instances": [
                {
                    "name": i.name,
                    "steps": list(i.steps),
                    "mean_m": [round(float(v), 6) for v in i.mean_m],
                    "cov_m2": [[float(f"{v:.6g}") for v in row] for row in i.cov_m2.tolist()],
                }
                for i in self.instances
            ],
            "next_target": None
            if nxt is None
            else {
                "step": nxt.step,
                "text": nxt.text,
                "item": nxt.item,
                "xy_m": None if nxt.xy_m is None else [round(float(v), 6) for v in nxt.xy_m],
                "p": round(nxt.probability, 6),
            },
            "compute_ms": round(self.compute_ms, 4),
        }


def check_online(params: ModelParams, options: ExactOptions) -> None:
    """Refuse what online grounding cannot do (it needs the whole recording first).

    Raises:
        OptionError: one line naming the parameter.
    """
    seg = params.segmentation
    problems = [
        (seg.glances is None, "segmentation.glances", "online grounding needs glance segments"),
        (seg.durations is not None, "segmentation.durations", "the step-duration prior"),
        (seg.item_rise is not None, "segmentation.item_rise", "rising stages"),
        (
            seg.glances is not None and seg.glances.lag_s is not None,
            "segmentation.glances.lag_s",
            "lagged pairs",
        ),
        (params.instances.self_refine is not None, "instances.self_refine", "self-refinement"),
        (options.estimate != "map", "estimate", "posterior memberships"),
        (options.look_prior is not None, "look_prior", "a look prior"),
        (
            options.places is not None and len(options.places) > 0,
            "places",
            "known places",
        ),
    ]
    for bad, name, what in problems:
        if not bad:
            continue
        if name == "segmentation.glances":
            raise OptionError(
                "the model's segmentation.glances is null: online grounding needs glance "
                "segments (GLIDE's robust model has them)"
            )
        if "." in name:  # a model parameter
            raise OptionError(
                f"the model's {name} is set: {what} needs the whole recording and is not "
                "available online (ground the recording with glide ground)"
            )
        raise OptionError(
            f"{{param}} is given: {what} is not available online (ground the recording with "
            "glide ground)",
            parameter=name,
        )


@dataclass
class _Look:
    """One step's look: its fixations' bounds and summary.

    ``weight``: the precision of its mean as a measurement of the instance (1/m²,
    :class:`~grounding.posterior.plan_posterior.GroupEvidence`'s ``1 / v``).
    """

    bounds: tuple[int, int]
    mean_m: np.ndarray
    var_m2: float
    n_eff: float
    weight: float
    going_on: bool


@dataclass
class _Stream:
    """Counts of the rows fed, as a fixation file's reader keeps them."""

    n_rows: int = 0
    n_missing: int = 0
    n_off_table: int = 0
    n_usable: int = 0
    start_s: float | None = None
    last_t_s: float | None = None
    t_s: list[float] = field(default_factory=list)
    xy_m: list[tuple[float, float]] = field(default_factory=list)


class OnlineGrounder:
    """Ground a demonstration while it goes on: feed samples, read estimates.

    Args:
        plan_set: P_T.
        table: the table outline (samples off it are dropped, as offline).
        params: the model (default: GLIDE's robust model).
        options: the exact method's options (``top_k`` and ``symmetry`` are used at the
            end; with ``beam`` the plan filter keeps that many merged states per
            plan-graph node, :class:`~grounding.posterior.online_beam.OnlineBeamPlanFilter`,
            and the end is the offline beam pass; see :func:`check_online` for what is
            refused).
        lag_s: the smoother's lag: the step under way is read this long before the
            newest prepared sample (s, at least 0).
        source: a name for messages (the file or stream).

    Raises:
        OptionError: a model or option online grounding cannot run.
        GroundingError: the plan posterior needs too many states.
    """

    def __init__(
        self,
        plan_set: PlanSet,
        table: TableOutline,
        params: ModelParams = ROBUST,
        options: ExactOptions | None = None,
        lag_s: float = 0.0,
        source: str = "<stream>",
    ) -> None:
        self.options = options if options is not None else ExactOptions()
        check_online(params, self.options)
        if not (math.isfinite(lag_s) and 0 <= lag_s <= 60):
            raise OptionError(f"{{param}} must be 0 to 60 s, got {lag_s:g}", parameter="lag_s")
        self.plan_set = plan_set
        self.table = table
        self.params = params
        self.lag_s = lag_s
        self.source = source
        self.lengths = list(plan_set.plan_lengths())
        self.length = self.lengths[0]  # the length the estimates are for
        try:
            self.plans: OnlinePlanFilter = (
                OnlinePlanFilter(plan_set, self.length, DEFAULT_MAX_STATES)
                if self.options.beam is None
                else OnlineBeamPlanFilter(plan_set, self.length, self.options.beam)
            )
        except PosteriorTooLarge as err:
            raise GroundingError(err.template, source, parameter=err.parameter) from err
        self._prep = OnlinePreparation(params.resample_hz, params.despike)
        self._stream = _Stream()
        # the samples in the filters: the final ones, then those the despike rounds
        # have not decided yet (numbered as binned; each with the filters' state before it)
        self._t: list[float] = []
        self._xy: list[tuple[float, float]] = []
        self._ids: list[int] = []
        self._confirmed = 0
        self._snapshots: dict[int, dict[int, tuple[object, ...]]] = {}
        self._weight: float | None = None
        self._filters: dict[int, OnlineGlanceGraph] = {}
        self._fed = 0  # prepared samples in the filters
        self._looks: list[_Look] = []
        self._bonus_roles: dict[int, list[str] | None] = {}
        self.recomputed = False  # the end segmented offline (see finish)
        self.undone = 0  # times the filters went back past a sample the despike dropped
        self._groups_of: tuple[tuple[Step, ...], dict[tuple[str, int], list[int]]] = ((), {})
        self._node_step = np.zeros(0, dtype=np.int64)  # each filter node's step

    # -- feeding -----------------------------------------------------------------------

    def feed(self, t_s: float, x_m: float, y_m: float) -> Update | None:
        """Add one gaze sample; return the estimate if a prepared sample came of it.

        A sample with NaN is missing, one off the table is dropped (both counted, as
        a file's reader does).

        Raises:
            InputFileError: its time is not after the last usable sample's.
        """
        began = time.perf_counter()
        s = self._stream
        s.n_rows += 1
        if math.isfinite(t_s):
            s.start_s = t_s if s.start_s is None else min(s.start_s, t_s)
        if not (math.isfinite(t_s) and math.isfinite(x_m) and math.isfinite(y_m)):
            s.n_missing += 1
            return None
        if s.last_t_s is not None and t_s <= s.last_t_s:
            what = "duplicate timestamp" if t_s == s.last_t_s else "timestamps not increasing"
            raise InputFileError(
                f"{what} at sample {s.n_rows} (t={t_s:g} after {s.last_t_s:g}); each sample "
                "needs a later time",
                self.source,
            )
        s.last_t_s = t_s
        if not bool(self.table.contains(np.array([[x_m, y_m]]))[0]):
            s.n_off_table += 1
            return None
        s.n_usable += 1
        s.t_s.append(t_s)
        s.xy_m.append((x_m, y_m))
        self._prep.push(t_s, x_m, y_m)
        if not self._take(final=False):
            return None
        return self._estimate(t_s, began)

    def _take(self, final: bool) -> bool:
        """Take what the preparation decided; whether the filters moved.

        Each binned sample goes into the filters at once (a snapshot of them kept
        before it); when the despike rounds drop one, the filters go back to the
        snapshot before it and take the samples after it again, so that they hold the
        final samples only, as if those alone had come.
        """
        prep = self._prep
        for number, (t, x, y) in prep.binned:
            self._t.append(t)
            self._xy.append((x, y))
            self._ids.append(number)
        dropped: list[int] = []  # positions of spikes
        p = self._confirmed
        for number in prep.final_ids:
            while self._ids[p] != number:
                dropped.append(p)
                p += 1
            p += 1
        moved = False
        if dropped:
            first = dropped[0]
            if first < self._fed:  # undo the filters from the first spike on
                self.undone += 1
                state = self._snapshots[self._ids[first]]
                for length, f in self._filters.items():
                    f.restore(state[length])
                self._fed = first
                kept = [j for j, look in enumerate(self._looks) if look.bounds[1] < first]
                self._looks = self._looks[: len(kept)]
                self.plans.truncate(min(len(kept), self.plans.done))
                moved = True
            for q in reversed(dropped):
                self._snapshots.pop(self._ids[q], None)
                del self._t[q], self._xy[q], self._ids[q]
        for q in range(self._confirmed, p - len(dropped)):
            self._snapshots.pop(self._ids[q], None)
        self._confirmed = p - len(dropped)
        if self._weight is None:
            if len(self._t) < WEIGHT_SAMPLES and not final:
                return False
            rate = self.params.pair_weight_hz
            self._weight = 1.0 if rate is None else per_second_weight(np.array(self._t), rate)
            assert self._stream.start_s is not None
            self._filters = {n: self._filter(n, self._stream.start_s) for n in self.lengths}
            nodes = self._filters[self.length].nodes
            self._node_step = np.array([_step_of(v.segment, self.length) for v in nodes])
        while self._fed < len(self._t):
            if self._fed >= self._confirmed:  # provisional: it may be undone
                self._snapshots[self._ids[self._fed]] = {
                    length: f.snapshot() for length, f in self._filters.items()
                }
            self._push(self._fed)
            self._fed += 1
            moved = True
        return moved

    def _filter(self, length: int, t0_s: float) -> OnlineGlanceGraph:
        seg = self.params.segmentation
        glances = seg.glances
        assert glances is not None
        roles = roles_by_step(self.plan_set, length)
        before = None
        if glances.prob_before_place is not None and roles is not None:
            before = [glances.prob if r == "object" else glances.prob_before_place for r in roles]
        prior = self.params.role_prior
        self._bonus_roles[length] = roles if prior is not None else None
        free_ends = seg.free_ends
        return OnlineGlanceGraph(
            length,
            free_ends is not None,
            seg.min_item_s,
            free_ends.min_head_s if free_ends is not None else 0.0,
            t0_s,
            glances.max_per_transition,
            glances.prob,
            glances.mean_s,
            glances.min_s,
            before,
        )

    def _push(self, a: int) -> None:
        """Push prepared sample ``a`` into every length's filter."""
        pair = None
        if a > 0:
            xy = np.array([self._xy[a - 1], self._xy[a]])
            p = pair_loglik(xy, self.table.d_max_m, self.params.likelihood)
            w = self._weight
            if w is not None and w != 1.0:  # as per_second weighs the whole program's pairs
                p = PairLogLik(p.item * w, p.trans * w, p.enters_item * w, p.enters_trans * w)
            pair = (
                float(p.item[0]),
                float(p.trans[0]),
                float(p.enters_item[0]),
                float(p.enters_trans[0]),
            )
        prior = self.params.role_prior
        point = np.array([self._xy[a]])
        for length, f in self._filters.items():
            roles = self._bonus_roles.get(length)
            if prior is None or roles is None:
                f.push(self._t[a], pair)
                continue
            w = self._weight if self.params.pair_weight_hz is not None else 1.0
            assert w is not None
            by_role = {r: float(prior.log_density(r, point)[0]) for r in set(roles)}
            bonus = np.array([by_role[r] for r in roles])
            trans = float(prior.log_density("transition", point)[0])
            if w != 1.0:
                bonus, trans = bonus * w, trans * w
            f.push(self._t[a], pair, bonus, trans)

    # -- estimates ---------------------------------------------------------------------

    def _look(self, a: int, b: int, going_on: bool) -> _Look:
        """The summary of a look at fixations ``a..b`` (trimmed once it has ended)."""
        xy = np.array(self._xy[a : b + 1])
        trim = self.params.instances.trim
        if trim is not None and not going_on:
            w = dominant_dwells(xy, np.array([[0, b - a]]), choose=trim.choice)[0]
        else:
            w = np.ones(b - a + 1)
        n = float(w.sum())
        mean = w @ xy / max(n, 1e-12)
        second = w @ (xy**2) / max(n, 1e-12)
        var = max(float((second - mean**2).mean()), 0.0)
        v = self.params.instances.revisit_sigma_m**2 + var / max(n, 1.0)
        return _Look((a, b), mean, var, n, 1.0 / v, going_on)

    def _evidence(self) -> GroupEvidence:
        m = len(self._looks)
        summary = SegmentSummary(
            weights=np.zeros((m, 0)),
            mean_m=np.array([k.mean_m for k in self._looks]).reshape(m, 2),
            var_m2=np.array([k.var_m2 for k in self._looks]),
            n_eff=np.array([k.n_eff for k in self._looks]),
            second_m2=np.zeros((m, 2)),
        )
        return GroupEvidence(summary, self.params.instances.revisit_sigma_m, self.table.area_m2)

    def _group_position(self, group: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Where the instance the looks in ``group`` saw is: mean (m) and covariance (m²).

        The looks' means weighed by their precision, as the plan posterior's evidence
        weighs them (a uniform prior over the table).
        """
        looks = [self._looks[j] for j in group]
        total = sum(k.weight for k in looks)
        x = sum(k.weight * float(k.mean_m[0]) for k in looks) / total
        y = sum(k.weight * float(k.mean_m[1]) for k in looks) / total
        return np.array([x, y]), np.array([[1.0 / total, 0.0], [0.0, 1.0 / total]])

    def _estimate(self, now_s: float, began: float) -> Update:
        f = self._filters[self.length]
        # the step under way: the most probable one, and the best path inside it
        post = f.node_posterior()
        per_step = np.bincount(self._node_step + 1, weights=post, minlength=self.length + 1)
        now_step = int(np.argmax(per_step)) - 1
        path = f.open_path(self._node_step == now_step)
        nodes = f.nodes
        # the looks on the path: closed ones and the one going on
        looks: list[tuple[int, int]] = []
        last_segment = nodes[path[-1][0]].segment
        for node_i, a, b in path:
            k = nodes[node_i].segment
            if k >= 0 and k % 2 == 0:
                if len(looks) == k // 2 + 1:
                    looks[-1] = (looks[-1][0], b)
                else:
                    looks.append((a, b))
        changed = next(
            (
                j
                for j, (old, new) in enumerate(zip(self._looks, looks, strict=False))
                if old.bounds != new or old.going_on != (last_segment == 2 * j)
            ),
            min(len(self._looks), len(looks)),
        )
        del self._looks[changed:]
        self.plans.truncate(min(changed, self.plans.done))
        for j, (a, b) in enumerate(looks[changed:], start=changed):
            self._looks.append(self._look(a, b, going_on=last_segment == 2 * j))
        if self.plans.done < len(self._looks):
            evidence = self._evidence()
            while self.plans.done < len(self._looks):
                self.plans.advance(evidence)
        # the step under way, lag_s before the newest prepared sample
        newest = len(f) - 1
        at_s = f.t_s[newest] - self.lag_s
        at = newest
        while at > 0 and f.t_s[at] > at_s:
            at -= 1
        seg_at = -1
        for node_i, a, b in path:
            if a <= at <= b:
                seg_at = nodes[node_i].segment
                break
        step = _step_of(seg_at, self.length)
        prefix = self.plans.map_prefix()
        text: str | None = None
        p = 0.0
        if 0 <= step < len(prefix):
            text = str(prefix[step])
            belief = self.plans.step_belief(step, top=len(self.plans.transitions[step].edge))
            p_text = dict(zip(belief.texts, belief.probs, strict=True)).get(text, 0.0)
            p = float(per_step[step + 1]) * p_text
        instances = self._instances(prefix)
        target = None
        nxt = self.plans.next_targets(1)
        if nxt:
            t = nxt[0]
            xy = self._group_position(t.group)[0] if t.group else None
            target = TargetEstimate(t.index, t.text, t.item, xy, t.probability)
        return Update(
            t_s=now_s,
            at_s=at_s,
            step=step,
            step_text=text,
            step_p=p,
            prefix=tuple(str(s) for s in prefix),
            instances=instances,
            next_target=target,
            compute_ms=(time.perf_counter() - began) * 1e3,
        )

    def _instances(self, prefix: list[Step]) -> tuple[InstanceEstimate, ...]:
        """The instances of the MAP plan so far, from the looks of their steps."""
        plan = tuple(prefix)
        if self._groups_of[0] != plan:
            groups: dict[tuple[str, int], list[int]] = {}
            for j, k in enumerate(instance_keys(prefix)):
                groups.setdefault(k, []).append(j)
            self._groups_of = (plan, groups)
        out = []
        for key, steps in self._groups_of[1].items():
            mean, cov = self._group_position(tuple(steps))
            out.append(InstanceEstimate(key_name(key), tuple(steps), mean, cov))
        return tuple(out)

    # -- the end -----------------------------------------------------------------------

    def finish(self) -> Grounding:
        """End the stream: the grounding of the offline exact pass.

        The filters' MAP segmentations (traced back from the end) and evidence go
        through the offline plan posterior. Should the per-second pair weight of the
        whole program differ from the one the filters used (fixed from the first
        :data:`WEIGHT_SAMPLES` prepared samples: the tracker's rate changed), the
        segmentations are made offline instead (:attr:`recomputed`).

        Raises:
            GroundingError: too few fixations, or no split fits any plan length.
        """
        from grounding.segmentation.feasibility import check_length

        s = self._stream
        check_length(self.as_read(), min(self.lengths))
        self._prep.flush()
        self._take(final=True)
        assert self._confirmed == self._fed == len(self._t)
        program = FixationProgram(
            np.array(self._t),
            np.array(self._xy).reshape(-1, 2),
            self.table,
            self.source,
            s.n_rows,
            s.n_missing,
            s.n_off_table,
            s.start_s,
        )
        rate = self.params.pair_weight_hz
        if rate is not None and per_second_weight(program.t_s, rate) != self._weight:
            self.recomputed = True
        params, options = self.params, self.options
        if self.recomputed:
            pairs = pair_loglik(program.table_xy_m, program.table.d_max_m, params.likelihood)
            if rate is not None:
                pairs = per_second(pairs, program.t_s, rate)

        def segment_of(length: int) -> Segmentation:
            if self.recomputed:
                return segment_length(program, self.plan_set, length, params, pairs)
            f = self._filters[length]
            f.check_feasible()
            bounds = f.bounds_of(f.map_path())
            return Segmentation(f.num_segments, f.log_z() - f.log_count(), bounds, _no_backward)

        return ground_segmented(program, self.plan_set, params, options, segment_of)

    def as_read(self) -> FixationProgram:
        """The samples fed so far as a fixation file's reader gives them.

        The usable ones (finite, on the table), with the counts of the rows, the
        missing and the off-table ones.

        Raises:
            InputFileError: no usable sample yet.
        """
        s = self._stream
        if s.n_usable == 0:
            raise InputFileError(
                f"no usable sample in {s.n_rows} rows (none was finite and on the table)",
                self.source,
            )
        return FixationProgram(
            np.array(s.t_s), np.array(s.xy_m).reshape(-1, 2), self.table, self.source,
            s.n_rows, s.n_missing, s.n_off_table, s.start_s,
        )  # fmt: skip


def _step_of(segment: int, length: int) -> int:
    """The step under way in a chain segment (-1: the look-around before the first)."""
    return -1 if segment == -1 else length - 1 if segment == -2 else segment // 2


def _no_backward() -> tuple[np.ndarray, np.ndarray]:
    raise InfeasibleSegmentation("the online segmentation keeps its MAP path only")
