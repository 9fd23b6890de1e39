"""The PDDL that pyperplan grounds, checked on the files' s-expressions before grounding.

unified-planning reads more PDDL than pyperplan grounds: ``(or ...)``, ``(not ...)``
in a precondition or goal, nested ``(and (and ...))``, quantifiers, conditional effects,
numbers. :func:`check_strips_domain` and :func:`check_strips_problem` tell such a task
(:class:`NotStrips`: it is read by unified-planning and grounded by
:mod:`glide_plan.pddl.adl`) from plain STRIPS (the fast path), and name what is wrong
in any PDDL (``()`` as an atom, a duplicate parameter, cyclic or undeclared types)
with its line. :func:`rewrite_either` writes ``(either ...)`` types, which
unified-planning does not read, as a type it does.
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


class NotStrips(Exception):
    """The text uses PDDL beyond STRIPS with types (its message says what and where).

    Not a user error: such a task is read by unified-planning and grounded by
    :mod:`glide_plan.pddl.adl`.
    """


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
                raise NotStrips(f"line {parent.line}: {_CONNECTIVES['either']} types")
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
        undeclared = [(name, p, line) for name, p, line in pairs if p not in declared]
        for name, _, line in pairs:
            seen = [name]
            cur = parent.get(name)
            while cur is not None and cur != "object":
                if cur in seen:
                    cycle = " - ".join([*seen[seen.index(cur) :], cur])
                    raise StripsError(f"line {line}: the types form a cycle ({cycle})", path)
                seen.append(cur)
                cur = parent.get(cur)
        if undeclared:
            # A parent used but not declared is a type of its own under object, as
            # unified-planning and Fast Downward read it; pyperplan would not.
            name, p, line = undeclared[0]
            raise NotStrips(f"line {line}: type '{name}' has the undeclared parent type '{p}'")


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
        raise NotStrips(f"line {node.line}: a nested (and ...) in {where}")
    if head in _CONNECTIVES:
        raise NotStrips(f"line {node.line}: {_CONNECTIVES[head]} in {where}")
    for arg in (node.items or [])[1:]:
        if arg.symbol is None:
            raise NotStrips(f"line {arg.line}: a list as an argument in {where}")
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


#: Sections of a domain or problem that pyperplan's reader takes.
_STRIPS_SECTIONS = {
    "domain",
    ":requirements",
    ":types",
    ":constants",
    ":predicates",
    ":action",
    "problem",
    ":domain",
    ":objects",
    ":init",
    ":goal",
}


def _sections_plain(define: _Node) -> None:
    for n in (define.items or [])[1:]:
        head = n.head()
        if head is not None and head not in _STRIPS_SECTIONS:
            raise NotStrips(f"line {n.line}: a ({head} ...) section")


def check_strips_domain(text: str, path: Path) -> None:
    """Check a domain's types and actions are in pyperplan's subset.

    Raises:
        StripsError: a fault in any PDDL (cyclic or undeclared types, a duplicate
            parameter, an empty atom), with its line.
        NotStrips: PDDL beyond STRIPS with types (read by unified-planning instead).
    """
    try:
        define = _define(parse_sexpr(text, path))
    except _Unbalanced:
        return  # a syntax error: the PDDL reader reports it with line and column
    if define is None:
        return  # the reader reports a missing header
    _check_types(define, path)
    _check_actions(define, path)
    _sections_plain(define)


def check_strips_problem(text: str, path: Path) -> None:
    """Check a problem's init and goal are in pyperplan's subset.

    Raises:
        StripsError: a fault in any PDDL (a variable in the initial state or the goal).
        NotStrips: PDDL beyond STRIPS with types (read by unified-planning instead).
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
    _sections_plain(define)


_EITHER = re.compile(r"\(\s*either\s+([^()]*)\)", re.I)


def _blank_comments(text: str) -> str:
    return re.sub(r";[^\n]*", lambda m: " " * len(m.group(0)), text)


def _type_parents(define: _Node, path: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    for sec in _section(define, ":types"):
        items = (sec.items or [])[1:]
        if any(n.symbol is None for n in items):
            n = next(n for n in items if n.symbol is None)
            raise StripsError(
                f"line {n.line}: (either ...) as a parent in (:types ...) is not supported "
                "(an action's or a predicate's parameter may be of (either ...) types)",
                path,
            )
        out.update({name: parent for name, parent, _ in _typed_names(items, path)})
    return out


def _common_type(types: list[str], parents: dict[str, str]) -> str:
    def chain(t: str) -> list[str]:
        out = [t]
        while out[-1] in parents and parents[out[-1]] not in out and len(out) < 1000:
            out.append(parents[out[-1]])
        return [*out, "object"]

    chains = [chain(t) for t in types]
    for t in chains[0]:
        if all(t in c for c in chains[1:]):
            return t
    return "object"


def rewrite_either(text: str, path: Path) -> tuple[str, dict[tuple[str, str], tuple[str, ...]]]:
    """A domain with ``(either ...)`` types, as unified-planning can read it (it reads none).

    Each ``(either t1 t2 ...)`` of an action's or a predicate's parameter becomes the
    nearest type all of ``t1 t2 ...`` are of (``object`` at worst), written in its place
    with the same line breaks (so unified-planning's line and column numbers still
    point into the file). The grounder then gives each such action parameter only the
    objects of ``t1 t2 ...``.

    Args:
        text: the domain file's text.
        path: the domain file (for messages).

    Returns:
        The text to read, and per ``(action, parameter)`` (lower case, no ``?``) the
        types the parameter takes; both unchanged when there is no ``(either ...)``.

    Raises:
        StripsError: an ``(either ...)`` elsewhere (a type's parent, a constant, a
            quantified variable), with its line.
    """
    if not _EITHER.search(_blank_comments(text)):
        return text, {}
    try:
        define = _define(parse_sexpr(text, path))
    except _Unbalanced:
        return text, {}  # unified-planning reports the syntax error
    if define is None:
        return text, {}
    parents = _type_parents(define, path)
    allowed: dict[tuple[str, str], tuple[str, ...]] = {}
    ok_lines: set[int] = set()

    def eithers(nodes: list[_Node]) -> list[tuple[int, _Node]]:
        return [(i, n) for i, n in enumerate(nodes) if n.head() == "either"]

    for n in (define.items or [])[1:]:
        head = n.head()
        if head == ":action":
            items = n.items or []
            name = (items[1].symbol or "?").lower() if len(items) > 1 else "?"
            params = _keyword_values(items[2:]).get(":parameters")
            if params is None or params.items is None:
                continue
            pending: list[str] = []
            nodes = params.items
            i = 0
            while i < len(nodes):
                if nodes[i].symbol == "-" and i + 1 < len(nodes):
                    kind = nodes[i + 1]
                    if kind.head() == "either":
                        types = tuple(t.symbol.lower() for t in (kind.items or [])[1:] if t.symbol)
                        allowed.update({(name, param): types for param in pending})
                        ok_lines.add(kind.line)
                    pending = []
                    i += 2
                    continue
                symbol = nodes[i].symbol
                if symbol is not None:
                    pending.append(symbol.lstrip("?").lower())
                i += 1
        elif head in (":predicates", ":functions"):
            for pred in (n.items or [])[1:]:
                for _, e in eithers(pred.items or []):
                    ok_lines.add(e.line)
    blanked = _blank_comments(text)
    out = []
    last = 0
    for match in _EITHER.finditer(blanked):
        line = text.count("\n", 0, match.start()) + 1
        if line not in ok_lines:
            raise StripsError(
                f"line {line}: (either ...) is supported for the parameters of actions and "
                "predicates only (not for a constant, a type or a quantified variable)",
                path,
            )
        common = _common_type(match.group(1).lower().split(), parents)
        span = text[match.start() : match.end()]
        pad = "".join("\n" if c == "\n" else " " for c in span[len(common) :])
        out += [text[last : match.start()], common, pad]
        last = match.end()
    out.append(text[last:])
    return "".join(out), allowed
