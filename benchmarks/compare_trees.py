"""Do two source trees ground the same inputs to the same files? (speed work's check)

Run: ``python benchmarks/compare_trees.py OTHER_TREE [--long]``, where ``OTHER_TREE`` is
another checkout of the repository (for example ``git worktree add /tmp/main main``,
or ``git archive main | tar -x -C /tmp/main``). Each case runs ``glide ground`` in a
fresh process once with this tree's packages and once with the other tree's
(``PYTHONPATH``), on the same inputs, and compares the two grounded files value by
value: identical, equal within 1e-9 (relative; floating-point rounding of the
evidence and of posterior weights), or different (any string, integer, length or
larger difference; listed).

Cases: the tower-5 and sort-6 examples with the MAP and the posterior estimate and
with the paper's model; with ``--long``, bench_long's tower-5 recordings at T =
100,000 and 500,000 (true 60 Hz, the dense 11 s one, the dense one with the paper
model).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

#: Fields naming files (they differ between trees and temporary folders).
_PATHS = {"source", "domain", "problem", "roles", "geometry", "params"}


def _differences(a: Any, b: Any, where: str, out: list[tuple[bool, str]]) -> None:
    """Append ``(within_tolerance, description)`` for every value that differs."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            out.append((False, f"{where}: keys {sorted(set(a) ^ set(b))}"))
            return
        for key in a:
            if not (key in _PATHS and where in ("", ".task", ".fixations")):
                _differences(a[key], b[key], f"{where}.{key}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((False, f"{where}: {len(a)} items against {len(b)}"))
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _differences(x, y, f"{where}[{i}]", out)
    elif isinstance(a, float) and isinstance(b, float):
        if a != b and not (math.isnan(a) and math.isnan(b)):
            close = math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
            out.append((close, f"{where}: {a!r} against {b!r}"))
    elif a != b:
        out.append((False, f"{where}: {a!r} against {b!r}"))


def _ground(tree: Path, args: list[str], out: Path) -> Any:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "glide_plan", "ground", *args, "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=tree, env=env)
    if done.returncode != 0:
        raise SystemExit(f"{tree}: glide ground {' '.join(args)} failed: {done.stderr[-400:]}")
    return json.loads(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("other", type=Path, help="the other source tree")
    parser.add_argument("--long", action="store_true", help="bench_long's long recordings too")
    args = parser.parse_args()
    other = args.other.resolve()
    if not (other / "glide_plan").is_dir():
        raise SystemExit(f"{other} is not a source tree of this repository (no glide_plan/)")
    tower = ["--domain", str(ROOT / "domains/tower/domain.pddl")]
    tower += ["--problem", str(ROOT / "domains/tower/problems/tower-5.pddl")]
    sort6 = ["--domain", str(ROOT / "domains/sort/domain.pddl")]
    sort6 += ["--problem", str(ROOT / "domains/sort/problems/sort-6.pddl")]
    table = ["--table-radius", "0.6"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        from grounding.model.params import PAPER

        paper = folder / "paper.json"
        paper.write_text(PAPER.model_dump_json())
        tower_csv = str(ROOT / "examples/tower-5/fixations.csv")
        sort_csv = str(ROOT / "examples/sort-6/fixations.csv")
        cases = [
            ("tower-5 example", [tower_csv, *tower, *table]),
            ("tower-5, posterior", [tower_csv, *tower, *table, "--estimate", "posterior"]),
            ("tower-5, paper model", [tower_csv, *tower, *table, "--params", str(paper)]),
            ("sort-6 example", [sort_csv, *sort6, *table]),
            ("sort-6, posterior", [sort_csv, *sort6, *table, "--estimate", "posterior"]),
        ]
        if args.long:
            from bench_long import write_recording

            for n in (100_000, 500_000):
                slow, dense = folder / f"slow{n}.csv", folder / f"dense{n}.csv"
                write_recording(slow, n, 60.0)
                write_recording(dense, n, None)
                cases += [
                    (f"60 Hz, T = {n:,}", [str(slow), *tower, *table]),
                    (f"dense, T = {n:,}", [str(dense), *tower, *table]),
                    (
                        f"dense, paper, T = {n:,}",
                        [str(dense), *tower, *table, "--params", str(paper)],
                    ),
                ]
            slow = folder / "slow100000.csv"
            posterior = [str(slow), *tower, *table, "--estimate", "posterior"]
            cases.append(("60 Hz, T = 100,000, posterior", posterior))
        different = 0
        for name, case in cases:
            mine = _ground(ROOT, case, folder / "mine.json")
            theirs = _ground(other, case, folder / "theirs.json")
            found: list[tuple[bool, str]] = []
            _differences(theirs, mine, "", found)
            hard = [d for close, d in found if not close]
            verdict = "identical" if not found else "DIFFERENT" if hard else "equal within 1e-9"
            different += bool(hard)
            print(f"{name:32s} {verdict} ({len(found) - len(hard)} values differ below 1e-9)")
            for line in (hard or [d for _, d in found])[:5]:
                print(f"    {line}")
    print(f"\n{len(cases) - different} of {len(cases)} cases equal (this tree against {other})")


if __name__ == "__main__":
    main()
