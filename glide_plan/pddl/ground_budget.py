"""The time limit and the progress of grounding: checked as the grounder runs.

Grounding a large task (thousands of objects, actions of many parameters) can take
longer than the search that follows it. The grounders therefore ask a
:class:`GroundingBudget` every few thousand steps whether the time limit (``glide
--time-limit``, in CPU seconds of this process) has passed, and stop with one line
(:class:`~glide_plan.errors.UnsolvableError`) when it has. A caller that shows progress
(the CLI's bar on stderr) passes a callback; this module never prints.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

from glide_plan.errors import UnsolvableError

#: Work units (atoms joined, bindings tried) between two looks at the clock.
CHECK_EVERY = 2048
#: Seconds of grounding after which progress is reported (quick grounding shows none).
PROGRESS_AFTER_S = 1.0
#: The time limit when none is given (CPU seconds): the search's default.
DEFAULT_GROUNDING_LIMIT_S = 30.0

#: ``progress(done, total)``: work done and known so far (both grow while grounding).
Progress = Callable[[int, int], None]


class GroundingBudget:
    """The time limit of one grounding, and its progress callback.

    Args:
        time_limit_s: CPU seconds grounding may take (default
            :data:`DEFAULT_GROUNDING_LIMIT_S`); ``math.inf``: no limit.
        progress: called with ``(done, total)`` at most every clock check, once
            grounding has run :data:`PROGRESS_AFTER_S`; ``None``: no report.
        path: the problem file, named in the message.
        clock: the clock (seconds): this process's CPU time; tests pass a fake one.
        started_s: when the work started on ``clock`` (default: now), so that reading,
            grounding and the search share one time limit.
    """

    def __init__(
        self,
        time_limit_s: float | None = None,
        progress: Progress | None = None,
        path: Path | None = None,
        clock: Callable[[], float] = time.process_time,
        started_s: float | None = None,
    ) -> None:
        self.time_limit_s = DEFAULT_GROUNDING_LIMIT_S if time_limit_s is None else time_limit_s
        if not (self.time_limit_s > 0 and not math.isnan(self.time_limit_s)):
            raise ValueError("the time limit must be a positive number of seconds")
        self.progress = progress
        self.path = path
        self._clock = clock
        self.started_s = clock() if started_s is None else started_s
        self._tick = 0

    def elapsed_s(self) -> float:
        """CPU seconds since the work started."""
        return self._clock() - self.started_s

    def tick(self, done: int = 0, total: int = 0, units: int = 1) -> None:
        """Count ``units`` of work; every :data:`CHECK_EVERY`, look at the clock.

        Args:
            done: work done so far, for the progress report.
            total: work known so far (at least ``done``).
            units: work units this call stands for.

        Raises:
            UnsolvableError: the time limit has passed (one line naming the phase).
        """
        self._tick += units
        if self._tick < CHECK_EVERY:
            return
        self._tick = 0
        self.check(done, total)

    def check(self, done: int = 0, total: int = 0) -> None:
        """Look at the clock now: report progress, stop past the time limit.

        Raises:
            UnsolvableError: the time limit has passed.
        """
        elapsed = self.elapsed_s()
        if elapsed > self.time_limit_s:
            raise UnsolvableError(
                f"grounding the task took longer than the time limit of "
                f"{self.time_limit_s:g} CPU seconds (stopped after {elapsed:.1f} s; raise it "
                "with {param}, or give fewer objects)",
                self.path,
                parameter="time_limit_s",
            )
        if self.progress is not None and elapsed >= PROGRESS_AFTER_S:
            self.progress(done, max(total, done))
