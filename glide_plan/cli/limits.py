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


def table_rect_in_range(value: str | None) -> str | None:
    """A typer callback for ``--table-rect``: coordinates and sides of a sane size.

    Four numbers within ``[-R, R]`` metres (``R`` the largest table,
    :data:`TABLE_RANGE_M`), each side at least the smallest; anything else that is
    not four finite numbers with XMIN < XMAX and YMIN < YMAX is left to the outline's
    own parser (:func:`perception.geometry.table.parse_table`), which names it.

    Raises:
        typer.BadParameter: a coordinate or a side out of range (the range named).
    """
    if value is None:
        return None
    try:
        xmin, ymin, xmax, ymax = (float(p) for p in value.split(","))
    except ValueError:  # not four numbers: parse_table says so
        return value
    lo, hi = TABLE_RANGE_M
    for v in (xmin, ymin, xmax, ymax):
        if math.isfinite(v) and not -hi <= v <= hi:
            raise typer.BadParameter(f"{v:g} is outside the range [{-hi:g}, {hi:g}] m")
    width, height = xmax - xmin, ymax - ymin
    if 0 < width < lo or 0 < height < lo:
        raise typer.BadParameter(
            f"{width:g} m by {height:g} m: each side must be at least {lo:g} m"
        )
    return value


def _one_line(err: typer.TyperException) -> str:
    return " ".join(err.format_message().split())


def exit_code_for(err: typer.TyperException) -> int:
    """The exit code of a command-line error: 1 a bad value, 2 a malformed command line.

    A value that was given and is wrong (out of range, not a number, no such file)
    is bad input, exit 1; an unknown option or command, an option without its value,
    or a missing required option or argument (``Missing option '--out'.``) is a
    usage error, exit 2; any other error of the command line exits with its own code.
    """
    if isinstance(err, typer.BadParameter) and not err.format_message().startswith("Missing "):
        return 1
    return err.exit_code


class GlideGroup(TyperGroup):
    """The ``glide`` group: a usage error is one line ``glide: ...``.

    A bad option value (out of range, not a number) exits 1, like every other bad
    input; a malformed command line (an unknown option, a missing option or
    argument) exits 2 (:func:`exit_code_for`). ``glide`` alone prints the help.
    """

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        """The group's own options; no arguments at all: the help on stderr, exit 0."""
        if not args and self.no_args_is_help and not ctx.resilient_parsing:
            typer.echo(ctx.get_help(), err=True)
            raise typer.Exit(0)
        rest: list[str] = super().parse_args(ctx, args)
        return rest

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
        except typer.Abort:
            typer.echo("glide: aborted", err=True)
            sys.exit(1)
        except typer.TyperException as err:
            typer.echo(f"glide: {_one_line(err)}", err=True)
            sys.exit(exit_code_for(err))
        sys.exit(rv if isinstance(rv, int) else 0)
