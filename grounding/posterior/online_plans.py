"""The plan posterior filtered forward one step at a time, as item looks come in.

Offline, the plan posterior (:mod:`grounding.posterior.plan_posterior`) runs over the
merged states of the plan graph (:mod:`grounding.posterior.state_lattice`) once every
step's look is known. Here the same exact transitions are taken one layer at a time:
when the look of step ``j`` is known (or provisionally, while it goes on), layer ``j``
is advanced with its evidence, and only the layers whose looks changed are done
again. Partial plans are weighed by their evidence and by the uniform prior over
complete plans (each partial plan by the number of plans that complete it), which
gives, after ``m`` looks:

- the probability of each ``(action object location)`` for each step looked at so far,
- the MAP partial plan (the best-scoring partial plan times its completions),
- the next step's distribution (the prior over the edges leaving the states), with
  where its item was seen already, if an earlier step looked at the same instance.

Each layer costs what the offline pass spends on it (one evidence call per distinct
look, a log-sum-exp and a best-path maximum per merged state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grounding.model.plan_protocol import PlanSet, Step
from grounding.posterior.plan_posterior import InstanceEvidence, _too_large
from grounding.posterior.state_lattice import StateLattice, Transition, lattice_of

_NEG = -math.inf


@dataclass(frozen=True)
class StepBelief:
    """The probability of each step text at one plan position (best first).

    Attributes:
        index: the step's position in the plan.
        texts: the step texts ``(action object location)``.
        items: the symbol each looks at.
        probs: their probabilities.
        edges: one plan-graph step per text.
    """

    index: int
    texts: list[str]
    items: list[str]
    probs: list[float]
    edges: list[Step]


@dataclass(frozen=True)
class NextTarget:
    """The predicted next step and where its item is, if it was looked at before.

    Attributes:
        index: the step's position in the plan.
        text: its ``(action object location)``.
        item: the symbol it looks at.
        probability: its probability.
        group: the earlier steps that looked at the same instance (``()``: none yet).
    """

    index: int
    text: str
    item: str
    probability: float
    group: tuple[int, ...]


class OnlinePlanFilter:
    """Forward filter over the merged states of ``length``-step plans.

    Args:
        plan_set: the plan graph.
        length: L.
        max_states: refuse past this many merged states (as the exact pass does).

    Raises:
        PosteriorTooLarge: the lattice needs more than ``max_states`` merged states.
    """

    def __init__(self, plan_set: PlanSet, length: int, max_states: int) -> None:
        self.length = length
        lattice: StateLattice = lattice_of(plan_set, length)
        counted = lattice.count_states(max_states)
        if not counted.complete:
            raise _too_large(plan_set.count(), max_states, counted)
        found = lattice.exact_transitions()
        assert found is not None  # a complete count keeps them
        self.transitions: list[Transition] = found[0]
        self.lattice = lattice
        self.log_completions = log_completions_of(lattice)
        # the plan-graph node of each state, per layer
        self.state_node: list[np.ndarray] = [np.zeros(1, dtype=np.int64)]
        for j, tr in enumerate(self.transitions):
            self.state_node.append(_child_nodes(lattice, j, tr))
        # per layer: each pair's step text (an id into the layer's texts), and the texts
        self.texts: list[list[str]] = []
        self.text_steps: list[list[Step]] = []
        self.edge_text: list[np.ndarray] = []
        for j in range(length):
            self._add_texts(j)
        self.pair_text: list[np.ndarray] = [
            self.edge_text[j][tr.edge] for j, tr in enumerate(self.transitions)
        ]
        # per layer done: log-sum and best score per state, the best pair into each
        self.log_sum: list[np.ndarray] = [np.zeros(1)]
        self.best: list[np.ndarray] = [np.zeros(1)]
        self.back: list[np.ndarray] = []
        self.pair_mass: list[np.ndarray] = []  # per layer: log mass of each pair

    def _add_texts(self, j: int) -> None:
        """The distinct step texts of layer ``j``'s edges, and each edge's."""
        ids: dict[str, int] = {}
        steps: list[Step] = []
        edge_text = []
        for step in self.lattice.layers[j].steps:
            text = str(step)
            if text not in ids:
                ids[text] = len(ids)
                steps.append(step)
            edge_text.append(ids[text])
        self.texts.append(list(ids))
        self.text_steps.append(steps)
        self.edge_text.append(np.array(edge_text, dtype=np.int64))

    @property
    def done(self) -> int:
        """How many layers (steps' looks) are in."""
        return len(self.back)

    def truncate(self, layers: int) -> None:
        """Forget the layers from ``layers`` on (their looks changed)."""
        del self.log_sum[layers + 1 :], self.best[layers + 1 :]
        del self.back[layers:], self.pair_mass[layers:]

    def advance(self, evidence: InstanceEvidence) -> None:
        """Take the next step's look: ``evidence`` scores the looks of steps up to it."""
        j = self.done
        tr = self.transitions[j]
        self._take(j, tr, _look_deltas(tr, evidence))

    def _take(
        self, j: int, tr: Transition, delta: np.ndarray, log_sum: np.ndarray | None = None
    ) -> None:
        """Move layer ``j``'s states along ``tr``, each pair's evidence ``delta`` (P,).

        ``log_sum``: the next layer's log-sums if the caller has them already.
        """
        n = tr.num_children
        v = self.log_sum[j][tr.src] + delta
        if log_sum is None:
            log_sum = _log_sum_into(tr.child, v, n)
        b = self.best[j][tr.src] + delta
        # the best pair into each state (the first listed among equals)
        best = np.full(n, _NEG)
        np.maximum.at(best, tr.child, b)
        back = np.full(n, len(b), dtype=np.int64)
        tops = np.flatnonzero(b == best[tr.child])
        np.minimum.at(back, tr.child[tops], tops)
        back[back == len(b)] = 0  # a state no pair reaches with a finite score
        self.log_sum.append(log_sum)
        self.best.append(best)
        self.back.append(back)
        self.pair_mass.append(v + self.log_completions[self.lattice.layers[j].child[tr.edge]])

    def step_belief(self, j: int, top: int = 3) -> StepBelief:
        """The probability of each step text at position ``j`` (a layer done)."""
        return self._grouped(j, self.pair_mass[j], top)

    def map_prefix(self) -> list[Step]:
        """The MAP partial plan over the layers done (times its completions)."""
        m = self.done
        if m == 0:
            return []
        score = self.best[m] + self.log_completions[self.state_node[m]]
        state = int(np.argmax(score))
        steps: list[Step] = []
        for j in range(m - 1, -1, -1):
            pair = int(self.back[j][state])
            tr = self.transitions[j]
            steps.append(self.lattice.layers[j].steps[int(tr.edge[pair])])
            state = int(tr.src[pair])
        steps.reverse()
        return steps

    def next_targets(self, top: int = 3) -> list[NextTarget]:
        """The next step's most probable texts, with the earlier looks at their item."""
        j = self.done
        if j >= self.length:
            return []
        tr = self.transitions[j]
        mass = self.log_sum[j][tr.src] + self.log_completions[self.lattice.layers[j].child[tr.edge]]
        belief = self._grouped(j, mass, top)
        ids = {t: i for i, t in enumerate(self.texts[j])}
        out = []
        for text, item, p in zip(belief.texts, belief.items, belief.probs, strict=True):
            # the earlier looks at the item's instance on the most probable pair
            pairs = np.flatnonzero(self.pair_text[j] == ids[text])
            best = int(pairs[np.argmax(mass[pairs])])
            _, before, _ = tr.looks[int(tr.look[best])]
            out.append(NextTarget(j, text, item, p, before))
        return out

    def _grouped(self, j: int, mass: np.ndarray, top: int) -> StepBelief:
        """Pair masses (log) of layer ``j`` summed by step text, normalised, the best."""
        texts, steps = self.texts[j], self.text_steps[j]
        if len(mass) == 0:
            return StepBelief(j, [], [], [], [])
        shift = float(mass.max())
        w = np.exp(mass - shift) if shift > _NEG else np.ones(len(mass))
        by_text = np.bincount(self.pair_text[j], weights=w, minlength=len(texts))
        probs = by_text / by_text.sum()
        ranked = np.argsort(-probs, kind="stable")[:top].tolist()
        return StepBelief(
            j,
            [texts[i] for i in ranked],
            [steps[i].item for i in ranked],
            [float(probs[i]) for i in ranked],
            [steps[i] for i in ranked],
        )


def log_completions_of(lattice: StateLattice) -> np.ndarray:
    """Log of the number of plans completing each plan-graph node (by dense id), (N,)."""
    n_nodes = 1 + max(
        [0]
        + [int(layer.child.max()) for layer in lattice.layers if len(layer.child)]
        + [int(layer.nodes.max()) for layer in lattice.layers if len(layer.nodes)]
    )
    log_completions = np.full(n_nodes, _NEG)
    if lattice.layers:
        last = lattice.layers[-1]
        log_completions[last.child] = 0.0
    for layer in reversed(lattice.layers):
        src = np.repeat(layer.nodes, layer.count)
        np.logaddexp.at(log_completions, src, log_completions[layer.child])
    return log_completions


def _child_nodes(lattice: StateLattice, j: int, tr: Transition) -> np.ndarray:
    """The plan-graph node of each state ``tr`` leads to, (num_children,)."""
    node = np.zeros(tr.num_children, dtype=np.int64)
    node[tr.child] = lattice.layers[j].child[tr.edge]
    return node


def _look_deltas(tr: Transition, evidence: InstanceEvidence) -> np.ndarray:
    """Each pair's change of log evidence by the look it adds, (P,)."""
    deltas = np.array([evidence(s, after) - evidence(s, before) for s, before, after in tr.looks])
    return deltas[tr.look] if len(deltas) else np.zeros(0)


def _log_sum_into(child: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Log-sum-exp of ``v`` (P,) into ``n`` states by ``child`` (P,); -inf where none."""
    top = np.full(n, _NEG)
    np.maximum.at(top, child, v)
    shift = np.where(top > _NEG, top, 0.0)
    total = np.bincount(child, weights=np.exp(v - shift[child]), minlength=n)
    with np.errstate(divide="ignore"):
        return np.where(top > _NEG, shift + np.log(total), _NEG)
