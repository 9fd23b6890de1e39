"""The inference methods by name: the function that runs each one and its options type.

As a planner's table of search algorithms, :data:`METHODS` maps a method's name (the
CLI's ``--method`` choices) to a :class:`Method`: the function that grounds one
fixation program and the type of its options. A caller looks the method up, builds
its options and runs it, with no branch on the name::

    method = METHODS[name]
    grounding = method.ground(program, plan_set, params, method.options(), progress)

Several demonstrations of one scene are grounded jointly by
:func:`~grounding.methods.fusion.ground_demos` (options:
:class:`~grounding.methods.fusion.FusionOptions`), which runs the exact method on each.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, NamedTuple, Protocol

from grounding.methods.exact import run_exact
from grounding.methods.exact_options import ExactOptions
from grounding.methods.importance_sampling import ISOptions, run_is
from grounding.model.params import PAPER, ROBUST, ModelParams
from grounding.model.plan_protocol import PlanSet
from grounding.posterior.grounding_result import Grounding, MethodName, Progress
from perception.fixations.program import FixationProgram

__all__ = ["DEFAULT_PARAMS", "METHODS", "Method", "MethodName", "MethodRun", "options_taking"]


class MethodRun(Protocol):
    """Grounds one fixation program against a plan set with a method's options."""

    def __call__(
        self,
        program: FixationProgram,
        plan_set: PlanSet,
        params: ModelParams,
        options: Any,
        progress: Progress | None = None,
    ) -> Grounding:
        """Ground ``program`` against ``plan_set`` (``options``: the method's type)."""
        ...


class Method(NamedTuple):
    """One inference method: what runs it and the type of its options.

    Attributes:
        ground: ``ground(program, plan_set, params, options, progress)``.
        options: its options type (a frozen dataclass; every field has a default).
    """

    ground: MethodRun
    options: type

    def takes(self, field: str) -> bool:
        """Whether this method's options have ``field`` (e.g. ``"beam"``)."""
        return field in {f.name for f in fields(self.options)}


#: Inference methods by name (the CLI's ``--method`` choices).
METHODS: dict[MethodName, Method] = {
    "exact": Method(run_exact, ExactOptions),
    "is": Method(run_is, ISOptions),
}

#: Each method's default model.
DEFAULT_PARAMS: dict[MethodName, ModelParams] = {"exact": ROBUST, "is": PAPER}


def options_taking(field: str) -> list[MethodName]:
    """The methods whose options have ``field`` (e.g. ``"beam"``), in table order."""
    return [name for name, method in METHODS.items() if method.takes(field)]
