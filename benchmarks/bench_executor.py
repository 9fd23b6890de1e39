"""Executor benchmark: towers built by the simulated Panda from grounded plans, before/after.

Run: ``python benchmarks/bench_executor.py [--layouts 30] [--seed0 2000] [--baseline REV]``
(needs ``pip install -e '.[sim]'``).

For each seeded layout: ``glide simulate`` a tower-5 demonstration (objects kept 0.25 m
from the robot's base at the table centre), ground it with ``exact`` and turn the
grounded plan into targets (all with this checkout). The bundled examples
(``examples/tower-5``, ``examples/sort-6``) are grounded the same way. Then the same
targets and scenes are executed in pybullet by two executors, each in its own process:
*before*, the executor of git revision ``--baseline`` (extracted with ``git archive``),
and *after*, this checkout's. Each runs with the camera refinement (instance learning
at the grounded location, re-detection before each pick) and on the grounded positions
alone. A tower counts when every step succeeded and the column on the building area
holds the cubes in the plan's order. Times are CPU seconds of the executing process.

The default seeds start at 2000: layouts 0-29 and 1000-1029 are the ones the
executor's failures were diagnosed on, so these are fresh.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import extract_tree, table

ROOT = Path(__file__).resolve().parent.parent

#: The pybullet executor without the sensed place (creep down until the support takes the
#: weight, open slowly), the slow-closing pick and IK inside the Panda's joint limits.
BASELINE = "0d5dad1"
EXAMPLES = ("tower-5", "sort-6")
MODES = {"refined": True, "grounded only": False}
#: The folders of a revision the executor needs.
PACKAGES = ("glide_plan", "grounding", "perception")


def _prepare(folder: Path, layouts: list[int]) -> list[dict[str, Any]]:
    """Ground every layout and example with this checkout; write targets and scenes."""
    sys.path.insert(0, str(ROOT))
    from glide_plan.execution.targets import make_targets, parse_table_pose, sizes_of
    from glide_plan.jobs.demo_jobs import simulate_demo
    from glide_plan.jobs.ground_demo import ground
    from glide_plan.task.loading import load_task
    from grounding.demos.demo_folder import read_truth
    from grounding.demos.simulator import SimConfig
    from perception.geometry.table import CircleTable

    jobs: list[dict[str, Any]] = []
    tower = load_task(
        ROOT / "domains" / "tower" / "domain.pddl",
        ROOT / "domains" / "tower" / "problems" / "tower-5.pddl",
    )
    for seed in layouts:
        demo = folder / f"layout-{seed}"
        simulate_demo(tower, demo, SimConfig(keep_out_m=0.25), seed)
        model = ground(tower, demo / "fixations.csv", CircleTable(0.6)).model
        targets = make_targets(model, parse_table_pose(None), sizes_of(model))
        (demo / "targets.json").write_text(targets.model_dump_json())
        jobs.append({"name": f"layout {seed}", "kind": "layout", "folder": str(demo)})
    for name in EXAMPLES:
        example = ROOT / "examples" / name
        truth = read_truth(example / "truth.json")
        task = load_task((example / truth.domain).resolve(), (example / truth.problem).resolve())
        model = ground(task, example / "fixations.csv", CircleTable(0.6)).model
        targets = make_targets(model, parse_table_pose(None), sizes_of(model))
        out = folder / f"example-{name}"
        out.mkdir()
        (out / "targets.json").write_text(targets.model_dump_json())
        (out / "scene.json").write_text((example / "scene.json").read_text())
        jobs.append({"name": name, "kind": "example", "folder": str(out)})
    return jobs


def _run_worker(root: Path, jobs: list[dict[str, Any]], modes: list[str]) -> list[dict[str, Any]]:
    """Execute every job with the executor found under ``root``, in a new process."""
    spec = json.dumps({"root": str(root), "jobs": jobs, "modes": modes})
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--worker"],
        input=spec,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        sys.exit(f"executor worker under {root} failed:\n{proc.stderr[-3000:]}")
    used = next((line for line in proc.stderr.splitlines() if line.startswith("executor: ")), "")
    if not used.startswith(f"executor: {root}"):
        sys.exit(f"the worker for {root} ran another executor ({used})")
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


def _worker() -> None:
    """Read a job list on stdin, execute each, print one JSON line per run."""
    spec = json.loads(sys.stdin.read())
    sys.path.insert(0, spec["root"])
    import glide_plan.execution.backends.pybullet_sim as executor
    from glide_plan.execution.backends import get_backend
    from glide_plan.execution.targets import TargetPlan
    from grounding.demos.demo_folder import read_scene

    pybullet = get_backend("pybullet")
    print(f"executor: {executor.__file__}", file=sys.stderr)
    for job in spec["jobs"]:
        folder = Path(job["folder"])
        plan = TargetPlan.model_validate_json((folder / "targets.json").read_text())
        scene = read_scene(folder / "scene.json")
        for mode in spec["modes"]:
            start = time.process_time()
            report = pybullet(plan, scene, {"refine": MODES[mode]})
            cpu_s = time.process_time() - start
            failed = next(
                (
                    f"step {o.step} {o.kind} {o.object}: {o.message}"
                    for o in report.steps
                    if not o.success
                ),
                "",
            )
            print(
                json.dumps(
                    {
                        "name": job["name"],
                        "kind": job["kind"],
                        "mode": mode,
                        "success": bool(report.success),
                        "message": report.message,
                        "steps_ok": sum(bool(o.success) for o in report.steps),
                        "steps": len(report.steps),
                        "failed": failed,
                        "cpu_s": cpu_s,
                        "sim_s": report.sim_s,
                    }
                ),
                flush=True,
            )


def main() -> None:
    if "--worker" in sys.argv:
        _worker()
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=30)
    parser.add_argument("--seed0", type=int, default=2000, help="first layout seed")
    parser.add_argument(
        "--baseline", default=BASELINE, help="git revision of the 'before' executor"
    )
    parser.add_argument("--no-baseline", action="store_true", help="run this checkout only")
    parser.add_argument(
        "--repo", type=Path, default=ROOT, help="git repository holding --baseline (default: here)"
    )
    parser.add_argument(
        "--modes", default="refined,grounded only", help="comma list of: refined, grounded only"
    )
    args = parser.parse_args()
    modes = [m.strip() for m in args.modes.split(",")]
    layouts = list(range(args.seed0, args.seed0 + args.layouts))
    with tempfile.TemporaryDirectory() as tmp:
        jobs = _prepare(Path(tmp), layouts)
        versions = {"after": ROOT}
        if not args.no_baseline:
            before = extract_tree(args.baseline, Path(tmp) / "baseline", args.repo, PACKAGES)
            versions = {"before": before, **versions}
        runs = {version: _run_worker(root, jobs, modes) for version, root in versions.items()}
    for version, results in runs.items():
        for r in results:
            if not r["success"]:
                print(version, r["mode"], r["name"], r["message"], r["failed"], file=sys.stderr)
    rows = []
    for version, results in runs.items():
        for mode in modes:
            towers = [r for r in results if r["kind"] == "layout" and r["mode"] == mode]
            built = sum(r["success"] for r in towers)
            steps = sum(r["steps"] for r in towers)
            rows.append(
                [
                    version,
                    mode,
                    f"{built}/{len(towers)}",
                    f"{built / len(towers):.0%}",
                    f"{statistics.median(r['cpu_s'] for r in towers):.2f}",
                    f"{1000 * sum(r['cpu_s'] for r in towers) / steps:.0f}",
                    f"{sum(r['sim_s'] for r in towers) / steps:.2f}",
                ]
            )
    label = "" if args.no_baseline else f" (before: {args.baseline}; after: this checkout)"
    print(
        f"tower-5 built by a simulated Panda from grounded plans, {args.layouts} seeded layouts "
        f"(seeds {layouts[0]}-{layouts[-1]}){label}"
    )
    print(
        table(
            rows,
            [
                "executor",
                "picks from",
                "towers built",
                "rate",
                "median CPU s per tower",
                "CPU ms per step",
                "sim s per step",
            ],
        )
    )
    rows = []
    for version, results in runs.items():
        for r in results:
            if r["kind"] == "example":
                rows.append(
                    [
                        r["name"],
                        version,
                        r["mode"],
                        f"{r['steps_ok']}/{r['steps']}",
                        "yes" if r["success"] else "no",
                        f"{1000 * r['cpu_s'] / r['steps']:.0f}",
                    ]
                )
    print("\nbundled examples (grounded by this checkout)")
    print(
        table(rows, ["example", "executor", "picks from", "steps ok", "built", "CPU ms per step"])
    )


if __name__ == "__main__":
    main()
