"""The PDDL that pyperplan grounds, checked on the files' s-expressions before grounding.

unified-planning reads more PDDL than pyperplan grounds: ``(or ...)``, ``(not ...)``
in a precondition or goal, nested ``(and (and ...))``, ``()`` as an atom, a duplicate
parameter, cyclic or undeclared types. Such a task would fail deep inside pyperplan
with a traceback; :func:`check_strips` names the construct, its line and where it
stands (the action's precondition, the goal) as one :class:`~glide_plan.pddl.reader.PDDLError`
line instead.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from glide_plan.errors import StripsError

#: Deepest s-expression nesting read (a STRIPS file needs fewer than ten levels).
MAX_DEPTH = 64

_TOKEN = re.compile(r"\(|\)|[^\s()]+")
_CONNECTIVES = {
    "or": "a disjunction (or ...)",
    "not": "a negation (not ...)",
    "imply": "an implication (imply ...)",
    "forall": "a quantifier (forall ...)",
    "exists": "a quantifier (exists ...)",
    "when": "a conditional effect (when ...)",
    "=": "an equality (= ...)",
    "either": "(either ...)",
}


class _Unbalanced(Exception):
    """Unbalanced parentheses: a syntax error the PDDL reader reports with its column."""


@dataclass
class _Node:
    """An s-expression: a symbol, or a list of nodes; with its line."""

    line: int
    symbol: str | None = None
    items: list[_Node] | None = None

    def head(self) -> str | None:
        if self.items and self.items[0].symbol is not None:
            return self.items[0].symbol.lower()
        return None


def parse_sexpr(text: str, path: Path) -> list[_Node]:
    """The top-level s-expressions of a PDDL text (comments removed).

    Raises:
        StripsError: nesting deeper than :data:`MAX_DEPTH`.
        _Unbalanced: unbalanced parentheses.
    """
    stack: list[list[_Node]] = [[]]
    lines: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        for token in _TOKEN.findall(line.split(";", 1)[0]):
            if token == "(":
                if len(stack) > MAX_DEPTH:
                    raise StripsError(
                        f"line {lineno}: nested more than {MAX_DEPTH} parentheses deep", path
                    )
                stack.append([])
                lines.append(lineno)
            elif token == ")":
                if len(stack) == 1:
                    raise _Unbalanced(lineno)
                items = stack.pop()
                stack[-1].append(_Node(lines.pop(), items=items))
            else:
                stack[-1].append(_Node(lineno, symbol=token))
    if len(stack) > 1:
        raise _Unbalanced(lines[-1])
    return stack[0]


def _section(define: _Node, key: str) -> list[_Node]:
    return [n for n in (define.items or []) if n.head() == key]


def _typed_names(items: list[_Node], path: Path) -> list[tuple[str, str, int]]:
    """``a b - t c`` -> ``[(a, t), (b, t), (c, object)]`` with lines."""
    out: list[tuple[str, str, int]] = []
    pending: list[_Node] = []
    i = 0
    while i < len(items):
        n = items[i]
        if n.symbol == "-" and i + 1 < len(items):
            parent = items[i + 1]
            if parent.symbol is None:
                raise StripsError(
                    f"line {parent.line}: {_CONNECTIVES['either']} types are not STRIPS", path
                )
            out += [(p.symbol or "", parent.symbol.lower(), p.line) for p in pending]
            pending = []
            i += 2
            continue
        if n.symbol is None:
            raise StripsError(f"line {n.line}: a list where a name is expected", path)
        pending.append(n)
        i += 1
    out += [(p.symbol or "", "object", p.line) for p in pending]
    return [(name.lower(), parent, line) for name, parent, line in out]


def _check_types(define: _Node, path: Path) -> None:
    for sec in _section(define, ":types"):
        pairs = _typed_names((sec.items or [])[1:], path)
        parent = {name: p for name, p, _ in pairs}
        declared = set(parent) | {"object"}
        for name, p, line in pairs:
            if p not in declared:
                raise StripsError(
                    f"line {line}: type '{name}' has the parent type '{p}', which is not "
                    "declared in (:types ...)",
                    path,
                )
        for name, _, line in pairs:
            seen = [name]
            cur = parent.get(name)
            while cur is not None and cur != "object":
                if cur in seen:
                    cycle = " - ".join([*seen[seen.index(cur) :], cur])
                    raise StripsError(f"line {line}: the types form a cycle ({cycle})", path)
                seen.append(cur)
                cur = parent.get(cur)


def _atom(node: _Node, where: str, path: Path, negated_ok: bool, variables_ok: bool = True) -> None:
    if node.symbol is not None:
        raise StripsError(
            f"line {node.line}: '{node.symbol}' in {where} is not an atom (an atom is in (...))",
            path,
        )
    if not node.items:
        raise StripsError(f"line {node.line}: '()' in {where} is not an atom", path)
    head = node.head()
    if head is None:
        raise StripsError(
            f"line {node.line}: a list where a predicate is expected in {where}", path
        )
    if head == "not" and negated_ok:
        inner = (node.items or [])[1:]
        if len(inner) != 1:
            raise StripsError(f"line {node.line}: (not ...) takes one atom in {where}", path)
        _atom(inner[0], where, path, negated_ok=False, variables_ok=variables_ok)
        return
    if head == "and":
        raise StripsError(
            f"line {node.line}: a nested (and ...) in {where}; pyperplan grounds one flat "
            "(and atom ...)",
            path,
        )
    if head in _CONNECTIVES:
        raise StripsError(
            f"line {node.line}: {_CONNECTIVES[head]} in {where}; pyperplan grounds STRIPS "
            "only (a conjunction of atoms)",
            path,
        )
    for arg in (node.items or [])[1:]:
        if arg.symbol is None:
            raise StripsError(f"line {arg.line}: a list as an argument in {where}", path)
        if not variables_ok and arg.symbol.startswith("?"):
            raise StripsError(
                f"line {arg.line}: the variable '{arg.symbol}' in {where} (a problem names "
                "objects, not variables)",
                path,
            )


def _conjunction(
    node: _Node, where: str, path: Path, negated_ok: bool, variables_ok: bool = True
) -> None:
    if node.head() == "and":
        for part in (node.items or [])[1:]:
            _atom(part, where, path, negated_ok, variables_ok)
    else:
        _atom(node, where, path, negated_ok, variables_ok)


def _keyword_values(items: list[_Node]) -> dict[str, _Node]:
    out: dict[str, _Node] = {}
    for i, n in enumerate(items[:-1]):
        if n.symbol is not None and n.symbol.startswith(":"):
            out[n.symbol.lower()] = items[i + 1]
    return out


def _check_actions(define: _Node, path: Path) -> None:
    for action in _section(define, ":action"):
        items = action.items or []
        name = items[1].symbol if len(items) > 1 and items[1].symbol else "?"
        fields = _keyword_values(items[2:])
        params = fields.get(":parameters")
        if params is not None:
            if params.items is None:
                raise StripsError(
                    f"line {params.line}: action '{name}': :parameters needs (...)", path
                )
            names = [n for n, _, _ in _typed_names(params.items, path)]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise StripsError(
                    f"line {params.line}: action '{name}' declares the parameter {twice[0]} twice",
                    path,
                )
        pre = fields.get(":precondition")
        if pre is not None:
            _conjunction(pre, f"the precondition of action '{name}'", path, negated_ok=False)
        eff = fields.get(":effect")
        if eff is not None:
            _conjunction(eff, f"the effect of action '{name}'", path, negated_ok=True)


def _define(nodes: list[_Node]) -> _Node | None:
    for n in nodes:
        if n.head() == "define":
            return n
    return None


def check_strips_domain(text: str, path: Path) -> None:
    """Check a domain's types and actions are in pyperplan's subset.

    Raises:
        StripsError: the construct and its line.
    """
    try:
        define = _define(parse_sexpr(text, path))
    except _Unbalanced:
        return  # a syntax error: the PDDL reader reports it with line and column
    if define is None:
        return  # the reader reports a missing header
    _check_types(define, path)
    _check_actions(define, path)


def check_strips_problem(text: str, path: Path) -> None:
    """Check a problem's init and goal are in pyperplan's subset.

    Raises:
        StripsError: the construct and its line.
    """
    try:
        define = _define(parse_sexpr(text, path))
    except _Unbalanced:
        return
    if define is None:
        return
    for init in _section(define, ":init"):
        for fact in (init.items or [])[1:]:
            _atom(fact, "the initial state", path, negated_ok=False, variables_ok=False)
    for goal in _section(define, ":goal"):
        for g in (goal.items or [])[1:]:
            _conjunction(g, "the goal", path, negated_ok=False, variables_ok=False)
