"""Read a PDDL domain and problem into a validated task.

pyperplan's reader with GLIDE's own checks reads them first (fast,
:mod:`glide_plan.pddl.fast_reader`); whenever it declines, unified-planning reads them and its
messages name the fault. Every problem a user can put in the files ends in
:class:`PDDLError` with one line naming the file and, for syntax errors, the line and
column.
"""

from __future__ import annotations

import functools
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

from glide_plan.pddl.fast_reader import FastParse, NotFast, parse_fast
from glide_plan.pddl.strips_subset import StripsError, check_strips_domain, check_strips_problem
from perception.errors import GlideError, InputFileError
from perception.io.input_files import MAX_PDDL_BYTES, read_input_text

logger = logging.getLogger(__name__)

#: Requirements the planner grounds (pyperplan handles STRIPS with types).
SUPPORTED_REQUIREMENTS = frozenset({":strips", ":typing"})

_COMMENT = re.compile(r";[^\n]*")
_LINE_COL = re.compile(r"line:?\s*(\d+),\s*col:?\s*(\d+)")


class PDDLError(GlideError):
    """A PDDL file that cannot be read, or a task that is not well defined."""


@dataclass(frozen=True)
class PddlTask:
    """A PDDL task read and checked (by pyperplan's reader, or unified-planning's).

    Attributes:
        domain_path: the domain file.
        problem_path: the problem file.
        domain_name: the name after ``(define (domain ...``.
        problem_name: the name after ``(define (problem ...``.
        parameters: each action's parameter names (without ``?``) in declaration order.
        fast: pyperplan's parse of the files, when its reader and checks accepted them
            (:mod:`glide_plan.pddl.fast_reader`); ``None`` when unified-planning read them.

    """

    domain_path: Path
    problem_path: Path
    domain_name: str
    problem_name: str
    parameters: dict[str, list[str]] = field(hash=False)
    fast: FastParse | None = field(default=None, hash=False, compare=False)

    @functools.cached_property
    def up_problem(self) -> object:
        """The ``unified_planning.model.Problem``, read on first use (a validator's)."""
        return _parse(self.domain_path, self.problem_path)

    def action_parameters(self) -> dict[str, list[str]]:
        """Each action's parameter names (without ``?``) in declaration order."""
        return {name: list(params) for name, params in self.parameters.items()}


def _read_text(path: Path, what: str) -> str:
    try:
        text = read_input_text(path, f"{what} file", MAX_PDDL_BYTES)
    except InputFileError as err:
        raise PDDLError(err.message, path) from err
    if not _COMMENT.sub("", text).strip():
        raise PDDLError(f"{what} file is empty", path)
    return text


def _header_name(text: str, keyword: str) -> str | None:
    match = re.search(r"\(\s*" + keyword + r"\s+([^\s()]+)\s*\)", _COMMENT.sub("", text), re.I)
    return match.group(1).lower() if match else None


def _requirements(text: str) -> list[str]:
    match = re.search(r"\(\s*:requirements([^()]*)\)", _COMMENT.sub("", text), re.I)
    return match.group(1).lower().split() if match else []


def _syntax_message(err: Exception) -> str:
    """One line out of a pyparsing or unified-planning parse error."""
    lineno = getattr(err, "lineno", None)
    col = getattr(err, "col", None)
    text = str(getattr(err, "msg", None) or err).splitlines()[0]
    if lineno is None:
        found = _LINE_COL.search(text)
        if found:
            lineno, col = int(found.group(1)), int(found.group(2))
    text = re.sub(r"\s*\(at char \d+\),?\s*\(line:\d+, col:\d+\)", "", text)
    text = re.sub(r"\.?\s*(From|found at)?\s*line:?\s*\d+,\s*col.*$", "", text).strip()
    text = text.replace("Not able to handle: ", "unknown expression or predicate ")
    text = text.replace("Found invalid expression: ", "undefined name ")
    where = f"line {lineno}, column {col}: " if lineno is not None else ""
    return f"{where}{text}"


def _parse(domain_path: Path, problem_path: Path | None) -> object:
    """Run unified-planning's reader; map its errors to one line on the right file."""
    import pyparsing
    from unified_planning.exceptions import UPException
    from unified_planning.io import PDDLReader

    from glide_plan.pddl.up_environment import reader_environment

    blamed = domain_path if problem_path is None else problem_path
    try:
        reader = PDDLReader(reader_environment())
        if problem_path is None:
            return reader.parse_problem(str(domain_path))
        return reader.parse_problem(str(domain_path), str(problem_path))
    except pyparsing.ParseBaseException as err:
        raise PDDLError(f"syntax error at {_syntax_message(err)}", blamed) from err
    except SyntaxError as err:
        raise PDDLError(_syntax_message(err), blamed) from err
    except KeyError as err:
        raise PDDLError(f"undefined type or name {err.args[0]!r}", blamed) from err
    except UPException as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        first = first.split(" Different elements of a problem")[0]
        twice = re.match(r"Name (\S+) already defined!", first)
        if twice:
            first = (
                f"name '{twice.group(1)}' is defined twice "
                "(types, objects and predicates need distinct names)"
            )
        raise PDDLError(first, blamed) from err
    except (AssertionError, IndexError, TypeError, AttributeError, ValueError) as err:
        # unified-planning's reader fails on some malformed files with an internal error
        raise PDDLError(
            f"unified-planning cannot read the file ({type(err).__name__}); check its syntax",
            blamed,
        ) from err


def read_task(domain_path: str | Path, problem_path: str | Path) -> PddlTask:
    """Read and validate a PDDL domain and problem.

    Args:
        domain_path: the domain file (``domain.pddl``).
        problem_path: a problem file of that domain.

    Returns:
        The validated :class:`PddlTask`.

    Raises:
        PDDLError: a missing or empty file, a syntax error (with line and column),
            an undefined name, a ``:domain`` that does not match, or an unsupported
            requirement.

    """
    domain_path, problem_path = Path(domain_path), Path(problem_path)
    domain_text = _read_text(domain_path, "domain")
    problem_text = _read_text(problem_path, "problem")
    domain_name = _header_name(domain_text, "domain")
    if domain_name is None:
        raise PDDLError("not a PDDL domain: no '(define (domain NAME)' header", domain_path)
    problem_name = _header_name(problem_text, "problem")
    if problem_name is None:
        raise PDDLError("not a PDDL problem: no '(define (problem NAME)' header", problem_path)
    unsupported = [r for r in _requirements(domain_text) if r not in SUPPORTED_REQUIREMENTS]
    if unsupported:
        raise PDDLError(
            f"unsupported requirement {unsupported[0]} (supported: "
            f"{' '.join(sorted(SUPPORTED_REQUIREMENTS))})",
            domain_path,
        )
    wanted = _header_name(problem_text, ":domain")
    if wanted is None:
        raise PDDLError("problem has no '(:domain NAME)'", problem_path)
    if wanted != domain_name:
        raise PDDLError(
            f"problem is for domain '{wanted}' but {domain_path.name} defines '{domain_name}'",
            problem_path,
        )
    try:  # what pyperplan cannot ground is named before either reader sees it
        check_strips_domain(domain_text, domain_path)
        check_strips_problem(problem_text, problem_path)
    except StripsError as err:
        raise PDDLError(err.message, err.path) from err
    try:
        fast = parse_fast(domain_text, problem_text)
    except NotFast as why:
        logger.debug("pyperplan's reader declined (%s): reading with unified-planning", why)
    else:
        logger.debug("read %s / %s with pyperplan", domain_path, problem_path)
        return PddlTask(
            domain_path, problem_path, domain_name, problem_name, fast.action_parameters, fast
        )
    try:
        up_problem = _parse(domain_path, problem_path)
    except PDDLError:
        _parse(domain_path, None)  # a fault in the domain is reported on the domain file
        raise
    logger.debug("read %s / %s", domain_path, problem_path)
    parameters = {
        action.name: [p.name for p in action.parameters]
        for action in up_problem.actions  # type: ignore[attr-defined]
    }
    task = PddlTask(domain_path, problem_path, domain_name, problem_name, parameters)
    object.__setattr__(task, "up_problem", up_problem)  # the cached property's value
    return task
