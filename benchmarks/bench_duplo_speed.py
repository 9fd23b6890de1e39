"""Cost of the shipped Duplo model per GAIPAT trial, against the former code path.

Run: ``python benchmarks/bench_duplo_speed.py --gaipat DIR`` (``DIR``: a copy of the
GAIPAT data set, ``participants/`` and ``setup/`` inside; ``--trials N``: the first N
trials only; ``--repeat R``: each trial timed R times, the median kept).

Every trial of every participant in ``DIR`` is imported as ``glide import gaipat`` does,
then grounded in this process as ``glide ground`` does (the problem's known places, the
shipped ``domains/duplo/params.json`` as shipped), three ways, one after the other on
each trial so that they share the machine's load:

* ``shipped``: the code as it is,
* ``former``: the same model with the step-duration prior's segmentation computed as it
  was before (``duration_reference.py``: three windowed log-sum-exp passes on every
  call, the evidence of every pass computed),
* ``without step durations``: the shipped model with ``segmentation.durations`` off.

Printed: the median CPU seconds per trial (the task loaded and grounded; the import
is not counted) and the ratios; then how many trials' groundings differ between
``shipped`` and ``former`` (the MAP plan, the step bounds, the instances, the listed
plans) and by how much (largest instance distance, largest difference of the
evidence); and the pick figures of both (the distance from each inferred pick location
to the picked block's true origin: the share within 3.2, 5 and 10 cm, the median).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import duration_reference  # noqa: E402
from bench_gaipat import _pick_points, gaipat_folder, participant_folders, score  # noqa: E402

import grounding.priors.durations as durations  # noqa: E402
from glide_plan.jobs.demo_jobs import demo_dirs, task_files  # noqa: E402
from glide_plan.jobs.gaipat_trials import import_many  # noqa: E402
from glide_plan.jobs.ground_demo import ground  # noqa: E402
from glide_plan.task.loading import load_task  # noqa: E402
from grounding.demos.demo_folder import read_truth  # noqa: E402
from grounding.model.params import ModelParams, with_values  # noqa: E402
from grounding.posterior.grounding_result import Grounding  # noqa: E402
from perception.fixations.program import read_fixations  # noqa: E402

DOMAIN = ROOT / "domains" / "duplo" / "domain.pddl"
SHIPPED = ROOT / "domains" / "duplo" / "params.json"
WAYS = ("shipped", "former", "without step durations")


def _grounder(d: Path, params: ModelParams) -> Callable[[], Grounding]:
    """Loads the trial's task and grounds its fixations, as ``glide ground`` does."""
    truth = read_truth(d / "truth.json")
    domain, problem = task_files(truth, d)
    program = read_fixations(d / "fixations.csv", truth.table.outline())

    def run() -> Grounding:
        loaded = load_task(domain, problem)
        return ground(loaded, program, method="exact", params=params).grounding

    return run


def _timed(run: Callable[[], Grounding], way: str, repeat: int) -> tuple[Grounding, float]:
    """The grounding and the median CPU seconds of ``repeat`` runs, ``way`` switched on."""
    fast = durations.segment_with_durations
    if way == "former":
        durations.segment_with_durations = duration_reference.segment_with_durations
    try:
        times = []
        for _ in range(repeat):
            durations._GEOMETRIES.clear()  # every run pays for its own tables
            start = time.process_time()
            g = run()
            times.append(time.process_time() - start)
    finally:
        durations.segment_with_durations = fast
    return g, statistics.median(times)


def _differences(a: Grounding, b: Grounding) -> dict[str, float]:
    """How two groundings of one trial differ (0 where they agree)."""
    same_plan = [s.pddl for s in a.plan] == [s.pddl for s in b.plan]
    same_bounds = same_plan and np.array_equal(a.step_bounds, b.step_bounds)
    inst = 0.0
    if same_plan:
        inst = max(
            float(np.linalg.norm(a.instances[k].mean_m - b.instances[k].mean_m))
            for k in a.instances
        )
    tops = [[s.pddl for s in p.steps] for p in a.top] == [[s.pddl for s in p.steps] for p in b.top]
    prob = max(abs(p.log_prob - q.log_prob) for p, q in zip(a.top, b.top, strict=False))
    return {
        "plan": float(not same_plan),
        "bounds": float(not same_bounds),
        "instance_m": inst,
        "top": float(not tops),
        "log_prob": prob,
        "log_evidence": abs(a.log_evidence - b.log_evidence),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--gaipat", type=Path, required=True, metavar="DIR", help="the GAIPAT data set"
    )
    parser.add_argument("--trials", type=int, default=None, help="the first N trials only")
    parser.add_argument("--repeat", type=int, default=1, help="timings per trial (median)")
    args = parser.parse_args()
    gaipat = gaipat_folder(args.gaipat)
    shipped = ModelParams.model_validate_json(SHIPPED.read_text(encoding="utf-8"))
    params = {
        "shipped": shipped,
        "former": shipped,
        "without step durations": with_values(shipped, {"segmentation.durations": None}),
    }
    cpu: dict[str, list[float]] = {w: [] for w in WAYS}
    errors: dict[str, list[float]] = {w: [] for w in WAYS[:2]}
    diffs: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for root in participant_folders(gaipat / "participants"):
            _, skipped = import_many(root, gaipat / "setup", out / root.name, DOMAIN)
            for folder, why in skipped:
                print(f"skipped {folder}: {why}", file=sys.stderr)
        trials = [d for p in sorted(out.iterdir()) for d in demo_dirs(p)][: args.trials]
        for d in trials:
            got = {}
            for way in WAYS:
                got[way], seconds = _timed(_grounder(d, params[way]), way, args.repeat)
                cpu[way].append(seconds)
            for way in errors:
                errors[way] += score(d, _pick_points(got[way]))[0]
            diffs.append(_differences(got["shipped"], got["former"]))
    med = {w: statistics.median(cpu[w]) for w in WAYS}
    print(f"GAIPAT: {len(trials)} trials, the shipped model, CPU s per trial (median)")
    print(
        table(
            [
                [w, f"{med[w]:.3f}", f"{med[w] / med['former']:.2f}", f"{np.mean(cpu[w]):.3f}"]
                for w in WAYS
            ],
            ["code path", "median s", "x former", "mean s"],
        )
    )
    print(f"shipped / without step durations: {med['shipped'] / med[WAYS[2]]:.2f}")
    n = len(diffs)
    count = {k: int(sum(x[k] for x in diffs)) for k in ("plan", "bounds", "top")}
    print(
        f"shipped vs former: MAP plan differs in {count['plan']} of {n} trials, step bounds "
        f"in {count['bounds']}, listed plans in {count['top']}; largest instance distance "
        f"{max(x['instance_m'] for x in diffs):.2e} m, largest |d log evidence| "
        f"{max(x['log_evidence'] for x in diffs):.2e}, largest |d log p(plan)| "
        f"{max(x['log_prob'] for x in diffs):.2e}"
    )
    rows = []
    for way, errs in errors.items():
        e = np.asarray(errs)
        e = e[np.isfinite(e)]
        rows.append(
            [
                way,
                str(len(e)),
                f"{np.mean(e < 0.032):.3f}",
                f"{np.mean(e < 0.05):.3f}",
                f"{np.mean(e < 0.10):.3f}",
                f"{100 * np.median(e):.1f}",
            ]
        )
    print(table(rows, ["picks", "n", "<3.2 cm", "<5 cm", "<10 cm", "median cm"]))


if __name__ == "__main__":
    main()
