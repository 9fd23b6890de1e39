"""Budgets of the plan-set search: states, bytes and seconds, checked as it runs.

A state count does not bound memory: a state of tower-200 is an integer of
thousands of bits, and a layer's successor lists grow with the operators. Nor does
it bound time: a state of tower-200 costs a dead-end test over 40,000 operators.
The search therefore asks a :class:`SearchBudget` as it goes whether it has passed

* its state bound (``--max-states`` of ``glide plans``; other commands use the default),
* its memory budget (:class:`MemoryBudget`: the resident memory, in bytes),
* its time limit (``glide --time-limit S``, :data:`DEFAULT_TIME_LIMIT_S` CPU
  seconds of this process, so a loaded machine does not refuse what it can solve),

and, before the time or the state bound is reached, whether it is *predicted* to
pass them. The prediction is deliberately optimistic, so that it refuses only a
search that cannot finish in time: the breadth-first search needs at least
:func:`plan_length_bound` layers (a lower bound on the shortest plan's length: the
goal facts still missing, over the most goal facts one action adds), and every
layer still to come is assumed to cost no more seconds and hold no more states than
the cheaper of the last two finished ones (the current layer's unexplored states at
its own measured rate). A search that grows faster than that (most do) is refused
later, by the bound itself.
"""

from __future__ import annotations

import math
import os
import resource
import time
from collections.abc import Callable, Collection

#: The memory budget when nothing smaller applies (bytes).
DEFAULT_BUDGET_B = 2 * 1024**3
#: States between two checks of the resident memory.
CHECK_EVERY = 4096
#: Seconds a plan-set search may take by default (``glide --time-limit``).
DEFAULT_TIME_LIMIT_S = 30.0
#: The largest time limit an option accepts (seconds; one day).
MAX_TIME_LIMIT_S = 86_400.0
#: Calls of :meth:`SearchBudget.check` between two looks at the clock (a look costs
#: about 0.6 us; an expansion 10 us to 25 ms).
CLOCK_EVERY = 8
#: A prediction is trusted once the search has run this long (seconds).
PREDICT_AFTER_S = 0.5

_time_limit_s = DEFAULT_TIME_LIMIT_S


def set_default_time_limit(seconds: float) -> None:
    """Set the time limit searches use when none is given (``glide --time-limit``).

    Raises:
        ValueError: not a finite positive number.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError("the time limit must be a positive number of seconds")
    global _time_limit_s
    _time_limit_s = seconds


def default_time_limit_s() -> float:
    """The time limit (seconds) of a search when none is given."""
    return _time_limit_s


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

    def message(self, states: int, options: Collection[str] = ()) -> str:
        """The sentence for the user (``options``: see :class:`SearchBudget`)."""
        return (
            f"stopped after {states:,} states: the search reached the memory budget of "
            f"{self.budget_b / 1024**2:,.0f} MB without completing the plan set (fewer "
            f"objects{_or_slack(options)})"
        )


def _or_slack(options: Collection[str]) -> str:
    """`` or a smaller --slack`` where the command has ``--slack``."""
    return " or a smaller --slack" if "--slack" in options else ""


def _popcount(mask: int) -> int:
    return mask.bit_count()


def plan_length_bound(initial: int, goal: int, adds: list[int]) -> int:
    """A lower bound on the length of any plan: missing goal facts over the most one action adds.

    Every goal fact false at the start must be added by some step, and a step adds
    at most ``max |add & goal|`` of them.

    Args:
        initial: the initial state (bitmask of facts).
        goal: the goal facts (bitmask).
        adds: each operator's add effects (bitmasks).

    Returns:
        The bound in steps (0 when the goal holds at the start).
    """
    missing = _popcount(goal & ~initial)
    if missing == 0:
        return 0
    most = max((_popcount(add & goal) for add in adds), default=0)
    return missing if most == 0 else math.ceil(missing / most)


class SearchBudget:
    """The state, memory and time bounds of one breadth-first plan-set search.

    The search reports each layer it starts and finishes and calls :meth:`check`
    after every state it expands; :meth:`check` returns the sentence for the user
    once a bound is passed or predicted to be passed (see the module).

    Args:
        max_states: the state bound (``--max-states``).
        time_limit_s: seconds the search may take (default :func:`default_time_limit_s`).
        min_layers: layers a complete search needs at least (the plan-length bound
            plus the slack).
        memory: the memory budget (default :class:`MemoryBudget`).
        clock: the clock (seconds): this process's CPU time, so that a loaded machine
            does not make a search look slower than it is; tests pass a fake one.
        started_s: when the search started on ``clock`` (default: now), so that two
            passes of one search share one time limit.
        options: the command-line options of the command running the search that a
            message may advise (``--max-states``, ``--slack``); a message names no
            other (``glide --time-limit`` is every command's).
    """

    def __init__(
        self,
        max_states: int,
        time_limit_s: float | None = None,
        min_layers: int = 0,
        memory: MemoryBudget | None = None,
        clock: Callable[[], float] = time.process_time,
        started_s: float | None = None,
        options: Collection[str] = (),
    ) -> None:
        self.max_states = max_states
        self.options = frozenset(options)
        self.time_limit_s = default_time_limit_s() if time_limit_s is None else time_limit_s
        self.min_layers = min_layers
        self.memory = MemoryBudget() if memory is None else memory
        self._clock = clock
        self._start = clock() if started_s is None else started_s
        self._layer_start = clock()
        self._layer_states = 1
        self._depth = 0
        self._done: list[tuple[float, int]] = []  # (seconds, states) of finished layers
        self._tick = 0

    def elapsed_s(self) -> float:
        """Seconds since the search started."""
        return self._clock() - self._start

    def for_pass(self, max_states: int, share: float = 1.0) -> SearchBudget:
        """A budget for one pass of the same search: its own state bound, the same clock.

        Args:
            max_states: the pass's state bound.
            share: the part of the time limit the pass may use (0 to 1).
        """
        return SearchBudget(
            max_states,
            self.time_limit_s * share,
            self.min_layers,
            self.memory,
            self._clock,
            self._start,
            self.options,
        )

    def start_layer(self, depth: int, states: int) -> None:
        """A layer of ``states`` states at ``depth`` starts being expanded."""
        now = self._clock()
        if depth > self._depth:
            self._done.append((now - self._layer_start, self._layer_states))
        self._depth, self._layer_states, self._layer_start = depth, max(states, 1), now

    def check(self, states: int, expanded_in_layer: int | None = None) -> str | None:
        """After an expansion: the reason to stop, or None to go on.

        Args:
            states: distinct states seen so far.
            expanded_in_layer: states of the current layer expanded so far; ``None``
                outside the breadth-first layers (no prediction, only the bounds).
        """
        if states > self.max_states:
            return self._states_message(states)
        if self.memory.exceeded(states):
            return self.memory.message(states, self.options)
        self._tick += 1
        if self._tick < CLOCK_EVERY:
            return None
        self._tick = 0
        now = self._clock()
        elapsed = now - self._start
        if elapsed > self.time_limit_s:
            return (
                f"stopped after {elapsed:.0f} s and {states:,} states: the plan set search "
                f"reached its time limit of {self.time_limit_s:g} CPU seconds (raise it with "
                f"glide --time-limit SECONDS, or give fewer objects{_or_slack(self.options)})"
            )
        if expanded_in_layer is None:
            return None
        return self._predicted(now, elapsed, states, expanded_in_layer)

    def _predicted(self, now: float, elapsed: float, states: int, expanded: int) -> str | None:
        left_in_layer = max(self._layer_states - expanded, 0)
        layer_s = now - self._layer_start
        rate_s = layer_s / max(expanded, 1)
        later = max(self.min_layers - self._depth - 1, 0)
        if self._done:
            cheap_s = min(s for s, _ in self._done[-2:])
            small = min(n for _, n in self._done[-2:])
        else:
            cheap_s, small = rate_s, 1
        seconds = elapsed + left_in_layer * rate_s + later * cheap_s
        # the state count needs no warm-up; the rates do (the first layers are noise)
        if elapsed >= PREDICT_AFTER_S and seconds > self.time_limit_s:
            return (
                f"refused after {elapsed:.1f} s and {states:,} states: the plan set search "
                f"would take at least {seconds:,.0f} s ({left_in_layer:,} states of layer "
                f"{self._depth} left at {rate_s * 1e3:.2g} ms each, then at least {later} "
                f"layers of {cheap_s:.2g} s for plans of at least {self.min_layers} steps), "
                f"over its time limit of {self.time_limit_s:g} CPU seconds (raise it with "
                "glide --time-limit SECONDS, or give fewer objects)"
            )
        at_least = states + later * small
        if at_least > self.max_states:
            over = (
                f"over --max-states {self.max_states:,}"
                if "--max-states" in self.options
                else f"over its bound of {self.max_states:,} states (give fewer objects)"
            )
            return (
                f"refused after {states:,} states: the plan set search would visit at "
                f"least {at_least:,} (at least {later} more layers of {small:,} states for "
                f"plans of at least {self.min_layers} steps), {over}"
            )
        return None

    def _states_message(self, states: int) -> str:
        del states  # the bound is named, as the state count just passed it
        advice = "raise --max-states" if "--max-states" in self.options else "give fewer objects"
        return (
            f"stopped after {self.max_states:,} states without completing the plan set ({advice})"
        )
