"""A memory budget for searches: bytes, not only states.

A state count does not bound memory: a state of tower-200 is an integer of
thousands of bits, and a layer's successor lists grow with the operators. The plan
set search asks :class:`MemoryBudget` every few thousand states whether the
process's resident memory has passed the budget, and stops with a clear message
(a state limit) before the machine runs out.
"""

from __future__ import annotations

import os
import resource

#: The budget when nothing smaller applies (bytes).
DEFAULT_BUDGET_B = 2 * 1024**3
#: States between two checks of the resident memory.
CHECK_EVERY = 4096


def _physical_b() -> int | None:
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def resident_b() -> int | None:
    """This process's resident memory (bytes), or None where it cannot be read."""
    try:
        with open("/proc/self/statm") as handle:
            pages = int(handle.read().split()[1])
        return pages * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, IndexError):
        return None


def default_budget_b() -> int:
    """The budget: 2 GiB, or half the physical memory or address-space limit if less."""
    budget = DEFAULT_BUDGET_B
    phys = _physical_b()
    if phys:
        budget = min(budget, phys // 2)
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        budget = min(budget, soft // 2)
    return budget


class MemoryBudget:
    """Whether a search has passed its memory budget (checked every few thousand states).

    Args:
        budget_b: the budget (bytes); default :func:`default_budget_b`.
    """

    def __init__(self, budget_b: int | None = None) -> None:
        self.budget_b = default_budget_b() if budget_b is None else budget_b
        self._next = CHECK_EVERY

    def exceeded(self, states: int) -> bool:
        """True once the resident memory passes the budget.

        It is read at most every :data:`CHECK_EVERY` states.
        """
        if states < self._next:
            return False
        self._next = states + CHECK_EVERY
        used = resident_b()
        return used is not None and used > self.budget_b

    def message(self, states: int) -> str:
        """The sentence for the user."""
        return (
            f"stopped after {states:,} states: the search reached the memory budget of "
            f"{self.budget_b / 1024**2:,.0f} MB without completing the plan set (fewer "
            "objects or a smaller --slack)"
        )
