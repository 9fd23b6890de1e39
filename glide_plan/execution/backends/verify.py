"""Checks of a simulated execution: which objects stand in a column on each placed location."""

from __future__ import annotations

import numpy as np

from glide_plan.execution.targets import TargetPlan


def stacks_of(
    plan: TargetPlan, final: dict[str, tuple[float, float, float]], sizes: dict[str, float]
) -> dict[str, list[str]]:
    """The column of objects standing on each placed location, bottom to top.

    The bottom is the object on the table nearest the location's target; each next
    object stands on the one below (centre within 40% of a size, one size higher).
    """
    stacks: dict[str, list[str]] = {}
    for t in plan.targets:
        if t.kind != "place" or t.support is not None or t.location in stacks:
            continue
        base = np.array([t.pose.pose.position.x, t.pose.pose.position.y])
        on_table = [
            n
            for n, p in final.items()
            if abs(p[2] - sizes.get(n, 0.065) / 2) < 0.01
            and np.hypot(p[0] - base[0], p[1] - base[1]) < sizes.get(n, 0.065)
        ]
        if not on_table:
            stacks[t.location] = []
            continue
        column = [
            min(on_table, key=lambda n: np.hypot(final[n][0] - base[0], final[n][1] - base[1]))
        ]
        while True:
            top = final[column[-1]]
            size = sizes.get(column[-1], 0.065)
            above = [
                n
                for n, p in final.items()
                if n not in column
                and np.hypot(p[0] - top[0], p[1] - top[1]) < 0.4 * size
                and abs(p[2] - top[2] - size) < 0.01
            ]
            if not above:
                break
            column.append(above[0])
        stacks[t.location] = column
    return stacks


def stacks_as_planned(plan: TargetPlan, stacks: dict[str, list[str]]) -> bool:
    """Whether every placed location holds the objects the plan left there, in order.

    An object the plan places and later picks up again (a swap through a free place)
    is no longer expected where it was put; a location the plan emptied must be empty.
    """
    planned: dict[str, list[str]] = {}
    for t in plan.targets:
        if t.kind == "place":
            planned.setdefault(t.location, []).append(t.object)
        else:
            for objs in planned.values():
                if t.object in objs:
                    objs.remove(t.object)
    return all(stacks.get(loc, []) == objs for loc, objs in planned.items())
