"""Errors of glide_plan: a task, its plan set, learning and execution.

Every error a user can cause is a :class:`~perception.errors.GlideError` (the CLI prints
it as one line and exits 1); this layer's, with the modules that raise them::

    GlideError                     (perception.errors; InputFileError, OptionError, ...)
    ├── TaskError                  the task itself
    │   ├── PDDLError              a PDDL file that cannot be read or is not well defined
    │   ├── StripsError            PDDL outside the subset the grounder takes
    │   ├── RolesError             roles.toml missing, malformed, or not matching the domain
    │   ├── UnsolvableError        the goal is unreachable, or a bound of the search was hit
    │   └── PlanSetTooLarge        too many plans to list for a walk of P_T
    ├── ValidatorUnavailable       the VAL binary asked for is not installed
    ├── LearnError                 instance-learning inputs that do not fit together
    ├── ExecutorError              a grounded plan that cannot become robot targets
    └── ExportError                a grounded plan that cannot be exported (a ROS 2 bag)

The grounding layer's (``GroundingError`` and its subclasses) are in
:mod:`grounding.errors`; the file and option errors every layer raises in
:mod:`perception.errors`.
"""

from __future__ import annotations

from perception.errors import GlideError

__all__ = [
    "ExecutorError",
    "ExportError",
    "LearnError",
    "PDDLError",
    "PlanSetTooLarge",
    "RolesError",
    "StripsError",
    "TaskError",
    "UnsolvableError",
    "ValidatorUnavailable",
]


class TaskError(GlideError):
    """A task that cannot be read, grounded or planned."""


class PDDLError(TaskError):
    """A PDDL file that cannot be read, or a task that is not well defined."""


class StripsError(TaskError):
    """PDDL outside the STRIPS-with-types subset pyperplan grounds."""


class RolesError(TaskError):
    """A roles file that is missing, malformed, or does not match its domain."""


class UnsolvableError(TaskError):
    """The goal cannot be reached, or the plan set could not be completed."""


class PlanSetTooLarge(TaskError):
    """The plans would have to be listed to walk them, and there are too many."""


class ValidatorUnavailable(GlideError):
    """The VAL binary is not installed."""


class LearnError(GlideError):
    """Inputs of instance learning that do not fit together."""


class ExecutorError(GlideError):
    """A grounded plan that cannot be turned into robot targets or executed."""


class ExportError(GlideError):
    """A grounded plan that cannot be exported, or an export whose extra is not installed."""
