"""Option limits of the ``glide`` command line, and bad options as one line.

Every option that takes a number has a range here, with the limit named in the
message: counts that set the work a command does (samples, glances, demos, slack)
are capped so that no command runs for minutes or fills memory before it could say
so; lengths and rates must be finite numbers in a sane range. A bad option value,
a missing option or an unknown one is one line ``glide: ...`` on stderr
(:class:`GlideGroup`), not click's usage box: exit 1 for a bad value, like every
other bad input, and exit 2 for a malformed command line.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

import typer
from typer._click import exceptions as click_exceptions
from typer.core import TyperGroup

#: Importance samples of ``--method is`` at most.
MAX_IS_SAMPLES = 100_000
#: Plans ``glide plans --sample`` draws at most.
MAX_PLAN_SAMPLES = 20_000
#: Plans ``glide plans --limit`` lists at most.
MAX_LIST_LIMIT = 1_000_000
#: Slack over the shortest plan length at most.
MAX_SLACK = 20
#: States of a plan-set search at most (``--max-states``).
MAX_STATES = 50_000_000
#: Seconds a plan-set search may take by default, and at most (``glide --time-limit``;
#: as glide_plan.planning.budget, written here so that --help does not import it).
DEFAULT_TIME_LIMIT_S = 30.0
MAX_TIME_LIMIT_S = 86_400.0
#: Beam width at most.
MAX_BEAM = 100_000
#: Demos ``glide simulate --count`` writes at most.
MAX_DEMOS = 10_000
#: Searching glances per pick at most.
MAX_GLANCES = 20
#: Distractor objects at most.
MAX_DISTRACTORS = 200
#: Seeds at most (numpy takes any non-negative integer; this keeps them printable).
MAX_SEED = 2**63 - 1
#: Sample rates (Hz) of a simulated tracker (real ones record at 30 to 1,000 Hz or so).
RATE_RANGE_HZ = (1.0, 1000.0)
#: A table's radius or a rectangle's coordinates (metres).
TABLE_RANGE_M = (0.01, 100.0)


def in_range(
    lo: float, hi: float, *, lo_open: bool = False, unit: str = ""
) -> Callable[[float | None], float | None]:
    """A typer callback accepting a finite number in ``[lo, hi]`` (``(lo, hi]``).

    Raises:
        typer.BadParameter: NaN, infinite, or outside the range (the range named).
    """
    low = "(" if lo_open else "["
    where = f"{low}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")

    def check(value: float | None) -> float | None:
        if value is None:
            return None
        if not math.isfinite(value):
            raise typer.BadParameter(f"{value} is not a finite number (range {where})")
        if value < lo or value > hi or (lo_open and value == lo):
            raise typer.BadParameter(f"{value:g} is outside the range {where}")
        return value

    return check


def _one_line(err: click_exceptions.ClickException) -> str:
    return " ".join(err.format_message().split())


class GlideGroup(TyperGroup):
    """The ``glide`` group: a usage error is one line ``glide: ...``.

    A bad option value (out of range, not a number) exits 1, like every other bad
    input; a malformed command line (an unknown option, a missing argument) exits 2.
    """

    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        """Run the command line; see the class."""
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click_exceptions.NoArgsIsHelpError as err:
            err.show()
            sys.exit(0)
        except click_exceptions.BadParameter as err:  # a value: the input is wrong
            typer.echo(f"glide: {_one_line(err)}", err=True)
            sys.exit(1)
        except click_exceptions.UsageError as err:  # the command line is malformed
            typer.echo(f"glide: {_one_line(err)}", err=True)
            sys.exit(2)
        except click_exceptions.ClickException as err:
            typer.echo(f"glide: {_one_line(err)}", err=True)
            sys.exit(1)
        except typer.Abort:
            typer.echo("glide: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)
