"""Ground PDDL beyond STRIPS from unified-planning's reading, exactly, to bitmask operators.

A task with negative or disjunctive preconditions, equality, ``exists``/``forall``,
``imply``, conditional effects (``when``, ``forall`` effects) or action costs is read by
unified-planning and grounded here, with no compilation: every ground action keeps
its domain name and arguments (``(move cup-1 tray seat-1)``), and its precondition
becomes a disjunction of conjunctions of literals (equality and facts no action
changes are decided while grounding). Each disjunct is one
:class:`~glide_plan.pddl.operators.Operator` of that name with its positive facts
(``pre``) and negative ones (``neg``); conditional effects become per-state
:class:`~glide_plan.pddl.operators.CondEffect` effects (one per disjunct of their
condition). The planner tests the negative literals and the effect conditions in the
state, and takes at most one operator of a name per state, so the plans are exactly
those of the PDDL semantics (effects read the state before the action; an add wins
over a delete of the same fact).

Action costs (``(increase (total-cost) ...)``, constants or facts no action changes)
are evaluated per ground action into ``Operator.cost``. A ground action whose cost
reads a number the problem does not give (elevators' ``(travel-slow n0 n5)`` for a lift
that never reaches ``n0``) is not applicable, as in PDDL 2.1, where an effect on an
undefined value makes the action inapplicable: it is left out.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator
from fractions import Fraction
from typing import Any

from glide_plan.errors import PDDLError
from glide_plan.pddl.ground_budget import GroundingBudget
from glide_plan.pddl.operators import CondEffect, Operator, StripsTask
from glide_plan.pddl.reader import PddlTask
from glide_plan.pddl.roles import Roles, step_of

logger = logging.getLogger(__name__)

#: Most conjunctions a precondition, an effect condition or the goal may ground to.
MAX_DISJUNCTS = 4096

Atom = tuple[str, tuple[str, ...]]
#: A conjunction of literals: (atoms that must hold, atoms that must not).
Conj = tuple[frozenset[Atom], frozenset[Atom]]
_TRUE: list[Conj] = [(frozenset(), frozenset())]


class _Grounder:
    """The state of one grounding: the problem, its static facts and the fact index."""

    def __init__(self, task: PddlTask) -> None:
        self.task = task
        problem: Any = task.up_problem
        self.problem = problem
        changed = set()
        for action in problem.actions:
            for effect in action.effects:
                changed.add(effect.fluent.fluent().name)
        self.changed = changed
        self.init: set[Atom] = set()
        self.numbers: dict[Atom, Fraction] = {}
        for fnode, value in problem.explicit_initial_values.items():
            atom = (fnode.fluent().name, tuple(str(a.object()) for a in fnode.args))
            if value.is_bool_constant():
                if value.bool_constant_value():
                    self.init.add(atom)
            elif value.is_int_constant() or value.is_real_constant():
                self.numbers[atom] = Fraction(value.constant_value())
        self.objects: dict[str, list[str]] = {}
        self.index: dict[Atom, int] = {}

    def of_type(self, type_: Any) -> list[str]:
        key = str(type_)
        if key not in self.objects:
            self.objects[key] = sorted(o.name for o in self.problem.objects(type_))
        return self.objects[key]

    def bit(self, atom: Atom) -> int:
        i = self.index.get(atom)
        if i is None:
            i = self.index[atom] = len(self.index)
        return 1 << i

    def mask(self, atoms: frozenset[Atom]) -> int:
        out = 0
        for atom in atoms:
            out |= self.bit(atom)
        return out

    # ---------------------------------------------------------------- formulas

    def atom(self, node: Any, binding: dict[str, str]) -> Atom:
        return (node.fluent().name, tuple(self.name(a, binding) for a in node.args))

    def name(self, node: Any, binding: dict[str, str]) -> str:
        if node.is_object_exp():
            return str(node.object().name)
        if node.is_parameter_exp():
            return binding[node.parameter().name]
        if node.is_variable_exp():
            return binding[node.variable().name]
        raise PDDLError(f"cannot ground the argument {node}", self.task.domain_path)

    def dnf(self, node: Any, binding: dict[str, str], positive: bool = True) -> list[Conj]:
        """``node`` (negated unless ``positive``) as a disjunction of conjunctions."""
        if node.is_bool_constant():
            return _TRUE if node.bool_constant_value() == positive else []
        if node.is_not():
            return self.dnf(node.arg(0), binding, not positive)
        if node.is_fluent_exp():
            atom = self.atom(node, binding)
            if atom[0] not in self.changed:
                return _TRUE if (atom in self.init) == positive else []
            lit = frozenset({atom})
            return [(lit, frozenset())] if positive else [(frozenset(), lit)]
        if node.is_equals():
            same = self.name(node.arg(0), binding) == self.name(node.arg(1), binding)
            return _TRUE if same == positive else []
        if node.is_implies():
            a, b = node.arg(0), node.arg(1)
            if positive:
                return self._union([self.dnf(a, binding, False), self.dnf(b, binding, True)])
            return self._product([self.dnf(a, binding, True), self.dnf(b, binding, False)])
        if node.is_and() or node.is_or():
            parts = (self.dnf(arg, binding, positive) for arg in node.args)
            conjunctive = node.is_and() == positive
            return self._product(parts) if conjunctive else self._union(parts)
        if node.is_exists() or node.is_forall():
            variables = node.variables()
            names = [v.name for v in variables]
            parts = (
                self.dnf(node.arg(0), {**binding, **dict(zip(names, combo, strict=True))}, positive)
                for combo in itertools.product(*(self.of_type(v.type) for v in variables))
            )
            conjunctive = node.is_forall() == positive
            return self._product(parts) if conjunctive else self._union(parts)
        raise PDDLError(f"cannot ground the condition {node}", self.task.domain_path)

    def _product(self, parts: Iterator[list[Conj]] | list[list[Conj]]) -> list[Conj]:
        out = _TRUE
        for part in parts:
            if not part:
                return []
            nxt: set[Conj] = set()
            for pos_a, neg_a in out:
                for pos_b, neg_b in part:
                    pos, neg = pos_a | pos_b, neg_a | neg_b
                    if not pos & neg:
                        nxt.add((pos, neg))
            out = _minimal(nxt)
            self._bound(out)
        return out

    def _union(self, parts: Iterator[list[Conj]] | list[list[Conj]]) -> list[Conj]:
        out: set[Conj] = set()
        for part in parts:
            out.update(part)
            if (frozenset(), frozenset()) in out:
                return _TRUE
        result = _minimal(out)
        self._bound(result)
        return result

    def _bound(self, conjs: list[Conj]) -> None:
        if len(conjs) > MAX_DISJUNCTS:
            raise PDDLError(
                f"a condition grounds to more than {MAX_DISJUNCTS:,} alternatives",
                self.task.domain_path,
            )

    # ---------------------------------------------------------------- costs

    def number(self, node: Any, binding: dict[str, str]) -> Fraction:
        if node.is_int_constant() or node.is_real_constant():
            return Fraction(node.constant_value())
        if node.is_fluent_exp():
            atom = self.atom(node, binding)
            if atom not in self.numbers:
                raise _UndefinedCost(atom)
            return self.numbers[atom]
        args = [self.number(a, binding) for a in node.args]
        if node.is_plus():
            return sum(args, Fraction(0))
        if node.is_minus():
            return args[0] - args[1]
        if node.is_times():
            out = Fraction(1)
            for a in args:
                out *= a
            return out
        if node.is_div():
            return args[0] / args[1]
        raise PDDLError(f"cannot evaluate the action cost {node}", self.task.domain_path)


class _UndefinedCost(Exception):
    """An action cost reads a number the problem does not give (the action is inapplicable)."""


def _minimal(conjs: set[Conj]) -> list[Conj]:
    """The conjunctions no other one implies (a weaker one already covers them), sorted."""
    ordered = sorted(conjs, key=lambda c: (len(c[0]) + len(c[1]), sorted(c[0]), sorted(c[1])))
    out: list[Conj] = []
    for pos, neg in ordered:
        if not any(p <= pos and n <= neg for p, n in out):
            out.append((pos, neg))
    return out


def _conjuncts(node: Any) -> list[Any]:
    if node.is_and():
        return [c for arg in node.args for c in _conjuncts(arg)]
    return [node]


def _parameters_of(node: Any) -> set[str]:
    out: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if n.is_parameter_exp():
            out.add(n.parameter().name)
        stack.extend(n.args)
    return out


def _static(node: Any, changed: set[str]) -> bool:
    stack = [node]
    while stack:
        n = stack.pop()
        if n.is_fluent_exp() and n.fluent().name in changed:
            return False
        stack.extend(n.args)
    return True


def _bindings(
    g: _Grounder, action: Any, conjuncts: list[Any], budget: GroundingBudget
) -> Iterator[dict[str, str]]:
    """The parameter bindings of ``action`` whose static conjuncts hold, by backtracking."""
    params = list(action.parameters)
    names = [p.name for p in params]
    domains = []
    for p in params:
        objects = g.of_type(p.type)
        allowed = g.task.either.get((action.name.lower(), p.name.lower()))
        if allowed is not None:
            kinds = [g.problem.user_type(t) for t in allowed]
            objects = [
                o for o in objects if any(g.problem.object(o).type.is_subtype(k) for k in kinds)
            ]
        domains.append(objects)
    # each static conjunct is tested as soon as its parameters are bound
    tests: list[list[Any]] = [[] for _ in range(len(params) + 1)]
    for c in conjuncts:
        if _static(c, g.changed):
            used = _parameters_of(c)
            depth = max((names.index(n) + 1 for n in used), default=0)
            tests[depth].append(c)
    binding: dict[str, str] = {}

    def ok(depth: int) -> bool:
        return all(g.dnf(c, binding) for c in tests[depth])

    def walk(depth: int) -> Iterator[dict[str, str]]:
        if depth == len(params):
            yield dict(binding)
            return
        for obj in domains[depth]:
            binding[names[depth]] = obj
            budget.tick()
            if ok(depth + 1):
                yield from walk(depth + 1)
        binding.pop(names[depth], None)

    if ok(0):
        yield from walk(0)


def ground_adl(
    task: PddlTask, roles: Roles | None, budget: GroundingBudget | None = None
) -> StripsTask:
    """Ground a task read by unified-planning into bitmask operators (see the module).

    Args:
        task: the task (``task.fast`` is ``None``: unified-planning read it).
        roles: the domain's roles; ``None``: steps are the grounded actions.
        budget: the time limit and progress report (default: the default time limit).

    Returns:
        The grounded :class:`~glide_plan.pddl.operators.StripsTask`: facts are the atoms
        some action changes, operators sorted by name (the disjuncts of one ground
        action together), the goal with its negative and disjunctive parts in
        ``goal_any``.

    Raises:
        PDDLError: a condition that grounds to too many alternatives, or an action
            cost that cannot be evaluated.
        UnsolvableError: grounding passed the time limit.
    """
    budget = GroundingBudget(path=task.problem_path) if budget is None else budget
    g = _Grounder(task)
    costs = None
    for metric in g.problem.quality_metrics:
        if type(metric).__name__ == "MinimizeActionCosts":
            costs = metric
    raw: list[tuple[str, Conj, list[tuple[list[Conj], Conj]], float | None]] = []
    for action in g.problem.actions:
        conjuncts = [c for pre in action.preconditions for c in _conjuncts(pre)]
        dynamic = [c for c in conjuncts if not _static(c, g.changed)]
        for binding in _bindings(g, action, conjuncts, budget):
            pre = g._product(g.dnf(c, binding) for c in dynamic)
            if not pre:
                continue
            name = f"({' '.join([action.name, *(binding[p.name] for p in action.parameters)])})"
            effects: list[tuple[list[Conj], Conj]] = []
            for effect in action.effects:
                variables = list(effect.forall)
                combos = itertools.product(*(g.of_type(v.type) for v in variables))
                for combo in combos:
                    budget.tick(len(raw), len(raw))
                    b = {**binding, **dict(zip((v.name for v in variables), combo, strict=True))}
                    cond = g.dnf(effect.condition, b)
                    if not cond:
                        continue
                    atom = frozenset({g.atom(effect.fluent, b)})
                    none: frozenset[Atom] = frozenset()
                    adds = effect.value.bool_constant_value()
                    change = (atom, none) if adds else (none, atom)
                    effects.append((cond, change))
            cost = None
            if costs is not None:
                expr = costs.get_action_cost(action)
                try:
                    cost = float(g.number(expr, binding)) if expr is not None else 0.0
                except _UndefinedCost:
                    continue  # inapplicable under PDDL 2.1's semantics (see the module)
            for alternative in pre:
                raw.append((name, alternative, effects, cost))
    goal = g._product(g.dnf(c, {}) for goal in g.problem.goals for c in _conjuncts(goal))
    operators: list[Operator] = []
    for name, (pos, neg), effects, cost in sorted(raw, key=lambda r: r[0]):
        add = delete = 0
        always_add: list[str] = []
        always_delete: list[str] = []
        conditional: list[CondEffect] = []
        for cond, (adds, dels) in effects:
            if cond == _TRUE:
                add |= g.mask(adds)
                delete |= g.mask(dels)
                always_add += [_fact(a) for a in adds]
                always_delete += [_fact(a) for a in dels]
            else:
                conditional += [
                    CondEffect(g.mask(p), g.mask(n), g.mask(adds), g.mask(dels)) for p, n in cond
                ]
        operators.append(
            Operator(
                name=name,
                pre=g.mask(pos),
                add=add,
                delete=delete & ~add,
                step=step_of(name, roles, [_fact(a) for a in pos], always_add, always_delete),
                neg=g.mask(neg),
                effects=tuple(conditional),
                cost=cost,
            )
        )
    goal_pos = [g.mask(p) for p, _ in goal]
    goal_neg = [g.mask(n) for _, n in goal]
    common = 0
    if goal_pos:
        common = goal_pos[0]
        for m in goal_pos[1:]:
            common &= m
    simple = len(goal) == 1 and not goal_neg[0]
    goal_any = () if simple else tuple(zip(goal_pos, goal_neg, strict=True))
    if not goal:  # the goal is false in every state: a fact that must hold and not hold
        never = g.bit(("false", ()))
        goal_any = ((never, never),)
    facts = [""] * len(g.index)
    for fact_atom, i in g.index.items():
        facts[i] = _fact(fact_atom)
    initial = 0
    for init_atom in g.init:
        if init_atom in g.index:
            initial |= 1 << g.index[init_atom]
    logger.info(
        "grounded %d facts, %d operators (unified-planning's reading)", len(facts), len(operators)
    )
    return StripsTask(tuple(facts), initial, common, tuple(operators), goal_any)


def _fact(atom: Atom) -> str:
    return f"({' '.join([atom[0], *atom[1]])})"
