"""Write the bundled problem files of ``domains/tower`` and ``domains/sort``.

Run from the repository root: ``python tools/make_problems.py``. The files are
committed; this script documents how they were made and regenerates them.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

COLOURS = ("blue", "red", "green", "yellow")
TOWER_5 = ("blue", "red", "green", "yellow", "blue")


def cube_names(colours: tuple[str, ...]) -> list[str]:
    """Names ``<colour>-<k>`` numbering repeated colours from 1."""
    seen: dict[str, int] = {}
    names = []
    for colour in colours:
        seen[colour] = seen.get(colour, 0) + 1
        names.append(f"{colour}-{seen[colour]}")
    return names


def tower_problem(name: str, colours: tuple[str, ...], ordered: bool) -> str:
    cubes = cube_names(colours)
    init = ["(hand-empty)", "(empty building-area)"]
    init += [f"(on-table {c} table)" for c in cubes]
    if ordered:
        goal = [f"(on-area {cubes[0]} building-area)"]
        goal += [f"(on {upper} {lower})" for lower, upper in itertools.pairwise(cubes)]
        what = "bottom to top: " + ", ".join(cubes)
    else:
        goal = [f"(in-tower {c})" for c in cubes]
        what = "any order"
    return (
        f"; {len(cubes)} cubes stacked on the building area, {what}.\n"
        f"(define (problem {name})\n"
        "  (:domain tower)\n"
        f"  (:objects {' '.join(cubes)} - cube table - surface building-area - area)\n"
        "  (:init\n    " + "\n    ".join(init) + ")\n"
        "  (:goal (and\n    " + "\n    ".join(goal) + ")))\n"
    )


def sort_problem(n: int) -> str:
    colours = tuple(COLOURS[i % len(COLOURS)] for i in range(n))
    cubes = cube_names(colours)
    used = sorted(set(colours), key=COLOURS.index)
    init = ["(hand-empty)"]
    init += [f"(on-table {c} table)" for c in cubes]
    init += [f"(cube-colour {c} {k})" for c, k in zip(cubes, colours, strict=False)]
    init += [f"(bin-colour {k}-bin {k})" for k in used]
    goal = [f"(in {c} {k}-bin)" for c, k in zip(cubes, colours, strict=False)]
    return (
        f"; {n} colour cubes, each into the bin of its colour, in any order.\n"
        f"(define (problem sort-{n})\n"
        "  (:domain sort)\n"
        f"  (:objects {' '.join(cubes)} - cube table - surface\n"
        f"            {' '.join(k + '-bin' for k in used)} - bin {' '.join(used)} - colour)\n"
        "  (:init\n    " + "\n    ".join(init) + ")\n"
        "  (:goal (and\n    " + "\n    ".join(goal) + ")))\n"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--domains",
        type=Path,
        default=Path(__file__).resolve().parent.parent / "domains",
        help="the domains folder to write into (default: the repository's)",
    )
    root = parser.parse_args().domains
    tower = root / "tower" / "problems"
    tower.mkdir(parents=True, exist_ok=True)
    (tower / "tower-5.pddl").write_text(tower_problem("tower-5", TOWER_5, True))
    for n in range(3, 11):
        colours = tuple(COLOURS[i % len(COLOURS)] for i in range(n))
        if n != 5:
            (tower / f"tower-{n}.pddl").write_text(tower_problem(f"tower-{n}", colours, True))
        (tower / f"tower-free-{n}.pddl").write_text(
            tower_problem(f"tower-free-{n}", colours, False)
        )
    sort = root / "sort" / "problems"
    sort.mkdir(parents=True, exist_ok=True)
    for n in range(2, 13):
        (sort / f"sort-{n}.pddl").write_text(sort_problem(n))


if __name__ == "__main__":
    main()
