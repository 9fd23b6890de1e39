"""Read a PDDL domain and problem into a validated task.

A plain STRIPS task is read by pyperplan's reader with GLIDE's own checks (fast,
:mod:`glide_plan.pddl.fast_reader`); any other task, and any task that reader declines,
is read by unified-planning, whose messages name the fault. The ``:requirements`` line
is not a gate: what the files use decides. unified-planning reads STRIPS, typing,
negative, disjunctive, existential and universal preconditions, equality, conditional
effects and action costs; what it reads beyond those (numeric fluents, durative actions,
timed initial literals) is refused in one line naming the feature
(:data:`SUPPORTED_FEATURES`). Every problem a user can put in the files ends in
:class:`PDDLError` with one line naming the file and, for syntax errors, the line and
column.

Names: a predicate's name may be no type's or object's (constants included); an
action's name may also be a predicate's, a type's or an object's, and a type's an
object's (``cart - cart``): PDDL never writes one where the other goes, so those are
read in namespaces of their own.
"""

from __future__ import annotations

import functools
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from glide_plan.errors import PDDLError, StripsError
from glide_plan.pddl.fast_reader import FastParse, NotFast, parse_fast
from glide_plan.pddl.strips_subset import (
    NotStrips,
    check_strips_domain,
    check_strips_problem,
    rewrite_either,
)
from perception.errors import InputFileError
from perception.io.files import MAX_PDDL_BYTES, read_input_text

logger = logging.getLogger(__name__)

#: The features of unified-planning's problem kind that GLIDE grounds.
SUPPORTED_FEATURES = frozenset(
    {
        "ACTION_BASED",
        "FLAT_TYPING",
        "HIERARCHICAL_TYPING",
        "NEGATIVE_CONDITIONS",
        "DISJUNCTIVE_CONDITIONS",
        "EQUALITIES",
        "EXISTENTIAL_CONDITIONS",
        "UNIVERSAL_CONDITIONS",
        "CONDITIONAL_EFFECTS",
        "FORALL_EFFECTS",
        "ACTIONS_COST",
        "INT_NUMBERS_IN_ACTIONS_COST",
        "REAL_NUMBERS_IN_ACTIONS_COST",
        "STATIC_FLUENTS_IN_ACTIONS_COST",
        "UNDEFINED_INITIAL_NUMERIC",
    }
)
#: How a refused feature is named (unified-planning's feature -> PDDL words).
_FEATURE_WORDS = {
    "CONTINUOUS_TIME": "durative actions (:durative-action)",
    "DISCRETE_TIME": "durative actions (:durative-action)",
    "TIMED_EFFECTS": "timed initial literals",
    "TIMED_GOALS": "timed goals",
    "INT_FLUENTS": "numeric fluents ((:functions ...) beyond (total-cost))",
    "REAL_FLUENTS": "numeric fluents ((:functions ...) beyond (total-cost))",
    "NUMERIC_FLUENTS": "numeric fluents ((:functions ...) beyond (total-cost))",
    "FLUENTS_IN_ACTIONS_COST": "action costs that change during a plan",
    "TRAJECTORY_CONSTRAINTS": "trajectory constraints (:constraints)",
    "STATE_INVARIANTS": "state invariants",
    "PROCESSES": "processes",
    "EVENTS": "events",
}

_COMMENT = re.compile(r";[^\n]*")
_DERIVED = re.compile(r"\(\s*:derived\b(?!-)", re.I)
_DERIVED_REQUIREMENT = re.compile(r":derived-predicates\b", re.I)
_LINE_COL = re.compile(r"line:?\s*(\d+),\s*col:?\s*(\d+)")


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
        either: the types each action parameter of an ``(either ...)`` type takes, by
            ``(action, parameter)`` in lower case
            (:func:`glide_plan.pddl.strips_subset.rewrite_either`).

    """

    domain_path: Path
    problem_path: Path
    domain_name: str
    problem_name: str
    parameters: dict[str, list[str]] = field(hash=False)
    fast: FastParse | None = field(default=None, hash=False, compare=False)
    either: dict[tuple[str, str], tuple[str, ...]] = field(
        default_factory=dict, hash=False, compare=False
    )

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
    """Run unified-planning's reader; map its errors to one line on the right file.

    Raises:
        PDDLError: the files cannot be read, use a feature GLIDE does not ground
            (:data:`SUPPORTED_FEATURES`), or reuse a name.
    """
    import warnings

    import pyparsing
    from unified_planning.exceptions import UPException
    from unified_planning.io import PDDLReader

    from glide_plan.pddl.up_environment import reader_environment

    blamed = domain_path if problem_path is None else problem_path
    raw_domain = _read_text(domain_path, "domain")
    if _DERIVED.search(_COMMENT.sub("", raw_domain)):
        # unified-planning's grammar has neither (:derived ...) nor its requirement
        raise PDDLError(
            "derived predicates (:derived) are not supported: GLIDE "
            "enumerates sequential plans of instantaneous actions over true/false facts "
            "(see docs/guide/tasks.md)",
            domain_path,
        )
    # a requirement declared but not used refuses nothing: blanked, columns kept
    raw_domain = _DERIVED_REQUIREMENT.sub(lambda m: " " * len(m.group()), raw_domain)
    domain_text, _ = rewrite_either(raw_domain, domain_path)
    problem_text = None if problem_path is None else _read_text(problem_path, "problem")
    if problem_text is not None:
        problem_text = _initialise_total_cost(problem_text)
    moved: set[str] = set()
    try:
        while True:
            reader = PDDLReader(reader_environment())
            try:
                with warnings.catch_warnings():  # a name shared with an action: checked below
                    warnings.filterwarnings("ignore", message="Name .* already defined")
                    problem = reader.parse_problem_string(domain_text, problem_text)
                break
            except SyntaxError as err:
                # a domain naming one of the problem's objects, as IPC's tyreworld names
                # `wrench`: read as a constant of the domain, as Fast Downward reads it
                name = _invalid_name(err)
                if problem_text is None or name is None or name in moved:
                    raise
                rewritten = _object_as_constant(domain_text, problem_text, name)
                if rewritten is None:
                    raise
                domain_text, problem_text = rewritten
                moved.add(name)
    except pyparsing.ParseBaseException as err:
        raise PDDLError(f"syntax error at {_syntax_message(err)}", blamed) from err
    except RecursionError as err:
        # pyparsing recurses a few dozen frames per level of parentheses
        raise PDDLError(
            "expressions nested too deeply for unified-planning's reader "
            "(flatten nested (and ...) or (or ...))",
            blamed,
        ) from err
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
                f"name '{twice.group(1)}' is defined twice (two types, two predicates, two "
                "objects or two actions of one name: unified-planning's rule that the "
                "elements of one kind have distinct names)"
            )
        raise PDDLError(first, blamed) from err
    except (AssertionError, IndexError, TypeError, AttributeError, ValueError) as err:
        # unified-planning's reader fails on some malformed files with an internal error
        raise PDDLError(
            f"unified-planning cannot read the file ({type(err).__name__}); check its syntax",
            blamed,
        ) from err
    _check_names(problem, domain_path)
    if problem_path is not None:
        _check_features(problem, domain_path)
    return problem


_METRIC_TOTAL_COST = re.compile(r"\(\s*:metric\s+minimize\s+\(\s*total-cost\s*\)\s*\)", re.I)
_TOTAL_COST_VALUE = re.compile(r"\(\s*=\s*\(\s*total-cost\s*\)", re.I)
_INIT = re.compile(r"\(\s*:init\b", re.I)


_INVALID_NAME = re.compile(r"Found invalid expression: ([^\s.,()]+)")
_OBJECTS = re.compile(r"\(\s*:objects\b", re.I)
_CONSTANTS = re.compile(r"\(\s*:constants\b", re.I)
_PREDICATES = re.compile(r"\(\s*:predicates\b", re.I)


def _invalid_name(err: Exception) -> str | None:
    """The name unified-planning's reader could not resolve, if that is the error."""
    found = _INVALID_NAME.search(str(getattr(err, "msg", None) or err))
    return found.group(1) if found else None


def _closing(code: str, start: int) -> int:
    """The index of the parenthesis closing the one at ``start``."""
    depth = 0
    for i in range(start, len(code)):
        if code[i] == "(":
            depth += 1
        elif code[i] == ")":
            depth -= 1
            if depth == 0:
                return i
    return len(code)


def _object_as_constant(domain_text: str, problem_text: str, name: str) -> tuple[str, str] | None:
    """Both texts with the problem's object ``name`` moved into the domain's constants.

    ``None`` when the problem declares no such object. The problem keeps its line and
    column numbers (the name is blanked); the domain gains the constant on the line of
    its ``(:constants`` or ``(:predicates``.
    """
    code = _COMMENT.sub(lambda m: " " * len(m.group()), problem_text)
    section = _OBJECTS.search(code)
    if section is None:
        return None
    end = _closing(code, section.start())
    tokens = re.findall(r"[^\s()]+", code[section.end() : end])
    typed: list[tuple[str, str]] = []
    pending: list[str] = []
    i = 0
    while i < len(tokens):
        if tokens[i] == "-" and i + 1 < len(tokens):
            typed += [(n, tokens[i + 1]) for n in pending]
            pending, i = [], i + 2
            continue
        pending.append(tokens[i])
        i += 1
    typed += [(n, "object") for n in pending]
    kinds = [k for n, k in typed if n.lower() == name.lower()]
    if not kinds or kinds[0].startswith("("):
        return None
    kind = kinds[0]
    kept = " ".join(f"{n} - {k}" for n, k in typed if n.lower() != name.lower())
    lines = code[section.end() : end].count("\n")  # keep the problem's line numbers
    body = " " + kept + "\n" * lines
    problem_text = problem_text[: section.end()] + body + problem_text[end:]
    domain_code = _COMMENT.sub(lambda m: " " * len(m.group()), domain_text)
    anchor = _CONSTANTS.search(domain_code)
    if anchor is not None:
        at = anchor.end()
        domain_text = f"{domain_text[:at]} {name} - {kind}{domain_text[at:]}"
    else:
        anchor = _PREDICATES.search(domain_code)
        if anchor is None:
            return None
        at = anchor.start()
        domain_text = f"{domain_text[:at]}(:constants {name} - {kind}) {domain_text[at:]}"
    return domain_text, problem_text


def _initialise_total_cost(problem_text: str) -> str:
    """The problem with ``(= (total-cost) 0)`` in its init when it minimises an unset cost.

    The action-costs requirement asks the initial state to set ``(total-cost)`` to 0;
    some published problems (IPC 2014's tetris) leave it out, and planners such as Fast
    Downward then start it at 0. unified-planning would instead read ``total-cost`` as a
    numeric fluent without a value. Line and column numbers are kept (the fact goes on
    the ``(:init`` line).
    """
    code = _COMMENT.sub(lambda m: " " * len(m.group()), problem_text)
    init = _INIT.search(code)
    if init is None or not _METRIC_TOTAL_COST.search(code) or _TOTAL_COST_VALUE.search(code):
        return problem_text
    at = init.end()
    return f"{problem_text[:at]} (= (total-cost) 0){problem_text[at:]}"


def _check_names(problem: Any, path: Path) -> None:
    """Refuse a name given to a predicate and to a type or an object.

    An action may share any name, and a type an object's (``cart - cart``, as IPC's
    tidybot writes): PDDL never writes one where the other goes.
    """
    kinds: dict[str, str] = {}
    named = [
        *((t.name, "type") for t in problem.user_types),
        *((f.name, "predicate") for f in problem.fluents),
        *((o.name, "object") for o in problem.all_objects),
    ]
    for name, kind in named:
        key = name.lower()
        if key in kinds and kinds[key] != kind and "predicate" in (kinds[key], kind):
            raise PDDLError(
                f"name '{name}' is both {_a(kinds[key])} and {_a(kind)}: a predicate needs a "
                "name no type or object has (only an action may share it)",
                path,
            )
        kinds[key] = kind


def _a(noun: str) -> str:
    """The noun with its indefinite article ("a type", "an object")."""
    return f"an {noun}" if noun[0] in "aeiou" else f"a {noun}"


def _check_features(problem: Any, path: Path) -> None:
    """Refuse what unified-planning read but GLIDE does not ground, naming the feature."""
    features = set(problem.kind.features)
    if any(type(a).__name__ != "InstantaneousAction" for a in problem.actions):
        features.add("CONTINUOUS_TIME")
    unsupported = sorted(features - SUPPORTED_FEATURES)
    if unsupported:
        words = [_FEATURE_WORDS.get(f, f.lower().replace("_", " ")) for f in unsupported]
        named = [w for f, w in zip(unsupported, words, strict=True) if f in _FEATURE_WORDS]
        first = (named or words)[0]
        raise PDDLError(
            f"{first} are not supported: GLIDE enumerates sequential plans of instantaneous "
            "actions over true/false facts (see docs/guide/tasks.md)",
            path,
        )


def read_domain(domain_path: str | Path) -> object:
    """Read a domain alone with unified-planning (its ``Problem`` without objects or goal).

    Raises:
        PDDLError: the domain cannot be read (see :func:`read_task`).
    """
    return _parse(Path(domain_path), None)


def read_task(domain_path: str | Path, problem_path: str | Path) -> PddlTask:
    """Read and validate a PDDL domain and problem.

    Args:
        domain_path: the domain file (``domain.pddl``).
        problem_path: a problem file of that domain.

    Returns:
        The validated :class:`PddlTask`.

    Raises:
        PDDLError: a missing or empty file, a syntax error (with line and column),
            an undefined name, a ``:domain`` that does not match, a reused name, or a
            feature GLIDE does not ground (named).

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
    wanted = _header_name(problem_text, ":domain")
    if wanted is None:
        raise PDDLError("problem has no '(:domain NAME)'", problem_path)
    if wanted != domain_name:
        raise PDDLError(
            f"problem is for domain '{wanted}' but {domain_path.name} defines '{domain_name}'",
            problem_path,
        )
    plain = True
    try:  # plain STRIPS takes the fast path; faults of any PDDL are named here
        check_strips_domain(domain_text, domain_path)
        check_strips_problem(problem_text, problem_path)
    except StripsError as err:
        raise PDDLError(err.message, err.path) from err
    except NotStrips as why:
        logger.debug("not plain STRIPS (%s): reading with unified-planning", why)
        plain = False
    if plain:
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
        _, either = rewrite_either(domain_text, domain_path)
    except StripsError as err:
        raise PDDLError(err.message, err.path) from err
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
    task = PddlTask(domain_path, problem_path, domain_name, problem_name, parameters, either=either)
    object.__setattr__(task, "up_problem", up_problem)  # the cached property's value
    return task
