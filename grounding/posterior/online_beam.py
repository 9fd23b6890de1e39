"""The plan posterior filtered forward with a beam, for plan sets too large to merge exactly.

:class:`~grounding.posterior.online_plans.OnlinePlanFilter` lays out every merged
state of the plan graph before the first look; for tasks whose plans share instances
in too many ways (``sort-12``: 479 million plans) that lattice does not fit. Here the
layers are laid out as the looks come: when step ``j``'s look is known, the states of
layer ``j`` (those the beam kept) are expanded along the plan graph's edges, weighed
with the look's evidence, and each plan-graph node of layer ``j + 1`` keeps its
``beam`` most probable merged states, as the offline beam pass does
(:func:`~grounding.posterior.plan_posterior.plan_posterior` with ``beam``). Memory is
bounded by ``beam`` times the plan graph's nodes per layer.

A layer's expansion depends only on the states kept before it, so it is kept (by a
hash of which states the beam kept, layer by layer) while only later looks change:
the look going on is revised at every sample, its layer's expansion is reused and
only its numbers are done again. The estimates are those of
the exact filter over the kept states: approximate where the beam dropped states
(:attr:`OnlineBeamPlanFilter.pruned`).
"""

from __future__ import annotations

import numpy as np

from grounding.model.plan_protocol import PlanSet, Step
from grounding.posterior.online_plans import (
    NextTarget,
    OnlinePlanFilter,
    _child_nodes,
    _log_sum_into,
    _look_deltas,
    log_completions_of,
)
from grounding.posterior.plan_posterior import InstanceEvidence, _places
from grounding.posterior.state_lattice import States, Transition, lattice_of

#: The expansions kept per layer (from different kept states: the look going on may
#: move a state in or out of the beam and back).
EXPANSIONS_KEPT = 3


class OnlineBeamPlanFilter(OnlinePlanFilter):
    """Forward filter over ``length``-step plans keeping ``beam`` states per node.

    Args:
        plan_set: the plan graph.
        length: L.
        beam: the merged states each plan-graph node keeps (at least 1), the most
            probable under the looks so far.

    Raises:
        ValueError: ``beam`` below 1.
    """

    def __init__(self, plan_set: PlanSet, length: int, beam: int) -> None:
        if beam < 1:
            raise ValueError("beam must be at least 1")
        self.length = length
        self.beam = beam
        self.lattice = lattice_of(plan_set, length)
        self.log_completions = log_completions_of(self.lattice)
        self.texts: list[list[str]] = []
        self.text_steps: list[list[Step]] = []
        self.edge_text: list[np.ndarray] = []
        for j in range(length):
            self._add_texts(j)
        # per layer done: the pairs kept (and, for the layer after, its expansion)
        self.transitions: list[Transition] = []
        self.pair_text: list[np.ndarray] = []
        self.state_node: list[np.ndarray] = [np.zeros(1, dtype=np.int64)]
        self.log_sum: list[np.ndarray] = [np.zeros(1)]
        self.best: list[np.ndarray] = [np.zeros(1)]
        self.back: list[np.ndarray] = []
        self.pair_mass: list[np.ndarray] = []
        self._states: list[States] = [self.lattice.start()]
        # which states the beam kept, layer by layer (a hash: equal keeps, equal states)
        self._kept_key: list[int] = [0]
        self._groups: list[tuple[int, ...]] = [()]
        # the expansions of layer j from its kept states, by (j, kept key)
        self._expanded: dict[tuple[int, int], tuple[Transition, States]] = {}
        self.pruned = False  #: whether the beam dropped states in a layer done

    def truncate(self, layers: int) -> None:
        """Forget the layers from ``layers`` on (their looks changed)."""
        super().truncate(layers)
        del self.transitions[layers:], self.pair_text[layers:]
        del self.state_node[layers + 1 :], self._states[layers + 1 :]
        del self._kept_key[layers + 1 :]

    def advance(self, evidence: InstanceEvidence) -> None:
        """Take the next step's look: ``evidence`` scores the looks of steps up to it."""
        j = self.done
        raw, states = self._expansion(j)
        delta = _look_deltas(raw, evidence)
        n = raw.num_children
        log_sum = _log_sum_into(raw.child, self.log_sum[j][raw.src] + delta, n)
        keep = _beam_keep(states.node, log_sum, self.beam)
        if keep is None:
            tr, kept = raw, states
            kept_sum = log_sum
        else:
            self.pruned = True
            new_id = np.full(n, -1, dtype=np.int64)
            new_id[keep] = np.arange(len(keep))
            pairs = np.flatnonzero(new_id[raw.child] >= 0)
            tr = Transition(
                src=raw.src[pairs],
                edge=raw.edge[pairs],
                child=new_id[raw.child[pairs]].astype(np.int32),
                look=raw.look[pairs],
                looks=raw.looks,
                num_children=len(keep),
            )
            kept, delta, kept_sum = states.subset(keep), delta[pairs], log_sum[keep]
        del self.transitions[j:], self.pair_text[j:]
        self.transitions.append(tr)
        self.pair_text.append(self.edge_text[j][tr.edge])
        self.state_node.append(_child_nodes(self.lattice, j, tr))
        self._states.append(kept)
        self._kept_key.append(hash((self._kept_key[j], None if keep is None else keep.tobytes())))
        self._take(j, tr, delta, kept_sum)

    def next_targets(self, top: int = 3) -> list[NextTarget]:
        """The next step's most probable texts, with the earlier looks at their item."""
        j = self.done
        if j >= self.length:
            return []
        raw, _ = self._expansion(j)
        del self.transitions[j:], self.pair_text[j:]
        self.transitions.append(raw)  # the layer ahead: every pair of the kept states
        self.pair_text.append(self.edge_text[j][raw.edge])
        return super().next_targets(top)

    def _expansion(self, j: int) -> tuple[Transition, States]:
        """Layer ``j``'s pairs from the states kept at ``j`` (kept while those are)."""
        key = (j, self._kept_key[j])
        found = self._expanded.get(key)
        if found is None:
            found = self.lattice.expand(j, self._states[j], self._groups)
            # at most EXPANSIONS_KEPT per layer: the oldest goes
            same_layer = [k for k in self._expanded if k[0] == j]
            for old in same_layer[: max(len(same_layer) - EXPANSIONS_KEPT + 1, 0)]:
                del self._expanded[old]
            self._expanded[key] = found
        return found


def _beam_keep(node: np.ndarray, log_sum: np.ndarray, beam: int) -> np.ndarray | None:
    """The states to keep, ascending: per node the ``beam`` of highest ``log_sum``.

    ``node`` (S,): each state's plan-graph node, grouped by node; ``log_sum`` (S,): its
    log probability.
    Among equals the earlier state is kept. ``None``: every state is kept.
    """
    if len(node) == 0:
        return None
    starts = np.flatnonzero(np.diff(node, prepend=node[0] - 1))  # states come grouped by node
    if np.diff(starts, append=len(node)).max() <= beam:
        return None
    order = np.lexsort((np.arange(len(node)), -log_sum, node))
    place = _places(node[order])
    return np.sort(order[place < beam])
