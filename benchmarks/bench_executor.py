"""Executor benchmark: tasks carried out by the simulated Panda from grounded plans, per backend.

Run: ``python benchmarks/bench_executor.py [--layouts 30] [--seed0 2000]
[--tasks tower-5,sort-6,tableware-2] [--backends pybullet,mujoco] [--robot centre]
[--baseline REV]`` (needs ``pip install -e '.[sim]'``).

For each task and seeded layout: ``glide simulate`` a demonstration (objects kept
0.25 m from the robot's base axis; with ``--robot centre``, the default, the robot stands
at the table's centre, so every object lies 0.25-0.6 m from it, as in the held-out
layouts; ``--robot edge`` puts it at the table's edge), ground it with ``exact`` and turn
the grounded plan into targets (all with this checkout). The bundled examples
(``examples/tower-5``, ``examples/sort-6``, ``examples/tableware-2``) are grounded the
same way. Then the same targets and scenes are executed by every backend, each backend
in its own processes (``--workers`` per backend, all running at the same time):

* ``tower-5``: five cubes stacked in the plan's order;
* ``sort-6``: six cubes into four 12 cm bins of their colour (two bins take two each),
  with two searching glances and two distractor cubes, as the bundled example;
* ``tableware-2``: two saucers (plates 7 cm across, 2.5 cm thick) onto two mats, a cup
  (a cylinder 6 cm across, 8 cm high) onto each saucer: shapes by PDDL type from the
  task's ``geometry.toml``.

``--baseline REV`` also runs the pybullet executor of git revision REV (extracted with
``git archive``). A task counts as completed when every step succeeded and the world at
the end holds every object where the plan needs it. Steps that failed are counted by
the check that failed (``grasp``, ``lift``, ``support``, ``height``, ``tilt``...: the
words before the colon of the step's message). CPU is the executing process's CPU time
per step (``time.process_time``), its median over the layouts; the ratio is to the
pybullet backend's median on the same task, measured in the same run.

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
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from common import extract_tree, table

ROOT = Path(__file__).resolve().parent.parent

TASKS = ("tower-5", "sort-6", "tableware-2")
EXAMPLES = ("tower-5", "sort-6", "tableware-2")
MODES = {"refined": True, "grounded only": False}
BACKENDS = ("pybullet", "mujoco")
#: The folders of a revision the executor needs.
PACKAGES = ("glide_plan", "grounding", "perception")


def _problem(task: str) -> tuple[str, str]:
    """The domain folder and problem file of a task."""
    return task.rsplit("-", 1)[0], f"{task}.pddl"


def _shifted(targets: Any, shift_m: float, seed: int) -> Any:
    """The targets with every position moved ``shift_m`` on the table plane, one seeded way."""
    import math

    import numpy as np

    angle = float(np.random.default_rng(seed).uniform(0, 2 * math.pi))
    dx, dy = shift_m * math.cos(angle), shift_m * math.sin(angle)
    moved = []
    for t in targets.targets:
        p = t.pose.pose.position
        pose = t.pose.pose.model_copy(
            update={"position": p.model_copy(update={"x": p.x + dx, "y": p.y + dy})}
        )
        moved.append(t.model_copy(update={"pose": t.pose.model_copy(update={"pose": pose})}))
    return targets.model_copy(update={"targets": moved})


def _prepare(
    folder: Path,
    tasks: list[str],
    layouts: list[int],
    robot: str,
    shift_m: float = 0.0,
    examples: bool = True,
) -> list[dict[str, Any]]:
    """Ground every layout and example with this checkout; write targets and scenes."""
    sys.path.insert(0, str(ROOT))
    from glide_plan.execution.targets import make_targets, robot_frame, sizes_of
    from glide_plan.jobs.demo_jobs import simulate_demo
    from glide_plan.jobs.ground_demo import ground
    from glide_plan.task.loading import load_task
    from grounding.demos.demo_folder import read_scene, read_truth
    from grounding.demos.simulator import SimConfig
    from perception.geometry.robot_base import RobotPose
    from perception.geometry.table import CircleTable

    pose = RobotPose.at_centre() if robot == "centre" else None
    jobs: list[dict[str, Any]] = []
    for task in tasks:
        domain, problem = _problem(task)
        loaded = load_task(
            ROOT / "domains" / domain / "domain.pddl",
            ROOT / "domains" / domain / "problems" / problem,
        )
        extra = {"glances": 2, "distractors": 2} if task == "sort-6" else {}
        for seed in layouts:
            demo = folder / f"{task}-{seed}"
            simulate_demo(loaded, demo, SimConfig(keep_out_m=0.25, robot=pose, **extra), seed)
            model = ground(loaded, demo / "fixations.csv", CircleTable(0.6)).model
            scene = read_scene(demo / "scene.json")
            world_from_table, robot_pose = robot_frame(scene)
            targets = make_targets(model, world_from_table, sizes_of(model), robot=robot_pose)
            (demo / "targets.json").write_text(targets.model_dump_json())
            jobs.append({"name": f"{task} {seed}", "task": task, "folder": str(demo)})
            if shift_m > 0:
                moved = demo / "shifted"
                moved.mkdir()
                (moved / "targets.json").write_text(
                    _shifted(targets, shift_m, seed).model_dump_json()
                )
                (moved / "scene.json").write_text((demo / "scene.json").read_text())
                jobs.append(
                    {"name": f"{task} {seed}", "task": task, "folder": str(moved), "shift": 1}
                )
    for name in EXAMPLES if examples else ():
        example = ROOT / "examples" / name
        truth = read_truth(example / "truth.json")
        loaded = load_task((example / truth.domain).resolve(), (example / truth.problem).resolve())
        model = ground(loaded, example / "fixations.csv", CircleTable(0.6)).model
        scene = read_scene(example / "scene.json")
        world_from_table, robot_pose = robot_frame(scene)
        targets = make_targets(model, world_from_table, sizes_of(model), robot=robot_pose)
        out = folder / f"example-{name}"
        out.mkdir()
        (out / "targets.json").write_text(targets.model_dump_json())
        (out / "scene.json").write_text((example / "scene.json").read_text())
        jobs.append({"name": name, "task": "example", "folder": str(out)})

    # the examples first, then layout by layout across the tasks (a run stopped early
    # has every task measured on its first layouts)
    def order(job: dict[str, Any]) -> tuple[int, int]:
        if job["task"] == "example":
            return (-1, 0)
        return (int(job["name"].rsplit(" ", 1)[1]), tasks.index(job["task"]))

    return sorted(jobs, key=order)


def _run_worker(
    root: Path, backend: str, jobs: list[dict[str, Any]], modes: list[str], log: str = ""
) -> list[dict[str, Any]]:
    """Execute every job on ``backend`` with the executor found under ``root``, in a new process.

    Each run's line is also appended to ``log`` as it finishes (if given).
    """
    spec = json.dumps(
        {"root": str(root), "backend": backend, "jobs": jobs, "modes": modes, "log": log}
    )
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--worker"],
        input=spec,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        sys.exit(f"{backend} executor worker under {root} failed:\n{proc.stderr[-3000:]}")
    used = next((line for line in proc.stderr.splitlines() if line.startswith("executor: ")), "")
    if not used.startswith(f"executor: {root}"):
        sys.exit(f"the worker for {root} ran another executor ({used})")
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


def _reason(message: str) -> str:
    """The check a failed step names: the word before its message's colon."""
    head, sep, _ = message.partition(":")
    return head if sep and " " not in head.strip() else message.split(" (")[0][:40]


def _worker() -> None:
    """Read a job list on stdin, execute each, print one JSON line per run."""
    spec = json.loads(sys.stdin.read())
    sys.path.insert(0, spec["root"])
    import glide_plan.execution.backends as backends
    from glide_plan.errors import ExecutorError
    from glide_plan.execution.targets import TargetPlan
    from grounding.demos.demo_folder import read_scene

    run = backends.get_backend(spec["backend"])
    print(f"executor: {backends.__file__}", file=sys.stderr)
    for job in spec["jobs"]:
        folder = Path(job["folder"])
        plan = TargetPlan.model_validate_json((folder / "targets.json").read_text())
        scene = read_scene(folder / "scene.json")
        for mode in spec["modes"]:
            start = time.process_time()
            try:
                report = run(plan, scene, {"refine": MODES[mode]})
            except ExecutorError as err:
                row = {"success": False, "message": f"refused: {err}", "steps": 0}
                row |= {"failed": [], "cpu_s": time.process_time() - start, "sim_s": 0.0}
            else:
                failed = [
                    {"step": o.step, "reason": _reason(o.message), "message": o.message}
                    for o in report.steps
                    if not o.success
                ]
                row = {
                    "success": bool(report.success),
                    "message": report.message,
                    "steps": len(report.steps),
                    "failed": failed,
                    "cpu_s": time.process_time() - start,
                    "sim_s": report.sim_s,
                }
            line = json.dumps({**job, "mode": mode, **row})
            print(line, flush=True)
            if spec.get("log"):
                with open(spec["log"], "a") as log:
                    log.write(line + "\n")


def _log(folder: Path | None, label: str) -> str:
    """The file a backend's runs are logged to in ``folder`` (none without a folder)."""
    if folder is None:
        return ""
    folder.mkdir(parents=True, exist_ok=True)
    return str(folder / f"{label.replace('/', '_')}.jsonl")


def _ratio(mine: list[dict[str, Any]], base: list[dict[str, Any]]) -> str:
    """Median CPU per step over median CPU per step of ``base``, on the layouts both ran."""
    common = {r["name"] for r in mine} & {r["name"] for r in base}
    if not common:
        return ""
    a = _cpu_ms_per_step([r for r in mine if r["name"] in common])
    b = _cpu_ms_per_step([r for r in base if r["name"] in common])
    return f"{a / b:.2f}"


def _cpu_ms_per_step(runs: list[dict[str, Any]]) -> float:
    per_step = [1000 * r["cpu_s"] / r["steps"] for r in runs if r["steps"]]
    return statistics.median(per_step) if per_step else float("nan")


def main() -> None:
    if "--worker" in sys.argv:
        _worker()
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=30)
    parser.add_argument("--seed0", type=int, default=2000, help="first layout seed")
    parser.add_argument("--tasks", default=",".join(TASKS), help=f"comma list of: {TASKS}")
    parser.add_argument("--backends", default=",".join(BACKENDS), help="comma list")
    parser.add_argument(
        "--robot", choices=("centre", "edge"), default="centre", help="where the robot stands"
    )
    parser.add_argument("--baseline", help="also run the pybullet executor of this git revision")
    parser.add_argument(
        "--repo", type=Path, default=ROOT, help="git repository holding --baseline (default: here)"
    )
    parser.add_argument("--modes", default="refined", help="comma list of: refined, grounded only")
    parser.add_argument(
        "--log",
        type=Path,
        help="folder to append each run's result to as it finishes (one JSONL file a backend)",
    )
    parser.add_argument(
        "--report-from",
        type=Path,
        help="print the tables from a --log folder (of a run still going or stopped) and exit",
    )
    parser.add_argument("--no-examples", action="store_true", help="the layouts only")
    parser.add_argument(
        "--workers", type=int, default=1, help="processes per backend, running at once"
    )
    parser.add_argument(
        "--shift-cm",
        type=float,
        default=0.0,
        help="also run every layout with all its targets moved this far (one seeded "
        "direction per layout) and count the outcomes that flip",
    )
    args = parser.parse_args()
    modes = [m.strip() for m in args.modes.split(",")]
    tasks = [t.strip() for t in args.tasks.split(",")]
    layouts = list(range(args.seed0, args.seed0 + args.layouts))
    if args.report_from is not None:
        runs = {}
        for f in sorted(args.report_from.glob("*.jsonl")):
            # several runs may log to one folder: each layout's first result counts
            seen: dict[tuple[str, str, str, bool], dict[str, Any]] = {}
            for line in f.read_text().splitlines():
                r = json.loads(line)
                seen.setdefault((r["task"], r["name"], r["mode"], bool(r.get("shift"))), r)
            runs[f.stem.replace("_", "/")] = list(seen.values())
        done = {r["name"] for rs in runs.values() for r in rs if r["task"] != "example"}
        print(f"from {args.report_from}: {len(done)} layouts (of tasks) run so far")
        _report(runs, tasks, modes, layouts, args)
        return
    with tempfile.TemporaryDirectory() as tmp:
        jobs = _prepare(
            Path(tmp), tasks, layouts, args.robot, args.shift_cm / 100, not args.no_examples
        )
        executors: list[tuple[str, Path, str]] = [
            (b, ROOT, b) for b in (x.strip() for x in args.backends.split(","))
        ]
        if args.baseline:
            before = extract_tree(args.baseline, Path(tmp) / "baseline", args.repo, PACKAGES)
            executors.insert(0, (f"pybullet@{args.baseline}", before, "pybullet"))
        # --workers processes per backend, all at once (each measures its own CPU time)
        chunks = [jobs[k :: args.workers] for k in range(args.workers)]
        with ThreadPoolExecutor(len(executors) * args.workers) as pool:
            futures = {
                label: [
                    pool.submit(_run_worker, root, backend, c, modes, _log(args.log, label))
                    for c in chunks
                ]
                for label, root, backend in executors
            }
            runs = {label: [r for f in fs for r in f.result()] for label, fs in futures.items()}
    _report(runs, tasks, modes, layouts, args)


def _report(
    runs: dict[str, list[dict[str, Any]]],
    tasks: list[str],
    modes: list[str],
    layouts: list[int],
    args: argparse.Namespace,
) -> None:
    """Print the failures (stderr) and the tables."""
    for label, results in runs.items():
        for r in results:
            if not r["success"]:
                first = r["failed"][0]["message"] if r["failed"] else ""
                shifted = "(targets shifted)" if r.get("shift") else ""
                print(label, r["mode"], r["name"], shifted, r["message"], first, file=sys.stderr)
    print(
        f"tasks executed by a simulated Panda from grounded plans, {args.layouts} seeded "
        f"layouts each (seeds {layouts[0]}-{layouts[-1]}), robot at the table's {args.robot}"
    )
    rows, reasons = [], []
    for task in tasks:
        for mode in modes:
            base = [
                r
                for r in runs.get("pybullet", [])
                if r["task"] == task and r["mode"] == mode and not r.get("shift")
            ]
            for label, results in runs.items():
                both = [r for r in results if r["task"] == task and r["mode"] == mode]
                mine = [r for r in both if not r.get("shift")]
                moved = {r["name"]: r["success"] for r in both if r.get("shift")}
                flips = sum(moved[r["name"]] != r["success"] for r in mine if r["name"] in moved)
                if not mine:
                    continue
                done = sum(r["success"] for r in mine)
                ms = _cpu_ms_per_step(mine)
                steps = sum(r["steps"] for r in mine)
                failed = [f for r in mine for f in r["failed"]]
                refused = sum(r["message"].startswith("refused") for r in mine)
                rows.append(
                    [
                        task,
                        label,
                        mode,
                        f"{done}/{len(mine)}",
                        f"{len(failed)}/{steps}" + (f" ({refused} refused)" if refused else ""),
                        f"{ms:.0f}",
                        _ratio(mine, base),
                        f"{statistics.median(r['sim_s'] / r['steps'] for r in mine if r['steps']):.2f}",
                    ]
                    + ([f"{flips}/{len(moved)}"] if args.shift_cm > 0 else [])
                )
                counts = Counter(f["reason"] for f in failed)
                reasons.append(
                    [task, label, mode, ", ".join(f"{k} {v}" for k, v in counts.most_common())]
                )
    print(
        table(
            rows,
            [
                "task",
                "backend",
                "picks from",
                "completed",
                "steps failed",
                "median CPU ms/step",
                "ratio to pybullet",
                "sim s/step",
            ]
            + ([f"flips at {args.shift_cm:g} cm"] if args.shift_cm > 0 else []),
        )
    )
    print("\nsteps failed, by the check that failed")
    print(table(reasons, ["task", "backend", "picks from", "reasons"]))
    rows = []
    for label, results in runs.items():
        for r in results:
            if r["task"] == "example":
                rows.append(
                    [
                        r["name"],
                        label,
                        r["mode"],
                        f"{r['steps'] - len(r['failed'])}/{r['steps']}",
                        "yes" if r["success"] else "no",
                        f"{1000 * r['cpu_s'] / max(r['steps'], 1):.0f}",
                    ]
                )
    print("\nbundled examples (grounded by this checkout)")
    print(table(rows, ["example", "backend", "picks from", "steps ok", "completed", "CPU ms/step"]))


if __name__ == "__main__":
    main()
