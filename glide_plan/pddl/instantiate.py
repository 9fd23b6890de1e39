"""Ground a STRIPS task by relaxed reachability: only the actions some state can apply.

Enumerating every tuple of objects of an action's parameter types, as pyperplan's
grounder does, costs the product of the type sizes (pipesworld: millions of tuples
for a hundred operators). Here, as in Fast Downward's translator, the grounder grows
the set of atoms reachable when delete effects are ignored, starting from the initial
state: each newly reached atom is joined with the atoms already reached that match
the other preconditions of each action that uses its predicate, and each ground
action found adds its add effects to the set. An action whose preconditions are
never all reached can apply in no reachable state, so it is in no plan and the plan
set is the same; the fixpoint costs the atoms and the actions reached, not the
tuples of objects.

Static predicates (no action adds or deletes them) are decided while grounding, and
left out of the operators' preconditions and of the facts, as pyperplan leaves them.
"""

from __future__ import annotations

import itertools
import logging
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from glide_plan.pddl.ground_budget import GroundingBudget

logger = logging.getLogger(__name__)

#: A ground atom: predicate and arguments.
Atom = tuple[str, tuple[str, ...]]
#: An argument of a schema's atom: a parameter (its index) or a constant (its name).
_Arg = int | str


@dataclass(frozen=True)
class GroundAction:
    """One ground action: its name and its atoms as fact strings ``(pred a b)``.

    Attributes:
        name: ``(action a b)``.
        pre: precondition facts (static ones left out).
        add: facts it adds (those it requires already left out).
        delete: facts it deletes (those it adds left out).
    """

    name: str
    pre: frozenset[str]
    add: frozenset[str]
    delete: frozenset[str]


@dataclass(frozen=True)
class GroundStrips:
    """A STRIPS task grounded by :func:`ground_reachable`.

    Attributes:
        facts: the facts (atoms of non-static predicates in an action, and the goal's).
        initial: the initial facts among ``facts``.
        goal: the goal facts.
        actions: the reachable ground actions, in no particular order.
    """

    facts: frozenset[str]
    initial: frozenset[str]
    goal: frozenset[str]
    actions: tuple[GroundAction, ...]


@dataclass
class _Schema:
    """An action schema: parameters' objects and atoms over parameter indices."""

    name: str
    domains: list[frozenset[str]]
    ordered_domains: list[list[str]]
    pre: list[tuple[str, tuple[_Arg, ...]]]
    add: list[tuple[str, tuple[_Arg, ...]]]
    delete: list[tuple[str, tuple[_Arg, ...]]]
    free: list[int]  # parameters no precondition mentions
    seen: set[tuple[str, ...]]


def _fact(pred: str, args: tuple[str, ...]) -> str:
    return f"({' '.join((pred, *args))})" if args else f"({pred})"


def _type_map(objects: dict[str, Any]) -> dict[str, list[str]]:
    """Objects by type name, each also under its ancestors (sorted, for a fixed order)."""
    out: dict[str, set[str]] = {}
    for name, kind in objects.items():
        t = kind
        hops = 0
        while t is not None and hops < 1000:
            out.setdefault(str(t.name), set()).add(name)
            parent = t.parent
            t = parent if not isinstance(parent, str) else None
            hops += 1
    return {k: sorted(v) for k, v in out.items()}


def _schemas(domain: Any, objects: dict[str, Any]) -> list[_Schema]:
    by_type = _type_map(objects)
    out = []
    for action in domain.actions.values():
        names = [p for p, _ in action.signature]
        index = {p: i for i, p in enumerate(names)}
        ordered: list[list[str]] = []
        for _, types in action.signature:
            objs: set[str] = set()
            for t in types:
                objs.update(by_type.get(str(t.name), ()))
            ordered.append(sorted(objs))

        def atoms(group: Any, index: dict[str, int] = index) -> list[tuple[str, tuple[_Arg, ...]]]:
            return [
                (a.name, tuple(index.get(arg, arg) for arg, _ in a.signature))
                for a in sorted(group, key=lambda a: (a.name, [s for s, _ in a.signature]))
            ]

        pre = atoms(action.precondition)
        bound = {arg for _, args in pre for arg in args if isinstance(arg, int)}
        out.append(
            _Schema(
                name=action.name,
                domains=[frozenset(o) for o in ordered],
                ordered_domains=ordered,
                pre=pre,
                add=atoms(action.effect.addlist),
                delete=atoms(action.effect.dellist),
                free=[i for i in range(len(names)) if i not in bound],
                seen=set(),
            )
        )
    return out


class _Reached:
    """The atoms reached so far, indexed by predicate and by (predicate, position, object)."""

    def __init__(self) -> None:
        self.atoms: set[Atom] = set()
        self.by_pred: dict[str, list[tuple[str, ...]]] = {}
        self.by_arg: dict[tuple[str, int, str], list[tuple[str, ...]]] = {}

    def add(self, atom: Atom) -> bool:
        if atom in self.atoms:
            return False
        self.atoms.add(atom)
        pred, args = atom
        self.by_pred.setdefault(pred, []).append(args)
        for i, obj in enumerate(args):
            self.by_arg.setdefault((pred, i, obj), []).append(args)
        return True


def _join(
    schema: _Schema,
    order: list[int],
    binding: list[str | None],
    reached: _Reached,
    budget: GroundingBudget,
    progress: tuple[int, int],
) -> Iterator[None]:
    """Extend ``binding`` over the preconditions ``order`` by the atoms reached (in place)."""
    if not order:
        yield None
        return
    pred, args = schema.pre[order[0]]
    rest = order[1:]
    key = None
    for pos, arg in enumerate(args):
        value = arg if isinstance(arg, str) else binding[arg]
        if value is not None:
            key = (pred, pos, value)
            break
    candidates = reached.by_arg.get(key, ()) if key is not None else reached.by_pred.get(pred, ())
    budget.tick(progress[0], progress[1], units=1 + len(candidates) // 8)
    for cand in candidates:
        newly: list[int] = []
        ok = True
        for arg, obj in zip(args, cand, strict=True):
            if isinstance(arg, str):
                if arg != obj:
                    ok = False
                    break
                continue
            have = binding[arg]
            if have is None:
                if obj not in schema.domains[arg]:
                    ok = False
                    break
                binding[arg] = obj
                newly.append(arg)
            elif have != obj:
                ok = False
                break
        if ok:
            yield from _join(schema, rest, binding, reached, budget, progress)
        for arg in newly:
            binding[arg] = None


def _join_order(schema: _Schema, first: int) -> list[int]:
    """The other preconditions, most-bound first (each joined on a bound argument)."""
    bound = {a for a in schema.pre[first][1] if isinstance(a, int)}
    left = [i for i in range(len(schema.pre)) if i != first]
    order = []
    while left:
        best = max(left, key=lambda i: (
            sum(1 for a in schema.pre[i][1] if not isinstance(a, int) or a in bound),
            -len(schema.pre[i][1]),
        ))  # fmt: skip
        order.append(best)
        left.remove(best)
        bound.update(a for a in schema.pre[best][1] if isinstance(a, int))
    return order


def ground_reachable(domain: Any, problem: Any, budget: GroundingBudget) -> GroundStrips:
    """Ground a pyperplan domain and problem by relaxed reachability (see the module).

    Args:
        domain: a ``pyperplan.pddl.pddl.Domain``.
        problem: a ``pyperplan.pddl.pddl.Problem`` of it.
        budget: the time limit and progress report.

    Returns:
        The :class:`GroundStrips` task.

    Raises:
        UnsolvableError: grounding passed the time limit.
    """
    objects = {**problem.objects, **getattr(domain, "constants", {})}
    schemas = _schemas(domain, objects)
    changed = {a.name for s in domain.actions.values() for a in s.effect.addlist}
    changed |= {a.name for s in domain.actions.values() for a in s.effect.dellist}
    users: dict[str, list[tuple[_Schema, int, list[int]]]] = {}
    for schema in schemas:
        for i, (pred, _) in enumerate(schema.pre):
            users.setdefault(pred, []).append((schema, i, _join_order(schema, i)))

    reached = _Reached()
    queue: deque[Atom] = deque()
    init_atoms = [(a.name, tuple(n for n, _ in a.signature)) for a in problem.initial_state]
    for atom in init_atoms:
        if reached.add(atom):
            queue.append(atom)
    found: list[tuple[_Schema, tuple[str, ...]]] = []
    done = 0

    def instantiate(schema: _Schema, binding: list[str | None]) -> None:
        free = schema.free
        choices = itertools.product(*(schema.ordered_domains[i] for i in free)) if free else [()]
        for combo in choices:
            for i, obj in zip(free, combo, strict=True):
                binding[i] = obj
            args = tuple(b for b in binding if b is not None)
            if len(args) != len(binding) or args in schema.seen:
                continue
            schema.seen.add(args)
            found.append((schema, args))
            for pred, atom_args in schema.add:
                atom = (pred, tuple(args[a] if isinstance(a, int) else a for a in atom_args))
                if reached.add(atom):
                    queue.append(atom)
            budget.tick(done, done + len(queue))
        for i in free:
            binding[i] = None

    for schema in schemas:  # actions without preconditions apply from the start
        if not schema.pre:
            instantiate(schema, [None] * len(schema.domains))
    while queue:
        pred, args = queue.popleft()
        done += 1
        for schema, first, order in users.get(pred, ()):
            binding: list[str | None] = [None] * len(schema.domains)
            ok = True
            for arg, obj in zip(schema.pre[first][1], args, strict=True):
                if isinstance(arg, str):
                    ok = arg == obj
                elif binding[arg] is None:
                    ok = obj in schema.domains[arg]
                    binding[arg] = obj
                else:
                    ok = binding[arg] == obj
                if not ok:
                    break
            if not ok:
                continue
            for _ in _join(schema, order, binding, reached, budget, (done, done + len(queue))):
                instantiate(schema, binding)
        budget.tick(done, done + len(queue))
    budget.check(done, done)

    def ground(atoms: list[tuple[str, tuple[_Arg, ...]]], args: tuple[str, ...]) -> set[str]:
        return {
            _fact(p, tuple(args[a] if isinstance(a, int) else a for a in atom_args))
            for p, atom_args in atoms
        }

    actions = []
    facts: set[str] = set()
    for schema, args in found:
        pre = ground([a for a in schema.pre if a[0] in changed], args)
        add = ground(schema.add, args)
        delete = ground(schema.delete, args) - add
        add -= pre
        facts |= pre | add | delete
        name = _fact(schema.name, args)
        actions.append(GroundAction(name, frozenset(pre), frozenset(add), frozenset(delete)))
    goal = frozenset(_fact(a.name, tuple(n for n, _ in a.signature)) for a in problem.goal)
    facts |= goal
    initial = frozenset(f for f in (_fact(p, a) for p, a in init_atoms) if f in facts)
    logger.info(
        "grounded by reachability: %d atoms reached, %d actions", len(reached.atoms), len(actions)
    )
    return GroundStrips(frozenset(facts), initial, goal, tuple(actions))
