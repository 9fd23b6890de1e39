"""Real-data benchmark: GAIPAT trials imported, grounded, and scored against the truth.

Run: ``python benchmarks/bench_gaipat.py --gaipat DIR [PARTICIPANT_FOLDER ...] [--setup
SETUP]``, ``DIR`` being a copy of the GAIPAT data set (``participants/`` and ``setup/``
inside): every participant in ``DIR/participants`` plus the given participant folders
(or folders of them); each is scored with models fitted on all the others. The setup
folder is ``DIR/setup`` unless given with ``--setup``. With given folders, the figures
for them alone are printed too.

The first rows are what ``glide import gaipat`` + ``glide ground`` do by default with the
shipped model (``domains/duplo/params.json``), its fitted parts (role prior,
``min_head_s``, the step-duration prior, the level drift of known places) refitted
leave-one-participant-out with the recipe that made the shipped file, and the same
with one part switched off (ablations).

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

Then several demonstrations of one figure, grounded jointly as ``glide ground A B ... -p
P --table-rect 0,0,0.76,0.38`` does (the shipped model, the problem's known places): for
k = 2, 3 and 5, each participant's trial with the next k - 1 participants who built the
figure; both figures from the same groundings, so they cannot drift apart: the fused map
(``fused.json``) by the names of the participant's picked blocks, and the participant's
own grounded plan (``demo-0.json``) pick by pick in the order picked, with k = 1 (alone)
for reference; and the farthest any instance lies off the plate. The same again on two
halves of the participants (groups drawn within each half; ``--no-halves`` skips them).
``--groups-only`` runs this part alone (the shipped model is used as shipped: it was
fitted on these participants).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.jobs.demo_jobs import demo_dirs, task_files  # noqa: E402
from glide_plan.jobs.demo_jobs import fit as fit_dir  # noqa: E402
from glide_plan.jobs.gaipat_trials import import_many  # noqa: E402
from glide_plan.jobs.ground_demo import ground  # noqa: E402
from glide_plan.task.loading import load_task  # noqa: E402
from grounding.demos.demo_folder import DemoTruth, read_truth  # noqa: E402
from grounding.methods.fusion import (  # noqa: E402
    fuse_instances,
    ground_with_others,
    look_error,
    refine,
)
from grounding.model.params import PAPER, ROBUST, ModelParams, value_at, with_values  # noqa: E402
from grounding.posterior.grounding_result import Grounding  # noqa: E402
from grounding.priors.known_places import PLACES_FILENAME, read_places  # noqa: E402
from perception.fixations.program import read_fixations  # noqa: E402
from perception.recordings.gaipat import participant_quality  # noqa: E402

DOMAIN = ROOT / "domains" / "duplo" / "domain.pddl"
SHIPPED = ROOT / "domains" / "duplo" / "params.json"
SHIP = "glide ground default (shipped recipe, fitted on the other participants)"
#: ablations of the shipped model: row name -> (what is switched off, its value)
ABLATIONS = {
    "  without step durations": ("segmentation.durations", None),
    "  without the gaze offset on known places": ("instances.place_offset", False),
    "  without the level drift of known places": ("instances.level_drift_m", None),
    "  without pick looks": ("instances.pick_looks", None),
    "  without self-refinement": ("instances.self_refine", None),
}
#: the shipped file's fitted parts (``glide fit --only``)
SHIP_FITTED = (
    "role_prior",
    "segmentation.free_ends.min_head_s",
    "segmentation.durations",
    "instances.level_drift_m",
)
ROLES = "exact + role prior (fitted, other participants)"
PLACES = ROLES + " + known places"
OFFSET = PLACES + " + gaze offset"


def pick_points(
    method: str, d: Path, params: ModelParams | None, info: dict[str, Any] | None = None
) -> tuple[list[np.ndarray], list[float]]:
    """The inferred pick locations in the order picked, and the boundary errors (s).

    ``info`` (methods with known places): receives ``by_symbol`` (each picked block's
    inferred location, by the block's name), ``ties`` (listed plans scoring as the MAP
    plan), ``map_is_executed`` and ``map_probability``.
    """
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
    if method == "ship":  # what glide ground does: the problem's known places, if any
        job = ground(loaded, program, method="exact", params=params)
        if info is not None:
            g = job.grounding
            info["map_is_executed"] = [s.pddl for s in g.plan] == truth.plan
            info["map_probability"] = float(np.exp(g.top[0].log_prob))
            info["ties"] = sum(1 for q in g.top if q.log_prob >= g.top[0].log_prob - 1e-6)
    elif method == "is":
        job = ground(loaded, program, method="is", params=PAPER, samples=10_000, use_places=False)
    elif method in ("places", "places+offset"):
        assert params is not None
        g = refine(
            program,
            loaded.plan_set,
            params,
            read_places(d / PLACES_FILENAME),
            calibrate=method == "places+offset",
        )
        if info is not None:
            info["by_symbol"] = {
                s.object: g.instances[g.step_keys[j]].mean_m
                for j, s in enumerate(g.plan)
                if s.looks_at == "object"
            }
            info["map_is_executed"] = [s.pddl for s in g.plan] == truth.plan
            info["map_probability"] = float(np.exp(g.top[0].log_prob))
            # listed plans (the 5 best) scoring as the MAP plan does: exact ties
            info["ties"] = sum(1 for q in g.top if q.log_prob >= g.top[0].log_prob - 1e-6)
    elif method != "ship":
        job = ground(loaded, program, method="exact", params=params, use_places=False)
    if method not in ("places", "places+offset"):
        g = job.grounding
        if info is not None:
            info["by_symbol"] = {
                s.object: g.instances[g.step_keys[j]].mean_m
                for j, s in enumerate(g.plan)
                if s.looks_at == "object"
            }
            info["map_class_size"] = g.details.get("map_class_size")
    picks = [j for j, s in enumerate(g.plan) if s.looks_at == "object"]
    points = [g.instances[g.step_keys[j]].mean_m for j in picks]
    ends = [float(g.program.t_s[int(g.step_bounds[j][1])]) for j in picks]
    boundary = [abs(e - gr) for e, gr in zip(ends, grasps, strict=False) if gr is not None]
    return points, boundary


def _is_on(params: ModelParams, path: str) -> bool:
    """Whether the dotted parameter exists (its group is not off)."""
    try:
        value_at(params, path)
    except KeyError:
        return False
    return True


def grasp_times(truth: DemoTruth) -> list[float | None]:
    """The grasp time of each pick of the executed plan (None: the block was never grasped)."""
    by_step = {s.step: s.t_end_s for s in truth.segments}
    return [by_step.get(j) for j in range(0, len(truth.plan), 2)]


def plan_check(d: Path, params: ModelParams) -> dict[str, float]:
    """Ground with the full plan set and with the instructed plan alone."""
    from grounding.methods.exact import ground_exact
    from grounding.model.plan_protocol import LinearPlan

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
                    f"{np.mean(np.asarray(b) > 2.0):.3f}" if b else "-",
                    f"{np.mean(e[np.asarray(results[m]['first'])[keep]] < 0.10):.2f}",
                ]
            )
        print(f"\n{title}")
        header = [
            "method",
            "<3.2 cm",
            "<5 cm",
            "<10 cm",
            "median cm",
            "block id",
            "boundary s",
            "slips > 2 s",
            "first pick <10 cm",
        ]
        print(table(rows, header))


def gaipat_folder(folder: Path) -> Path:
    """``folder`` if it holds the GAIPAT data set (``participants/`` inside), else exit."""
    if not (folder / "participants").is_dir():
        sys.exit(f"--gaipat {folder}: no participants folder in it (a copy of the GAIPAT data)")
    return folder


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
    parser.add_argument(
        "--gaipat",
        type=Path,
        required=True,
        metavar="DIR",
        help="the GAIPAT data set (participants/ and setup/ inside)",
    )
    parser.add_argument(
        "--setup", type=Path, default=None, help="GAIPAT's setup folder (default: DIR/setup)"
    )
    parser.add_argument("--jobs", type=int, default=2, help="processes for the fusion part")
    parser.add_argument("--no-fusion", action="store_true", help="skip the fusion part")
    parser.add_argument(
        "--groups-only",
        action="store_true",
        help="only the demonstrations grounded jointly as glide ground A B ... does",
    )
    parser.add_argument(
        "--no-halves", action="store_true", help="groups: skip the two halves of the participants"
    )
    parser.add_argument(
        "--no-plan-check", action="store_true", help="skip the per-trial plan-posterior check"
    )
    args = parser.parse_args()
    gaipat = gaipat_folder(args.gaipat)
    by_name = {p.name: p for p in participant_folders(gaipat / "participants")}
    given = [p for folder in args.participants for p in participant_folders(folder)]
    by_name.update({p.name: p for p in given})  # a given folder wins over the data set's
    roots = sorted(by_name.values(), key=lambda p: p.name)
    if not roots:
        sys.exit("no GAIPAT participant folders found")
    setup = args.setup or gaipat / "setup"
    if not setup.is_dir():
        sys.exit(f"--setup {setup}: no such folder (GAIPAT's setup)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for root in roots:
            _, skipped = import_many(root, setup, out / root.name, DOMAIN)
            for folder, why in skipped:
                print(f"skipped {folder}: {why}", file=sys.stderr)
        participants = sorted(p.name for p in out.iterdir())
        if args.groups_only:
            group_report(out, participants, args.jobs, halves=not args.no_halves)
            return
        fitted: dict[str, ModelParams] = {}
        roles: dict[str, ModelParams] = {}
        shipped = ModelParams.model_validate_json(SHIPPED.read_text(encoding="utf-8"))
        ship: dict[str, dict[str, ModelParams]] = {}
        for p in participants:
            others = [q for q in participants if q != p]
            if not others:
                continue
            ship[p] = {}
            for row, off in [(SHIP, None), *ABLATIONS.items()]:
                base_ship = shipped if off is None else with_values(shipped, {off[0]: off[1]})
                rep = fit_dir([out / q for q in others], base_ship, role_prior=True)
                keep = [k for k in SHIP_FITTED if off is None or not k.startswith(off[0])]
                ship[p][row] = with_values(
                    base_ship,
                    {k: value_at(rep.params, k) for k in keep if _is_on(rep.params, k)},
                )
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
            SHIP,
            *ABLATIONS,
            "exact",
            ROLES,
            PLACES,
            OFFSET,
            "exact (all fitted, other participants)",
            "is",
            "equal split",
            "oracle (labels)",
        ]
        results: dict[str, dict[str, list]] = {
            m: {
                "err": [],
                "ident": [],
                "bnd": [],
                "bnd_who": [],
                "who": [],
                "gaze": [],
                "sym": [],
                "s": [],
                "ties": [],
                "prob": [],
                "exec": [],
                "class": [],
                "first": [],
            }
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
                        PLACES: "places",
                        OFFSET: "places+offset",
                    }.get(m, "ship" if m == SHIP or m in ABLATIONS else "exact")
                    params = ROBUST
                    if key == "ship":
                        params = ship[p][m] if p in ship else shipped
                    elif m.startswith("exact (all fitted"):
                        params = fitted.get(p, ROBUST)
                    elif m.startswith("exact + role prior"):
                        params = roles.get(p, ROBUST)
                    info: dict[str, Any] = {}
                    start = time.perf_counter()
                    points, boundary = pick_points(key, d, params, info)
                    results[m]["s"].append(time.perf_counter() - start)
                    errs, ident = score(d, points)
                    if "by_symbol" in info:
                        results[m]["sym"] += symbol_errors(d, info["by_symbol"])
                        results[m]["exec"].append(info.get("map_is_executed"))
                        results[m]["class"].append(info.get("map_class_size"))
                        results[m]["prob"].append(info.get("map_probability"))
                        results[m]["ties"].append(info.get("ties"))
                    results[m]["err"] += errs
                    graded = grasp_times(read_truth(d / "truth.json"))
                    results[m]["first"] += [k == 0 for k, g in enumerate(graded) if g is not None][
                        : len(errs)
                    ]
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
        known_places_report(results, methods)
        print("\ntime per trial (median s; exact: plan set loaded per trial, included)")
        print(
            table(
                [[m, f"{np.median(results[m]['s']):.2f}"] for m in methods],
                ["method", "s per trial"],
            )
        )
        if not args.no_fusion:
            group_report(out, participants, args.jobs, halves=not args.no_halves)
        quality = participant_quality(setup)
        if args.no_plan_check:
            print_participants(results, methods, participants, quality)
            return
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
        print_participants(results, methods, participants, quality)


def print_participants(
    results: dict[str, dict[str, list]],
    methods: list[str],
    participants: list[str],
    quality: dict[str, str] | None = None,
) -> None:
    """Per participant, all picks (in the order picked): within 5 cm / within 10 cm;
    then the shipped default against the oracle with the participant's calibration
    quality and slip share."""
    oracle = "oracle (labels)"
    rows = []
    for p in participants:
        mine = np.asarray([w == p for w in results[SHIP]["who"]])
        e_s = np.asarray(results[SHIP]["err"])[mine]
        e_o = np.asarray(results[oracle]["err"])[mine]
        b = np.asarray(
            [
                x
                for x, w in zip(results[SHIP]["bnd"], results[SHIP]["bnd_who"], strict=True)
                if w == p
            ]
        )
        gap = np.mean(e_s < 0.10) - np.mean(e_o < 0.10)
        rows.append(
            [
                p,
                (quality or {}).get(p, "?"),
                str(int(mine.sum())),
                f"{np.mean(e_s < 0.05):.2f} / {np.mean(e_s < 0.10):.2f}",
                f"{np.mean(e_o < 0.05):.2f} / {np.mean(e_o < 0.10):.2f}",
                f"{gap:+.2f}",
                f"{np.mean(b > 2.0):.2f}" if b.size else "-",
                f"{np.mean(e_o >= 0.10):.2f}",
            ]
        )
    print("\nper participant: the shipped default (LOPO) against the oracle")
    print(
        table(
            rows,
            [
                "participant",
                "calibration",
                "picks",
                "default <5 / <10 cm",
                "oracle <5 / <10 cm",
                "default - oracle (<10 cm)",
                "slips > 2 s",
                "oracle misses (>= 10 cm)",
            ],
        )
    )
    print("\nper participant, all picks: within 5 cm / within 10 cm")
    short = {
        SHIP: "default",
        ROLES: "role prior",
        PLACES: "+ places",
        OFFSET: "+ places + offset",
        **{
            a: a.strip().replace("without the ", "no ").replace("without ", "no ")
            for a in ABLATIONS
        },
    }
    prow = []
    for p in participants:
        row = [p]
        for m in methods:
            e = np.asarray(
                [x for x, w in zip(results[m]["err"], results[m]["who"], strict=True) if w == p]
            )
            row.append(f"{np.mean(e < 0.05):.2f} / {np.mean(e < 0.10):.2f}")
        prow.append(row)
    print(table(prow, ["participant", *(short.get(m, m) for m in methods)]))


def symbol_errors(d: Path, by_symbol: dict[str, np.ndarray]) -> list[float]:
    """Per graded pick: distance from where the grounding binds the picked block's
    NAME to the block's true origin (inf if no pick step binds it)."""
    truth = read_truth(d / "truth.json")
    graded = grasp_times(truth)
    out = []
    for k, j in enumerate(range(0, len(truth.plan), 2)):
        if graded[k] is None:
            continue
        block = truth.steps[j][1]
        true = np.asarray(truth.positions_m[block])
        p = by_symbol.get(block)
        out.append(float(np.linalg.norm(p - true)) if p is not None else float("inf"))
    return out


def known_places_report(results: dict[str, dict[str, list]], methods: list[str]) -> None:
    """Picks scored by the block's name (symbol bound within 5 / 10 cm), with and
    without the assembly slots' known places, and how far the plans still tie."""
    print("\nknown places (assembly slots from the instructions): picks scored by SYMBOL")
    rows = []
    for m in (SHIP, ROLES, PLACES, OFFSET):
        e = np.asarray(results[m]["sym"])
        ex = [x for x in results[m]["exec"] if x is not None]
        cls = [c for c in results[m]["class"] if c is not None]
        prob = [x for x in results[m]["prob"] if x is not None]
        ties = [x for x in results[m]["ties"] if x is not None]
        rows.append(
            [
                m,
                str(len(e)),
                f"{np.mean(e < 0.05):.3f}",
                f"{np.mean(e < 0.10):.3f}",
                f"{np.median(cls):.0f}" if cls else "-",
                f"{max(ties)}" if ties else "-",
                f"{np.median(prob):.3f}" if prob else "-",
                f"{np.mean(ex):.2f}" if ex else "-",
            ]
        )
    print(
        table(
            rows,
            [
                "method",
                "picks",
                "symbol <5 cm",
                "symbol <10 cm",
                "MAP class (median)",
                "tied with MAP (max, of 5 listed)",
                "MAP plan prob (median)",
                "MAP = executed order",
            ],
        )
    )
    print(
        "   MAP class: plans that share instances as the MAP plan does (gaze alone cannot tell "
        "them apart: without known places, all of P_T on GAIPAT); with known places, plans "
        "tied with the MAP plan: listed plans within 1e-6 of its log probability (1: none)"
    )


def _own_by_symbol(g: Grounding) -> dict[str, np.ndarray]:
    return {
        s.object: g.instances[g.step_keys[j]].mean_m
        for j, s in enumerate(g.plan)
        if s.looks_at == "object"
    }


#: Group sizes of the demonstrations fused as ``glide ground A B ... -p P`` does.
GROUP_KS = (2, 3, 5)


def _group_job(
    job: tuple[str, str, list[str], tuple[int, ...]],
) -> tuple[str, list[tuple[str, int, list[float], list[float], list[float], list[float]]]]:
    """Every participant's trial of one figure grounded as ``glide ground A B ...`` does.

    For each participant ``p`` and group size ``k``, the group is ``p`` and the next
    ``k - 1`` participants who built the figure (in id order, cyclically); ``p``'s
    grounded plan (``demo-0.json``: grounded with the others' evidence) is scored pick
    by pick, the fused map (``fused.json``: over the ``k`` separate groundings) by the
    names of ``p``'s picked blocks. The model, known places and gaze offsets are those
    of the command (the task's shipped ``params.json``, the problem's known places).

    Returns:
        The figure, and per (participant, k): the plan's errors by pick, by symbol, the
        map's errors by symbol and the instances' distances off the plate (m).
    """
    fig, root, have, ks = job
    from glide_plan.jobs.ground_fused import fusion_options

    tasks, programs = {}, {}
    for q in have:
        d = Path(root) / q / q / fig
        truth = read_truth(d / "truth.json")
        domain, problem = task_files(truth, d)
        tasks[q] = load_task(domain, problem)
        programs[q] = read_fixations(d / "fixations.csv", truth.table.outline())
    task0 = tasks[have[0]]
    params = task0.params_for("exact")
    options = fusion_options(task0)
    alone = {
        q: refine(
            programs[q],
            tasks[q].plan_set,
            params,
            options.places,
            None,
            options.look_sigma_m,
            options.look_weight,
            options.beam,
            options.calibrate,
        )
        for q in have
    }
    rows = []
    for i, p in enumerate(have):
        d = Path(root) / p / p / fig
        own_pick, _ = score(d, _pick_points(alone[p]))
        own_sym = symbol_errors(d, _own_by_symbol(alone[p]))
        rows.append((p, 1, own_pick, own_sym, own_sym, _off_plate(alone[p])))
        for k in ks:
            if k > len(have):
                continue
            group = [have[(i + j) % len(have)] for j in range(k)]
            # as ground_demos: the look error measured on the group's separate groundings
            error = look_error([alone[q] for q in group])
            g = ground_with_others(
                programs[p],
                tasks[p].plan_set,
                [alone[q] for q in group[1:]],
                params,
                options.places,
                options.look_sigma_m,
                options.look_weight,
                options.beam,
                options.calibrate,
                error,
            )
            fused = {
                key[0]: np.asarray(v.xy_m)
                for key, v in fuse_instances([alone[q] for q in group], error=error).items()
            }
            pick, _ = score(d, _pick_points(g))
            rows.append(
                (
                    p,
                    k,
                    pick,
                    symbol_errors(d, _own_by_symbol(g)),
                    symbol_errors(d, fused),
                    _off_plate(g),
                )
            )
    return fig, rows


def _pick_points(g: Grounding) -> list[np.ndarray]:
    return [
        g.instances[g.step_keys[j]].mean_m for j, s in enumerate(g.plan) if s.looks_at == "object"
    ]


def _off_plate(g: Grounding) -> list[float]:
    """How far each instance's mean lies off the table (0 inside; m)."""
    rect = g.program.table.bounds_m
    out = []
    for belief in g.instances.values():
        x, y = belief.mean_m
        dx = max(rect[0] - x, 0.0, x - rect[2])
        dy = max(rect[1] - y, 0.0, y - rect[3])
        out.append(float(np.hypot(dx, dy)))
    return out


def group_report(
    out: Path,
    participants: list[str],
    jobs: int,
    ks: tuple[int, ...] = GROUP_KS,
    halves: bool = True,
) -> None:
    """Demonstrations of one figure grounded jointly as ``glide ground A B ...`` does: the
    fused map by symbol and each demonstration's grounded plan by pick order, k = 1 (alone)
    and every group size in ``ks``; with ``halves``, the same on two halves of the
    participants (each half's groups drawn from it alone)."""
    figures = sorted({d.name for p in participants for d in demo_dirs(out / p)})
    subsets: list[tuple[str, list[str]]] = [("all", participants)]
    if halves:
        subsets += [
            ("first half", participants[: len(participants) // 2]),
            ("second half", participants[len(participants) // 2 :]),
        ]
    for label, who in subsets:
        tasks = []
        for fig in figures:
            have = [q for q in who if (out / q / q / fig / "truth.json").exists()]
            if len(have) >= 2:
                tasks.append((fig, str(out), have, ks))
        start = time.perf_counter()
        with Pool(jobs) as pool:
            results = pool.map(_group_job, tasks, chunksize=1)
        wall = time.perf_counter() - start
        rows = []
        for k in (1, *ks):
            got = [r for _, rs in results for r in rs if r[1] == k]
            if not got:
                continue
            pick = np.concatenate([r[2] for r in got])
            own_sym = np.concatenate([r[3] for r in got])
            fused = np.concatenate([r[4] for r in got])
            off = np.concatenate([r[5] for r in got])
            rows.append(
                [
                    str(k),
                    str(len(pick)),
                    f"{np.mean(pick < 0.05):.3f}",
                    f"{np.mean(pick < 0.10):.3f}",
                    f"{np.mean(own_sym < 0.10):.3f}",
                    f"{np.mean(fused < 0.05):.3f}",
                    f"{np.mean(fused < 0.10):.3f}",
                    f"{100 * off.max():.1f}",
                ]
            )
        print(
            f"\nglide ground A B ... -p P ({label}: {len(who)} participants; each participant's "
            "trial grounded with the next k-1 who built the figure; shipped params.json; "
            f"{wall:.0f} s wall on {jobs} processes)"
        )
        print(
            table(
                rows,
                [
                    "k",
                    "picks",
                    "plan by pick <5 cm",
                    "plan by pick <10 cm",
                    "plan by symbol <10 cm",
                    "map by symbol <5 cm",
                    "map by symbol <10 cm",
                    "max off plate cm",
                ],
            )
        )


if __name__ == "__main__":
    main()
