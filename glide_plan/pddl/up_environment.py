"""A unified-planning environment whose engine registry is built only when used.

unified-planning's ``Environment()`` builds its engine ``Factory`` at once: that imports
every installed planning engine and, through them, ConfigSpace and ``scipy.stats``
(about 1 s of CPU, most of a quick ``glide`` command). Reading PDDL needs none of it:
the reader uses the type manager, the expression manager and the type checker. This
environment builds the same parts as unified-planning's own constructor except the
factory, which it builds on first access (a plan validator or a simulator asks for it).

It is installed as unified-planning's global environment, so the problems it reads and
the validators made later through ``unified_planning.shortcuts`` share one environment.
"""

from __future__ import annotations

import logging
import sys
from typing import Any

logger = logging.getLogger(__name__)


def _lazy_environment_class() -> type:
    from unified_planning.environment import Environment

    class LazyFactoryEnvironment(Environment):
        """``Environment`` with the engine factory built on first use."""

        def __init__(self) -> None:
            # the same parts, in the same order, as Environment.__init__ (1.3), but
            # the factory (the engine registry) left for its first use
            import unified_planning.model
            import unified_planning.model.type_manager
            import unified_planning.model.walkers

            self._type_manager = unified_planning.model.type_manager.TypeManager()
            self._factory = None
            self._tc = unified_planning.model.walkers.TypeChecker(self)
            self._expression_manager = unified_planning.model.ExpressionManager(self)
            self._free_vars_oracle = unified_planning.model.FreeVarsOracle()
            self._simplifier = unified_planning.model.walkers.Simplifier(self)
            self._substituter = unified_planning.model.walkers.Substituter(self)
            self._free_vars_extractor = unified_planning.model.walkers.FreeVarsExtractor()
            self._names_extractor = unified_planning.model.walkers.NamesExtractor()
            self._credits_stream = sys.stdout
            # names shared across kinds (an action named like a predicate) are allowed;
            # the reader refuses the rest (glide_plan.pddl.reader._check_names)
            self._error_used_name = False

        @property
        def factory(self) -> Any:
            """The engine factory, built (importing every engine) on first access."""
            if self._factory is None:
                import unified_planning.engines

                logger.debug("building unified-planning's engine factory")
                self._factory = unified_planning.engines.Factory(self)
            return self._factory

    return LazyFactoryEnvironment


def reader_environment() -> Any:
    """unified-planning's global environment, made without the engine registry if new.

    Returns:
        The ``unified_planning.environment.Environment`` every reader and shortcut
        shares. If unified-planning already made its global environment (its factory
        built), that one is returned unchanged.

    """
    import unified_planning.environment as up_environment

    if up_environment.GLOBAL_ENVIRONMENT is None:
        up_environment.GLOBAL_ENVIRONMENT = _lazy_environment_class()()
    env = up_environment.GLOBAL_ENVIRONMENT
    env.error_used_name = False
    return env
