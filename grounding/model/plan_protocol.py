"""What grounding needs of a plan set: steps and a graph over them.

The planner's plan set (``glide_plan.planning.plan_set``) satisfies :class:`PlanSet`; grounding only
relies on this protocol, so the arrows between packages run one way.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol

if TYPE_CHECKING:  # only the sampler's type: listing plans never imports numpy
    import numpy as np

LooksAt = Literal["object", "location"]


@dataclass(frozen=True)
class Step:
    """One plan step ``(action object location)``.

    Attributes:
        action: the step's label (the PDDL action name, or the label its roles give).
        object: the symbol of the object the action handles.
        location: the symbol of the location the action uses (``""``: the action
            has none; the step then shows as ``(action object)``).
        looks_at: which of the two the person looks at while doing it.
        moves: whether the action changes where ``object`` is.
        pddl: the grounded PDDL action, e.g. ``(stack red-1 blue-1 building-area)``.
        source: where ``object`` is before a moving step, when the action says so (the
            symbol its deleted fact names where its added fact names ``location``: a
            ``(move cup-1 tray seat-1)`` that deletes ``(at cup-1 tray)`` has source
            ``tray``); ``""``: the action does not say.

    """

    action: str
    object: str
    location: str
    looks_at: LooksAt
    moves: bool
    pddl: str
    source: str = ""

    @property
    def item(self) -> str:
        """The symbol of the item of interest (the one the person looks at)."""
        return self.object if self.looks_at == "object" else self.location

    def __str__(self) -> str:
        symbols = " ".join(s for s in (self.object, self.location) if s)
        return f"({self.action} {symbols})" if symbols else f"({self.action})"


class PlanSet(Protocol):
    """A plan set P_T held as a directed acyclic graph.

    Nodes are integers; ``root`` is the start. A plan is a path from ``root`` to a
    node where ``is_final`` holds. Every edge carries the :class:`Step` it takes.
    """

    @property
    def root(self) -> int:
        """The start node."""
        ...

    def successors(self, node: int) -> Sequence[tuple[Step, int]]:
        """The edges leaving ``node`` as ``(step, child)``, in a fixed order."""
        ...

    def is_final(self, node: int) -> bool:
        """Whether a plan may end at ``node``."""
        ...

    def depth(self, node: int) -> int:
        """The number of steps from ``root`` to ``node`` (the same on every path)."""
        ...

    def count(self) -> int:
        """The exact number of plans."""
        ...

    def plan_lengths(self) -> Sequence[int]:
        """The distinct plan lengths (number of steps), ascending."""
        ...

    def sample(self, rng: np.random.Generator) -> list[Step]:
        """One plan drawn uniformly from the plan set."""
        ...


def edge_steps(plan_set: PlanSet) -> Iterator[Step]:
    """The step of every edge of ``plan_set``, each edge once (breadth-first from the root)."""
    seen = {plan_set.root}
    frontier = [plan_set.root]
    while frontier:
        nxt = []
        for node in frontier:
            for step, child in plan_set.successors(node):
                yield step
                if child not in seen:
                    seen.add(child)
                    nxt.append(child)
        frontier = nxt


def start_looked_symbols(plan_set: PlanSet) -> set[str]:
    """The symbols that no plan looks at after moving them.

    Every step that looks at such a symbol looks at its start-of-task instance
    ``(symbol, 0)``, in every plan: a prior on where the symbol starts applies to any
    group of steps looking at it. One walk over the graph, layer by layer (a node's
    depth is the same on every path), carrying per node the symbols some path to it
    has moved.
    """
    bit: dict[str, int] = {}
    moved_by = {plan_set.root: 0}  # per node: bits of the symbols some path to it moved
    looked_after = 0  # bits of the symbols some plan looks at after moving them
    frontier = [plan_set.root]
    while frontier:
        nxt: list[int] = []
        for node in frontier:
            before = moved_by[node]
            for step, child in plan_set.successors(node):
                b = bit.setdefault(step.item, 1 << len(bit))
                if before & b:
                    looked_after |= b
                after = before
                if step.moves:
                    after |= bit.setdefault(step.object, 1 << len(bit))
                if child not in moved_by:
                    moved_by[child] = after
                    nxt.append(child)
                else:
                    moved_by[child] |= after
        frontier = nxt
    return {s for s, b in bit.items() if not looked_after & b}


@dataclass(frozen=True)
class EdgeTable:
    """A plan set's edges all at once, as arrays (an optional fast path).

    A plan set may offer ``edge_table() -> EdgeTable`` beside :class:`PlanSet`'s
    methods; the plan posterior then reads its graph without a call per node. Nodes
    are ``0..N-1`` with the root 0.

    Attributes:
        depth: shape ``(N,)``: each node's depth.
        final: shape ``(N,)``: whether a plan may end at the node.
        src: shape ``(E,)``: each edge's source node; a node's edges are contiguous
            and in the order of :meth:`PlanSet.successors`.
        child: shape ``(E,)``: the node it leads to.
        position: shape ``(E,)``: its index among its source's successors.
        step: shape ``(E,)``: index of its step in ``steps``.
        steps: the steps the edges take.
    """

    depth: np.ndarray
    final: np.ndarray
    src: np.ndarray
    child: np.ndarray
    position: np.ndarray
    step: np.ndarray
    steps: Sequence[Step]


class LinearPlan:
    """A plan set holding one plan: a chain of nodes ``0..L`` (satisfies :class:`PlanSet`).

    Grounding against it asks where each symbol is if the person followed exactly
    this plan (for instance the order they were instructed to follow).
    """

    def __init__(self, steps: Sequence[Step]) -> None:
        if not steps:
            raise ValueError("a plan needs at least one step")
        self.steps = tuple(steps)

    @property
    def root(self) -> int:
        """The start node."""
        return 0

    def successors(self, node: int) -> Sequence[tuple[Step, int]]:
        """The one edge leaving ``node`` (none at the end)."""
        return [] if node >= len(self.steps) else [(self.steps[node], node + 1)]

    def is_final(self, node: int) -> bool:
        """Whether ``node`` ends the plan."""
        return node == len(self.steps)

    def depth(self, node: int) -> int:
        """Steps from the root."""
        return node

    def count(self) -> int:
        """One plan."""
        return 1

    def plan_lengths(self) -> Sequence[int]:
        """Its length."""
        return [len(self.steps)]

    def sample(self, rng: np.random.Generator) -> list[Step]:
        """The plan (``rng`` is not used)."""
        return list(self.steps)
