"""Real-data benchmark: GAIPAT trials imported, grounded, and scored against the truth.

Run: ``python benchmarks/bench_gaipat.py [PARTICIPANT_FOLDER ...] [--setup SETUP]``: every
participant in ``../shared/data/gaipat/participants`` plus the given participant folders
(or folders of them); each is scored with models fitted on all the others. The setup
folder is ``../shared/data/gaipat/setup``, else found beside the given folders, or given
with ``--setup``. With given folders, the figures for them alone are printed too.

Per picked block (in the order the participant picked them): the distance from the
inferred pick location to the block's true origin; the share within 3.2 cm (one
block), 5 cm and 10 cm; the median; block identification (the nearest origin, among
the trial's blocks, to the inferred location is the picked block's); and the median
boundary error (end of the pick segment against the grasp event). Methods, on the
same trials in the same run:

* ``exact`` with GLIDE's default robust model,
* ``exact`` with the role prior (where pick looks, place looks and transitions fall on
  the plate) and the look-around before the first pick (``min_head_s``: the first
  instruction is read first) learnt by ``glide fit --role-prior``
  leave-one-participant-out (fitted on the other participants' trials, never on the
  scored one's), looks of 0.1 s, and each instance taken from the last long dwell of
  its segment (the look before the hand acts),
* ``exact`` with every parameter fitted, leave-one-participant-out,
* ``is`` (the paper's Algorithm 1, 10,000 samples),
* equal time split (2L equal segments between the first and last sample),
* the labelled oracle: the median gaze in the 800 ms before each grasp.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.demos import demo_dirs, task_files  # noqa: E402
from glide_plan.demos import fit as fit_dir  # noqa: E402
from glide_plan.gaipat import import_many  # noqa: E402
from glide_plan.grounder import ground  # noqa: E402
from glide_plan.task import load_task  # noqa: E402
from grounding.demo import DemoTruth, read_truth  # noqa: E402
from grounding.params import PAPER, ROBUST, ModelParams, value_at, with_values  # noqa: E402
from perception.fixations import read_fixations  # noqa: E402

DOMAIN = ROOT / "domains" / "duplo" / "domain.pddl"
# ``shared/data/gaipat`` beside the repository (or beside a folder above it: a worktree)
SHARED = next(
    (
        p / "shared" / "data" / "gaipat"
        for p in ROOT.parents
        if (p / "shared" / "data" / "gaipat" / "participants").is_dir()
    ),
    ROOT.parent / "shared" / "data" / "gaipat",
)


def pick_points(
    method: str, d: Path, params: ModelParams | None
) -> tuple[list[np.ndarray], list[float]]:
    truth = read_truth(d / "truth.json")
    table_outline = truth.table.outline()
    domain, problem = task_files(truth, d)
    program = read_fixations(d / "fixations.csv", table_outline)
    t, xy = program.t_s, program.table_xy_m
    n_picks = len(truth.plan) // 2
    grasps = grasp_times(truth)
    if method == "oracle":
        out = []
        for grasp_s in grasps:
            inside = (
                (t >= grasp_s - 0.8) & (t <= grasp_s)
                if grasp_s is not None
                else np.zeros(len(t), bool)
            )
            out.append(
                np.median(xy[inside], axis=0) if inside.any() else np.array([np.nan, np.nan])
            )
        return out, []
    if method == "equal":
        edges = np.linspace(t[0], t[-1], 2 * n_picks + 1)
        out = []
        for k in range(n_picks):
            inside = (t >= edges[2 * k]) & (t < edges[2 * k + 1])
            out.append(
                np.median(xy[inside], axis=0) if inside.any() else np.array([np.nan, np.nan])
            )
        return out, []
    loaded = load_task(domain, problem)
    if method == "is":
        job = ground(loaded, program, method="is", params=PAPER, samples=10_000)
    else:
        job = ground(loaded, program, method="exact", params=params)
    g = job.grounding
    picks = [j for j, s in enumerate(g.plan) if s.looks_at == "object"]
    points = [g.instances[g.step_keys[j]].mean_m for j in picks]
    ends = [float(g.program.t_s[int(g.step_bounds[j][1])]) for j in picks]
    boundary = [abs(e - gr) for e, gr in zip(ends, grasps, strict=False) if gr is not None]
    return points, boundary


def grasp_times(truth: DemoTruth) -> list[float | None]:
    """The grasp time of each pick of the executed plan (None: the block was never grasped)."""
    by_step = {s.step: s.t_end_s for s in truth.segments}
    return [by_step.get(j) for j in range(0, len(truth.plan), 2)]


def plan_check(d: Path, params: ModelParams) -> dict[str, float]:
    """Ground with the full plan set and with the instructed plan alone."""
    from grounding.exact import ground_exact
    from grounding.plans import LinearPlan

    truth = read_truth(d / "truth.json")
    domain, problem = task_files(truth, d)
    loaded = load_task(domain, problem)
    program = read_fixations(d / "fixations.csv", truth.table.outline())
    full = ground_exact(
        program,
        loaded.graph,
        params,
        top_k=loaded.graph.count() if loaded.graph.count() <= 50 else 50,
    )
    instructed = [s.pddl for s in loaded.steps_of(list(truth.instructed_plan or []))]
    executed = list(truth.plan)
    ranked = [[s.pddl for s in p.steps] for p in full.top]
    prob = {tuple(r): float(np.exp(p.log_prob)) for r, p in zip(ranked, full.top, strict=True)}
    only = ground_exact(
        program,
        LinearPlan(loaded.steps_of(list(truth.instructed_plan or []))),
        params,
    )
    pts = [
        only.instances[only.step_keys[j]].mean_m
        for j, s in enumerate(only.plan)
        if s.looks_at == "object"
    ]
    return {
        "plans": float(loaded.graph.count()),
        "map_is_instructed": float(ranked[0] == instructed),
        "map_is_executed": float(ranked[0] == executed),
        "p_instructed": prob.get(tuple(instructed), 0.0),
        "all_tie": float(full.details["map_class_size"] == loaded.graph.count()),
        "instructed_only_points": pts,  # type: ignore[dict-item]
    }


def score(d: Path, points: list[np.ndarray]) -> tuple[list[float], list[bool]]:
    """Error and block identification of the k-th point against the k-th picked block.

    Only picks with a grasp event are scored (every method is scored on the same ones).
    """
    truth = read_truth(d / "truth.json")
    picked = [truth.targets_m[j] for j in range(0, len(truth.plan), 2)]
    origins = np.asarray(picked)
    graded = grasp_times(truth)
    errs, ident = [], []
    for k, p in enumerate(points[: len(picked)]):
        if graded[k] is None:
            continue
        if not np.isfinite(p).all():
            errs.append(float("inf"))
            ident.append(False)
            continue
        errs.append(float(np.linalg.norm(p - origins[k])))
        ident.append(int(np.argmin(np.linalg.norm(origins - p, axis=1))) == k)
    return errs, ident


def accuracy_tables(
    results: dict[str, dict[str, list]], methods: list[str], who: set[str] | None
) -> None:
    """Print the accuracy of every method on all picks, and on the picks with gaze in
    the oracle's window; ``who``: only these participants' picks (None: all)."""
    oracle = results["oracle (labels)"]
    mine = np.asarray([who is None or w in who for w in oracle["who"]])
    n, n_gaze = int(mine.sum()), int((np.asarray(oracle["gaze"]) & mine).sum())
    for title, only_gaze in (
        (f"all {n} picks (the oracle misses a pick with no gaze in its 800 ms)", False),
        (f"the {n_gaze} picks with gaze in the 800 ms before the grasp", True),
    ):
        rows = []
        for m in methods:
            keep = mine & (np.asarray(results[m]["gaze"]) | (not only_gaze))
            e = np.asarray(results[m]["err"])[keep]
            b = [
                x
                for x, w in zip(results[m]["bnd"], results[m]["bnd_who"], strict=True)
                if who is None or w in who
            ]
            rows.append(
                [
                    m,
                    f"{np.mean(e < 0.032):.2f}",
                    f"{np.mean(e < 0.05):.2f}",
                    f"{np.mean(e < 0.10):.3f}",
                    f"{np.median(e) * 100:.1f}",
                    f"{np.mean(np.asarray(results[m]['ident'])[keep]):.2f}",
                    f"{np.median(b):.2f}" if b else "-",
                ]
            )
        print(f"\n{title}")
        header = ["method", "<3.2 cm", "<5 cm", "<10 cm", "median cm", "block id", "boundary s"]
        print(table(rows, header))


def participant_folders(folder: Path) -> list[Path]:
    """``folder`` if it is one participant's (``<figure>/table`` inside), else the
    participant folders under it."""
    if any(folder.glob("*/table")):
        return [folder]
    return sorted(p for p in folder.iterdir() if p.is_dir() and any(p.glob("*/table")))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "participants",
        nargs="*",
        type=Path,
        help="more participant folders (or folders of them), scored with the development ones",
    )
    parser.add_argument("--setup", type=Path, default=None, help="GAIPAT's setup folder")
    args = parser.parse_args()
    by_name = {p.name: p for p in participant_folders(SHARED / "participants")}
    given = [p for folder in args.participants for p in participant_folders(folder)]
    by_name.update({p.name: p for p in given})  # a given folder wins over the shared one
    roots = sorted(by_name.values(), key=lambda p: p.name)
    if not roots:
        sys.exit("no GAIPAT participant folders found")
    setup = args.setup or next(
        (s for s in (SHARED / "setup", roots[0].parent.parent / "setup") if s.is_dir()),
        SHARED / "setup",
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for root in roots:
            _, skipped = import_many(root, setup, out / root.name, DOMAIN)
            for folder, why in skipped:
                print(f"skipped {folder}: {why}", file=sys.stderr)
        participants = sorted(p.name for p in out.iterdir())
        fitted: dict[str, ModelParams] = {}
        roles: dict[str, ModelParams] = {}
        for p in participants:
            others = [q for q in participants if q != p]
            if not others:
                continue
            # min_head_s > 0 switches the look-around before the first pick on (fitted)
            base = with_values(ROBUST, {"segmentation.free_ends.min_head_s": 1.0})
            report = fit_dir([out / q for q in others], base, role_prior=True)
            fitted[p] = report.params
            # the robust model with short looks allowed, the learnt role prior and the
            # learnt look-around before the first pick
            roles[p] = with_values(
                ROBUST,
                {
                    "segmentation.min_item_s": 0.1,
                    "instances.trim.choice": "last",
                    "role_prior": report.params.role_prior,
                    "segmentation.free_ends.min_head_s": value_at(
                        report.params, "segmentation.free_ends.min_head_s"
                    ),
                },
            )
        methods = [
            "exact",
            "exact + role prior (fitted, other participants)",
            "exact (all fitted, other participants)",
            "is",
            "equal split",
            "oracle (labels)",
        ]
        results: dict[str, dict[str, list]] = {
            m: {"err": [], "ident": [], "bnd": [], "bnd_who": [], "who": [], "gaze": []}
            for m in methods
        }
        for p in participants:
            for d in demo_dirs(out / p):
                # picks whose 800 ms before the grasp hold gaze (where the oracle is defined)
                oracle_points, _ = pick_points("oracle", d, None)
                gaze = [bool(np.isfinite(e)) for e in score(d, oracle_points)[0]]
                for m in methods:
                    key = {
                        "exact": "exact",
                        "is": "is",
                        "equal split": "equal",
                        "oracle (labels)": "oracle",
                    }.get(m, "exact")
                    params = ROBUST
                    if m.startswith("exact (all fitted"):
                        params = fitted.get(p, ROBUST)
                    elif m.startswith("exact + role prior"):
                        params = roles.get(p, ROBUST)
                    points, boundary = pick_points(key, d, params)
                    errs, ident = score(d, points)
                    results[m]["err"] += errs
                    results[m]["ident"] += ident
                    results[m]["bnd"] += boundary
                    results[m]["bnd_who"] += [p] * len(boundary)
                    results[m]["who"] += [p] * len(errs)
                    results[m]["gaze"] += gaze
        print(f"GAIPAT: {len(participants)} participants")
        accuracy_tables(results, methods, None)
        given_names = sorted({g.name for g in given})
        if given_names:
            print(f"\n=== the given participants only: {', '.join(given_names)}")
            accuracy_tables(results, methods, set(given_names))
        print("\nplan posterior (exact + role prior), per trial")
        checks = []
        inst_err: list[float] = []
        for p in participants:
            for d in demo_dirs(out / p):
                c = plan_check(d, roles.get(p, ROBUST))
                truth = read_truth(d / "truth.json")
                if truth.plan == truth.instructed_plan:
                    inst_err += score(d, c.pop("instructed_only_points"))[0]  # type: ignore[arg-type]
                else:
                    c.pop("instructed_only_points")
                checks.append(c)
        print(
            f"   median |P_T| {np.median([c['plans'] for c in checks]):.0f}; every plan ties (the MAP "
            f"plan's gaze class is all of P_T) in {np.mean([c['all_tie'] for c in checks]):.0%} of "
            f"trials; the instructed order is the listed MAP plan in "
            f"{np.mean([c['map_is_instructed'] for c in checks]):.0%} (the executed order in "
            f"{np.mean([c['map_is_executed'] for c in checks]):.0%})"
        )
        e = np.asarray(inst_err)
        print(
            f"   grounded with the instructed plan alone (trials done in that order): "
            f"{np.mean(e < 0.05):.2f} within 5 cm, {np.mean(e < 0.10):.2f} within 10 cm"
        )
        print("\nper participant, all picks: within 5 cm / within 10 cm")
        prow = []
        for p in participants:
            row = [p]
            for m in methods:
                e = np.asarray(
                    [x for x, w in zip(results[m]["err"], results[m]["who"], strict=True) if w == p]
                )
                row.append(f"{np.mean(e < 0.05):.2f} / {np.mean(e < 0.10):.2f}")
            prow.append(row)
        print(table(prow, ["participant", *methods]))


if __name__ == "__main__":
    main()
