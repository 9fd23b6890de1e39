"""Errors of grounding: a fixation program that cannot be grounded against a plan set."""

from __future__ import annotations

from perception.errors import GlideError


class GroundingError(GlideError):
    """The fixation program cannot be grounded against the plan set."""


class InfeasibleSegmentation(GroundingError):
    """No split of the fixations into a plan's segments meets the model's constraints.

    Too few fixations for the segments, or no split whose item looks last at least
    ``min_item_s`` (and start after ``min_head_s``). A plan of another length may fit.
    """
