"""Read PDDL with pyperplan first: the fast path of :func:`glide_plan.pddl.reader.read_task`.

unified-planning reads PDDL with a full grammar and a type checker, and gives the error
messages GLIDE shows (file, line, column); importing and running it costs about 0.3 s
of CPU, a third of a quick ``glide`` command. pyperplan's reader takes a few
milliseconds but accepts some broken files (an undeclared object in the initial
state, a misspelt action parameter, an argument of the wrong type). This module parses
with pyperplan and then checks what pyperplan leaves unchecked, so that a file passes
here only if unified-planning would accept it too; whenever anything fails, the
caller asks unified-planning, whose message the user sees.

``benchmarks/bench_startup.py`` and ``tests/test_pddl_fast.py`` compare the two readers
on mutated copies of the bundled domains.
"""

from __future__ import annotations

import contextlib
import io
import logging
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

logger = logging.getLogger(__name__)

#: A name unified-planning's grammar accepts (pyperplan takes any token).
_NAME = re.compile(r"[A-Za-z][-\w]*\Z")


@dataclass(frozen=True)
class FastParse:
    """A domain and problem read by pyperplan and checked.

    Attributes:
        domain: pyperplan's ``Domain``.
        problem: pyperplan's ``Problem``.
        action_parameters: each action's parameter names (without ``?``), in
            declaration order.

    """

    domain: Any
    problem: Any
    action_parameters: dict[str, list[str]]


class NotFast(Exception):
    """pyperplan could not read the files, or a check failed: ask unified-planning."""


def _is_subtype(sub: Any, sup: Any) -> bool:
    t = sub
    seen = 0
    while t is not None and seen < 1000:
        if t is sup or t.name == sup.name:
            return True
        parent = t.parent
        t = parent if not isinstance(parent, str) else None
        seen += 1
    return False


def _fits(types: Any, wanted: Any) -> bool:
    """Whether a value of (one of) ``types`` may stand where one of ``wanted`` goes."""
    have = types if isinstance(types, list | tuple) else (types,)
    want = wanted if isinstance(wanted, list | tuple) else (wanted,)
    return all(any(_is_subtype(h, w) for w in want) for h in have)


def _check_domain(domain: Any) -> None:
    names: dict[str, str] = {}

    def claim(name: str, what: str) -> None:
        if not _NAME.match(name):
            raise NotFast(f"{what} name {name!r} is not a PDDL name")
        key = name.lower()
        if key in names and not (what == names[key] == "type"):
            raise NotFast(f"name {name} used for a {names[key]} and a {what}")
        names[key] = what

    for t in domain.types:
        if t != "object":
            claim(t, "type")
    for p, predicate in domain.predicates.items():
        claim(p, "predicate")
        if not all(_NAME.match(name[1:]) for name, _ in predicate.signature):
            raise NotFast(f"predicate {p}: a parameter is not a PDDL name")
    for c in domain.constants:
        claim(c, "object")
    for a in domain.actions:  # actions have a namespace of their own
        if not _NAME.match(a):
            raise NotFast(f"action name {a!r} is not a PDDL name")
    for action in domain.actions.values():
        params = {}
        for name, types in action.signature:
            if name in params or not _NAME.match(name[1:]):
                raise NotFast(f"action {action.name}: parameter {name} twice or unnamed")
            params[name] = types
        atoms = [*action.precondition, *action.effect.addlist, *action.effect.dellist]
        for atom in atoms:
            pred = domain.predicates[atom.name]
            for (arg, _), (_, wanted) in zip(atom.signature, pred.signature, strict=True):
                if arg in params:
                    have = params[arg]
                elif arg in domain.constants:
                    have = domain.constants[arg]
                else:
                    raise NotFast(f"action {action.name}: undefined name {arg}")
                if not _fits(have, wanted):
                    raise NotFast(f"action {action.name}: {arg} has the wrong type")


def _check_problem(domain: Any, problem: Any) -> None:
    taken = {n.lower() for n in (*domain.types, *domain.predicates)}
    for name in problem.objects:
        if not _NAME.match(name):
            raise NotFast(f"object name {name!r} is not a PDDL name")
        if name.lower() in taken or name in domain.constants:
            raise NotFast(f"object {name} reuses a name")
    atoms = [*problem.initial_state, *problem.goal]
    for atom in atoms:
        pred = domain.predicates.get(atom.name)
        if pred is None:
            raise NotFast(f"undefined predicate {atom.name}")
        if len(atom.signature) != len(pred.signature):
            raise NotFast(f"{atom.name}: wrong number of arguments")
        for (arg, _), (_, wanted) in zip(atom.signature, pred.signature, strict=True):
            have = problem.objects.get(arg, domain.constants.get(arg))
            if have is None:
                raise NotFast(f"undefined object {arg}")
            if not _fits(have, wanted):
                raise NotFast(f"{arg} has the wrong type for {atom.name}")


def _type_helper(iter: Any, type_class: Any) -> list[Any]:
    """The object and variable lists of pyperplan, read in linear time (it inserts at the front).

    The same list in the same order: names are kept in the order read and given the
    type that follows them (a list of ``(either ...)`` types, or none: untyped). It
    reads the iterator's items directly (a problem of 10**6 objects: about a second).
    """
    from pyperplan.pddl.lisp_iterators import LispIterator
    from pyperplan.pddl.parser import (
        Variable,
        _parse_string_helper,
        parse_list_template,
        reserved,
    )

    items = iter.contents
    if not isinstance(items, list):
        raise ValueError("a list of names is expected")
    variable = type_class == Variable
    result: list[Any] = []
    pending: list[str] = []
    k = iter.position
    while k < len(items):
        var = items[k]
        k += 1
        if not isinstance(var, str):
            raise ValueError("a name is expected, not a list")
        if not variable and var and var[0] in reserved:
            raise ValueError("Error type must not begin with reserved char!")
        if var == "-":
            if k >= len(items):
                raise ValueError("a type is expected after '-'")
            kind = items[k]
            k += 1
            if isinstance(kind, list):
                types_iter = LispIterator(kind)
                if not types_iter.try_match("either"):
                    raise ValueError('Error multiple parent definition must start with "either"')
                either = parse_list_template(_parse_string_helper, types_iter)
                result += [type_class(name, either) for name in pending]
            else:
                result += [type_class(name, [kind] if variable else kind) for name in pending]
            pending = []
        elif var:
            if variable and var[0] != "?":
                raise ValueError('Error variables must start with a "?"')
            pending.append(var)
    iter.position = len(items)
    result += [type_class(name, None) for name in pending]
    return result


@contextlib.contextmanager
def _linear_type_lists() -> Iterator[None]:
    """The parser of pyperplan with :func:`_type_helper` (10**6 objects read in about a second)."""
    import pyperplan.pddl.parser as pp_parser

    original = pp_parser._parse_type_helper
    pp_parser._parse_type_helper = _type_helper
    try:
        yield
    finally:
        pp_parser._parse_type_helper = original


def parse_fast(domain_text: str, problem_text: str) -> FastParse:
    """Parse a domain and problem with pyperplan and check them.

    Args:
        domain_text: the domain file's text (byte-order mark removed).
        problem_text: the problem file's text.

    Returns:
        The parsed and checked :class:`FastParse`.

    Raises:
        NotFast: pyperplan failed, or a check failed; the caller then reads the
            files with unified-planning for the message (or, if that accepts them,
            reports pyperplan's reason).

    """
    from pyperplan.pddl.parser import Parser

    parser = Parser("domain.pddl", "problem.pddl")
    parser.domInput = domain_text
    parser.probInput = problem_text
    try:
        with contextlib.redirect_stdout(io.StringIO()), _linear_type_lists():
            domain = parser.parse_domain(read_from_file=False)
            problem = parser.parse_problem(domain, read_from_file=False)
        _check_domain(domain)
        _check_problem(domain, problem)
    except NotFast:
        raise
    except (Exception, SystemExit) as err:  # pyperplan raises many kinds, or exits
        raise NotFast(f"{type(err).__name__}: {err}") from err
    params = {
        name: [p.lstrip("?") for p, _ in action.signature]
        for name, action in domain.actions.items()
    }
    return FastParse(domain, problem, params)
