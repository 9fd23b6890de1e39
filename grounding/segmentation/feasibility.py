"""Whether a fixation program is long enough to be segmented against a plan.

Kept apart from the inference methods (:mod:`grounding.methods`, which import the model's
parameters and the segmentation) so that ``glide ground`` can make this check before it refuses a
too-large plan posterior, without loading the grounding stack.
"""

from __future__ import annotations

from grounding.errors import InfeasibleSegmentation
from perception.fixations.program import FixationProgram

__all__ = ["check_length"]


def check_length(program: FixationProgram, length: int) -> None:
    """Refuse a program with fewer fixations than a plan of ``length`` steps has segments."""
    needed = 2 * length - 1
    if len(program) < needed:
        raise InfeasibleSegmentation(
            f"only {len(program)} usable fixations for {needed} segments "
            f"({length} plan steps); each segment needs at least one",
            program.source,
        )
