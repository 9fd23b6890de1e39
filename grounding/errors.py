"""The errors of grounding: a fixation program that cannot be grounded against a plan set.

Below :class:`~perception.errors.GlideError` (the root every layer raises, one line
for the user), grounding adds::

    GlideError
    └── GroundingError             the program cannot be grounded against the plan set
        ├── InfeasibleSegmentation no split of the fixations into a plan's segments
        │                          meets the model's constraints (too few fixations,
        │                          minimum look durations)
        └── PosteriorTooLarge      the exact plan posterior needs more merged states
                                   than its bound (grounding.posterior.plan_posterior,
                                   beside the pass that raises it; give ``beam``)

The first two live here, so every subpackage can raise them. A bad input file or an
option out of range is perception's :class:`~perception.errors.InputFileError` or
:class:`~perception.errors.OptionError`; a message about a parameter names it as
``{param}`` with ``parameter=`` (its Python name), never a command-line option.
"""

from __future__ import annotations

from perception.errors import GlideError


class GroundingError(GlideError):
    """The fixation program cannot be grounded against the plan set."""


class InfeasibleSegmentation(GroundingError):
    """No split of the fixations into a plan's segments meets the model's constraints.

    Too few fixations for the segments, or no split whose item looks last at least
    ``min_item_s`` (and start after ``min_head_s``). A plan of another length may fit.
    """
