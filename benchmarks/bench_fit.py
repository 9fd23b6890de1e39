"""Recording fit: false warnings on recordings of their task, hits on recordings of another.

Run: ``python benchmarks/bench_fit.py [--gaipat DIR] [--seeds N] [--jobs J]``
(``DIR`` a copy of the GAIPAT data set, ``participants/`` and ``setup/`` inside; without
it, the simulated and Marker Mapper rows only).

Every recording is grounded as ``glide ground`` grounds it (the exact method, the task's
shipped ``params.json``, the problem's known places) and its fit
(:func:`grounding.report.recording_fit.recording_fit`) read:

* **real, positives**: each GAIPAT trial (``glide import gaipat``) against its own
  figure's problem;
* **real, other figure**: the same trial against two other figures' problems (the
  figures sorted by name, the next one and the third one on: different blocks, slots
  and step counts);
* **real, another kind**: the same trial against tower-3, tower-5 and sort-6 on the
  plate (``--table-rect 0,0,0.76,0.38``);
* **simulated**: ``glide simulate`` demos of tower-3, tower-4, tower-5 and sort-6 (seeds
  ``0..N-1``, 60 and 200 Hz, up to 2 searching glances per pick, a table of radius
  0.6 m), each against its own task (positives; split into groundings that are right,
  every step's end within 0.3 s of the truth, and wrong) and the three others;
* the Marker Mapper test recording (``tests/data/recordings/neon-surface``, another
  scene) against tower-3.

Printed: per group, how many warn and why, and the range of each figure; GAIPAT has
no instance that three steps look at, so for the tower check the real trials' own
place looks (each minus its slot's known place) are taken three at a time as looks at
one place; the margin
of each threshold over the most extreme positive; and, leave-one-participant-out, the
real positives that would warn if each threshold were set as the shipped ones are (a
quarter beyond the most extreme positive) from the other participants and the
simulated positives grounded right.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter, defaultdict
from dataclasses import dataclass
from multiprocessing import Pool
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.jobs.gaipat_trials import import_many  # noqa: E402
from glide_plan.jobs.ground_demo import ground  # noqa: E402
from glide_plan.task.loading import Task, load_task  # noqa: E402
from grounding.posterior.grounding_result import Grounding  # noqa: E402
from grounding.report import recording_fit as rf  # noqa: E402
from perception.geometry.table import CircleTable, RectTable, TableOutline  # noqa: E402
from perception.recordings.gaipat import participant_quality  # noqa: E402

DUPLO = ROOT / "domains" / "duplo" / "domain.pddl"
SIM_TASKS = {
    "tower-3": ROOT / "domains/tower/problems/tower-3.pddl",
    "tower-4": ROOT / "domains/tower/problems/tower-4.pddl",
    "tower-5": ROOT / "domains/tower/problems/tower-5.pddl",
    "sort-6": ROOT / "domains/sort/problems/sort-6.pddl",
}
OTHER_KIND = ("tower-3", "tower-5", "sort-6")
RATES_HZ = (60, 200)
PLATE = (0.0, 0.0, 0.76, 0.38)
MARGIN = 1.25
#: a simulated grounding is right when every step's segment ends this close to the truth
RIGHT_S = 0.3


@dataclass(frozen=True)
class Pair:
    """One recording against one task."""

    group: str
    who: str  # the participant (real), the demo (simulated)
    name: str
    fixations: Path
    domain: Path | None
    problem: Path
    table: tuple[float, ...]  # a radius, or a rectangle
    truth: Path | None = None


@dataclass(frozen=True)
class Figures:
    """A pair's fit figures."""

    pair: Pair
    dwells_per_step: float
    near_share: float
    off_line_m: float  # 0: no instance of three place steps
    reasons: tuple[str, ...]
    right: bool | None
    #: real trials against their own figure: the off-line distance of the trial's own
    #: looks, three consecutive place looks at a time, moved onto one place (each look
    #: minus its slot's known place and the removed gaze offset), m
    look_triples_m: tuple[float, ...] = ()


_TASKS: dict[tuple[str, str], Task] = {}


def _task(domain: Path | None, problem: Path) -> Task:
    key = (str(domain), str(problem))
    if key not in _TASKS:
        _TASKS[key] = load_task(domain, problem)
    return _TASKS[key]


def _outline(spec: tuple[float, ...]) -> TableOutline:
    if len(spec) == 1:
        return CircleTable(radius_m=spec[0])
    return RectTable((spec[0], spec[1], spec[2], spec[3]))


def reasons(dwells_per_step: float, share: float, off_line_m: float) -> tuple[str, ...]:
    """Which shipped thresholds the figures cross."""
    out = []
    if dwells_per_step > rf.MAX_DWELLS_PER_STEP:
        out.append("many dwells")
    if dwells_per_step < rf.MIN_DWELLS_PER_STEP:
        out.append("few dwells")
    if share < rf.MIN_NEAR_SHARE:
        out.append("gaze away")
    if off_line_m > rf.MAX_OFF_LINE_M:
        out.append("off line")
    return tuple(out)


def run_pair(pair: Pair) -> Figures:
    """Ground one pair and read its fit."""
    result = ground(_task(pair.domain, pair.problem), pair.fixations, _outline(pair.table))
    fit = rf.recording_fit(result.grounding)
    off = fit.off_line_m or 0.0
    why = reasons(fit.dwells_per_step, fit.near_share, off)
    assert bool(why) == bool(fit.warning), (pair.name, why, fit.warning)
    right = None
    if pair.truth is not None:
        truth = json.loads(pair.truth.read_text())
        ends = [s["t_end_s"] for s in sorted(truth["segments"], key=lambda s: s["step"])]
        got = [s.t_end_s for s in result.model.plan.steps]
        right = len(ends) == len(got) and all(
            abs(a - b) < RIGHT_S for a, b in zip(ends, got, strict=True)
        )
    triples: tuple[float, ...] = ()
    if pair.group == "real, own figure":
        triples = look_triples_m(result.grounding)
    return Figures(pair, fit.dwells_per_step, fit.near_share, off, why, right, triples)


def look_triples_m(g: Grounding) -> tuple[float, ...]:
    """Real looks at one place: each place look's error against its known slot (the
    removed gaze offset taken out), three consecutive ones at a time, as the looks of
    a tower of three levels without drift; the off-line distance of each triple (m)."""
    known = g.details.get("known_places") or {}
    offset = np.asarray(g.details.get("gaze_offset_m") or (0.0, 0.0), dtype=float)
    errors = [
        g.summary.mean_m[j] - offset - np.asarray(known[step.location]["xy_m"], dtype=float)
        for j, step in enumerate(g.plan)
        if step.looks_at == "location" and step.location in known
    ]
    out = []
    level = np.arange(3.0)
    design = np.stack([np.ones(3), level], axis=1)
    for i in range(len(errors) - 2):
        e = np.asarray(errors[i : i + 3])
        residual = e - design @ np.linalg.lstsq(design, e, rcond=None)[0]
        out.append(float(np.max(np.hypot(*residual.T))))
    return tuple(out)


def simulated_pairs(out: Path, seeds: int) -> list[Pair]:
    """Simulate the demos and pair each with every simulated task."""
    pairs = []
    for name, problem in SIM_TASKS.items():
        for rate in RATES_HZ:
            folder = out / f"{name}-{rate}"
            subprocess.run(
                [sys.executable, "-m", "glide_plan", "simulate", "-p", str(problem),
                 "--out", str(folder), "--count", str(seeds), "--rate", str(rate),
                 "--glances", "2", "--table-radius", "0.6"],
                check=True, capture_output=True, cwd=ROOT,
            )  # fmt: skip
            for demo in sorted(folder.glob("demo-*")):
                who = f"{name} {rate} Hz {demo.name}"
                for against, task_problem in SIM_TASKS.items():
                    own = against == name
                    pairs.append(
                        Pair(
                            "simulated, own task" if own else "simulated, another task",
                            who,
                            f"{who} against {against}",
                            demo / "fixations.csv",
                            None,
                            task_problem,
                            (0.6,),
                            demo / "truth.json" if own else None,
                        )
                    )
    return pairs


def real_pairs(gaipat: Path, out: Path) -> list[Pair]:
    """Import every GAIPAT trial and pair it with its figure, two others and other kinds."""
    done, skipped = import_many(gaipat / "participants", gaipat / "setup", out, DUPLO)
    for folder, why in skipped:
        print(f"skipped {folder}: {why}")
    trials = sorted(t.folder for t in done)
    by_figure: dict[str, Path] = {}
    for t in trials:
        by_figure.setdefault(t.name, t)
    figures = sorted(by_figure)
    pairs = []
    for t in trials:
        who, fig = t.parent.name, t.name
        fixations = t / "fixations.csv"
        pairs.append(
            Pair(
                "real, own figure", who, f"{who} {fig}", fixations, DUPLO, t / "problem.pddl", PLATE
            )
        )
        i = figures.index(fig)
        for other in sorted(
            {figures[(i + 1) % len(figures)], figures[(i + 3) % len(figures)]} - {fig}
        ):
            problem = by_figure[other] / "problem.pddl"
            pairs.append(
                Pair(
                    "real, another figure", who, f"{who} {fig} against {other}", fixations,
                    DUPLO, problem, PLATE,
                )
            )  # fmt: skip
        for kind in OTHER_KIND:
            pairs.append(
                Pair(
                    "real, another kind", who, f"{who} {fig} against {kind}", fixations, None,
                    SIM_TASKS[kind], PLATE,
                )
            )  # fmt: skip
    return pairs


def marker_mapper_pair(out: Path) -> Pair:
    """The Marker Mapper test recording imported, against tower-3."""
    folder = out / "neon-surface"
    subprocess.run(
        [sys.executable, "-m", "glide_plan", "import", "neon-surface",
         str(ROOT / "tests/data/recordings/neon-surface"), "--out", str(folder),
         "--surface-size", "0.6,0.4"],
        check=True, capture_output=True, cwd=ROOT,
    )  # fmt: skip
    return Pair(
        "Marker Mapper recording",
        "neon-surface",
        "neon-surface against tower-3",
        folder / "fixations.csv",
        None,
        SIM_TASKS["tower-3"],
        (0.0, 0.0, 0.6, 0.4),
    )


def _range(values: list[float], scale: float = 1.0) -> str:
    v = np.asarray(values) * scale
    return f"{v.min():.2f} / {np.median(v):.2f} / {v.max():.2f}"


def group_table(results: list[Figures]) -> None:
    """Per group: warnings, why, and the range of each figure."""
    groups: dict[str, list[Figures]] = defaultdict(list)
    for r in results:
        key = r.pair.group
        if r.right is not None:
            key += ", grounded right" if r.right else ", grounded wrong"
        groups[key].append(r)
    rows = []
    for key, rs in groups.items():
        why = Counter(x for r in rs for x in r.reasons)
        rows.append(
            [
                key,
                f"{sum(bool(r.reasons) for r in rs)}/{len(rs)}",
                ", ".join(f"{k} {n}" for k, n in sorted(why.items())) or "-",
                _range([r.dwells_per_step for r in rs]),
                _range([r.near_share for r in rs]),
                _range([r.off_line_m for r in rs], 100.0),
            ]
        )
    print(
        table(
            rows,
            [
                "recordings",
                "warn",
                "why",
                "dwells per step min/med/max",
                "gaze near min/med/max",
                "off line cm min/med/max",
            ],
        )
    )


def thresholds(positives: list[Figures]) -> dict[str, float]:
    """The thresholds as the shipped ones were set: a quarter beyond the extreme positive."""
    off = [r.off_line_m for r in positives]
    return {
        "max dwells per step": max(r.dwells_per_step for r in positives) * MARGIN,
        "min dwells per step": min(r.dwells_per_step for r in positives) / MARGIN,
        "min near share": min(r.near_share for r in positives) / MARGIN,
        "max off line m": max(off) * MARGIN if max(off) > 0 else float("inf"),
    }


def crosses(r: Figures, t: dict[str, float]) -> bool:
    """Whether ``r`` would warn under thresholds ``t``."""
    return (
        r.dwells_per_step > t["max dwells per step"]
        or r.dwells_per_step < t["min dwells per step"]
        or r.near_share < t["min near share"]
        or r.off_line_m > t["max off line m"]
    )


def main() -> None:
    """Ground every pair, print the rates, the margins and the leave-one-out check."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--gaipat", type=Path, default=None, help="the GAIPAT data set")
    parser.add_argument("--seeds", type=int, default=10, help="simulated demos per task and rate")
    parser.add_argument("--jobs", type=int, default=2, help="processes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        pairs = [*simulated_pairs(out / "sim", args.seeds), marker_mapper_pair(out)]
        if args.gaipat is not None:
            pairs += real_pairs(args.gaipat, out / "gaipat")
        with Pool(args.jobs) as pool:
            results = pool.map(run_pair, pairs, chunksize=4)
    print(
        f"recording fit: {len(results)} groundings; thresholds: dwells per step "
        f"{rf.MIN_DWELLS_PER_STEP:g}..{rf.MAX_DWELLS_PER_STEP:g}, gaze near an instance "
        f">= {rf.MIN_NEAR_SHARE:.0%} (within {rf.NEAR_RADIUS_M * 100:g} cm), looks off a "
        f"tower's line <= {rf.MAX_OFF_LINE_M * 100:g} cm"
    )
    group_table(results)
    for r in results:
        if r.reasons and (r.pair.group.endswith("own figure") or r.right is not None):
            print(f"   positive that warns: {r.pair.name} ({', '.join(r.reasons)})")
    mm = [r for r in results if r.pair.group == "Marker Mapper recording"]
    for r in mm:
        print(f"   {r.pair.name}: {', '.join(r.reasons) or 'no warning'}")
    real_pos = [r for r in results if r.pair.group == "real, own figure"]
    if real_pos:
        quality = participant_quality(args.gaipat / "setup")
        print(
            "\nreal looks at one place (each trial's place looks minus their slots and the "
            "gaze offset, three consecutive at a time): off line, cm"
        )
        rows = []
        for q in sorted({quality.get(r.pair.who, "?") for r in real_pos}):
            v = np.asarray(
                [x for r in real_pos if quality.get(r.pair.who, "?") == q for x in r.look_triples_m]
            )
            rows.append(
                [
                    q,
                    str(v.size),
                    " / ".join(f"{100 * x:.1f}" for x in np.quantile(v, [0.5, 0.95, 0.99, 1.0])),
                    f"{int(np.sum(v > rf.MAX_OFF_LINE_M))} ({np.mean(v > rf.MAX_OFF_LINE_M):.1%})",
                ]
            )
        print(
            table(
                rows,
                [
                    "calibration",
                    "triples",
                    "median / p95 / p99 / max",
                    f"over {rf.MAX_OFF_LINE_M * 100:g} cm",
                ],
            )
        )
    sim_right = [r for r in results if r.right]
    shipped = thresholds(real_pos + sim_right)
    print("\nthresholds set from these positives (real + simulated grounded right) x 1.25:")
    print("   " + ", ".join(f"{k} {v:.3g}" for k, v in shipped.items()))
    if real_pos:
        who = sorted({r.pair.who for r in real_pos})
        warned = []
        for p in who:
            t = thresholds([r for r in real_pos if r.pair.who != p] + sim_right)
            warned += [r.pair.name for r in real_pos if r.pair.who == p and crosses(r, t)]
        print(
            f"\nleave-one-participant-out ({len(who)} participants): {len(warned)} of "
            f"{len(real_pos)} real positives would warn"
            + (f" ({', '.join(warned)})" if warned else "")
        )


if __name__ == "__main__":
    main()
