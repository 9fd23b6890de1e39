"""The inference methods by name, and each one's default model."""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

from grounding.methods.exact import ground_exact
from grounding.methods.importance_sampling import ground_is
from grounding.model.params import PAPER, ROBUST, ModelParams
from grounding.posterior.grounding_result import Grounding, MethodName
from perception.errors import OptionError

#: Inference methods by name (the CLI's ``--method`` choices).
METHODS: dict[MethodName, Callable[..., Grounding]] = {"exact": ground_exact, "is": ground_is}
#: Each method's default model.
DEFAULT_PARAMS: dict[MethodName, ModelParams] = {"exact": ROBUST, "is": PAPER}


def method_name(text: str) -> MethodName:
    """``text`` as a method name.

    Raises:
        OptionError: not a known method.
    """
    if text not in METHODS:
        raise OptionError(f"unknown method '{text}' (choose from {', '.join(METHODS)})")
    return cast(MethodName, text)
