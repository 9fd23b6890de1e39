"""Names from appearance: declared attributes as evidence in the plan posterior.

A task may declare what its symbols look like (``(cube-colour blue-1 blue)``, or an
attributes file). When the colour seen at each step's segment is known (instance
learning on images of the scene), plans that gaze alone cannot tell apart (which
cube was ``blue-1``, which bin ``red-bin``) are told apart by it.

The term is per (step, symbol): a step ``j`` of a plan that looks at symbol ``s``
adds ``log P(seen_j | s)`` to the plan's score, with

    P(seen_j | s declared colour d) = (1 - eps) * p_j(d) + eps / K
    P(seen_j | s undeclared)        = 1 / K

where ``p_j`` is the distribution over the K colour classes seen at step ``j``'s
segment and ``eps`` the chance that the learnt colour is wrong. Steps where nothing
was seen (an empty place, out of view) add nothing. It enters the plan posterior
through :class:`AppearanceEvidence`, an
:class:`~grounding.posterior.plan_posterior.InstanceEvidence` that adds the term to another.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from grounding.posterior.plan_posterior import InstanceEvidence

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class AppearanceEvidence:
    """Instance evidence plus the declared-colour term (see the module docstring).

    Attributes:
        base: the evidence of where the looks fall (:class:`GroupEvidence`).
        declared: symbol -> its declared colour class.
        seen: per step, the colour distribution seen at its segment (class ->
            probability), or ``None`` where nothing was seen.
        n_classes: K, the number of colour classes.
        eps: probability that a learnt colour is wrong.
    """

    base: InstanceEvidence
    declared: Mapping[str, str]
    seen: Sequence[Mapping[str, float] | None]
    n_classes: int
    eps: float = 0.05

    def step_log_likelihood(self, step: int, symbol: str) -> float:
        """``log P(seen_step | symbol)``: 0 where nothing was seen."""
        p = self.seen[step] if step < len(self.seen) else None
        if p is None:
            return 0.0
        colour = self.declared.get(symbol)
        if colour is None:
            return -math.log(self.n_classes)
        return math.log((1 - self.eps) * p.get(colour, 0.0) + self.eps / self.n_classes)

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        """The base evidence of ``group`` plus each of its steps' appearance term."""
        return self.base(symbol, group) + sum(self.step_log_likelihood(j, symbol) for j in group)


def declared_colours(
    facts: Sequence[tuple[str, Sequence[str]]], colour_names: Sequence[str]
) -> dict[str, str]:
    """Symbol -> colour from facts such as ``(colour c1 red)`` or ``(cube-colour b1 blue)``.

    A fact counts when its predicate's name contains ``colour`` or ``color``, it has
    two arguments, and the second is a colour class.

    Args:
        facts: ``(predicate, arguments)`` of the problem's initial state.
        colour_names: the colour classes.
    """
    names = {c.lower() for c in colour_names}
    out = {}
    for pred, args in facts:
        p = pred.lower()
        if ("colour" in p or "color" in p) and len(args) == 2 and args[1].lower() in names:
            out[args[0]] = args[1].lower()
    return out
