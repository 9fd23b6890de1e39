"""Where GAIPAT's gaze at the pick falls short, from the labels (offline diagnostic only).

Run: ``python benchmarks/diagnose_gaipat.py --gaipat DIR [PARTICIPANT_FOLDER ...]``,
``DIR`` being a copy of the GAIPAT data set (``participants/`` and ``setup/`` inside);
the given participant folders (or folders of them), by default every participant in
``DIR/participants``, are imported with ``DIR/setup``. Nothing here is used at
grounding time: it reads the grasp events to measure the headroom of ideas before
they are built.

1. The oracle's misses (the median gaze in the 800 ms before a grasp 10 cm or more
   from the block, or no gaze there): what share has, earlier in the same step (from
   the previous release to the grasp), any sample within 10 cm / 5 cm of the block, a
   look of 3 consecutive samples within 5 cm of it, or 3 samples whose nearest block
   still in storage is it (within 5 cm); and what share has a sample within 5 cm of
   the block at any time before its grasp.
2. Per participant, how far the oracle's error is a constant offset or an affine map
   of the table: the oracle within 10 cm as is, with the participant's mean error
   removed, and with a least-squares affine correction (both fitted on the labels:
   ceilings, not methods).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from bench_gaipat import DOMAIN, gaipat_folder, grasp_times, participant_folders
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.jobs.demo_jobs import demo_dirs  # noqa: E402
from glide_plan.jobs.gaipat_trials import import_many  # noqa: E402
from grounding.demos.demo_folder import read_truth  # noqa: E402
from perception.fixations.program import read_fixations  # noqa: E402

#: The oracle's window before a grasp (s).
WINDOW_S = 0.8


def trial_rows(d: Path) -> list[dict[str, float | bool]]:
    """Per graded pick of one imported trial: the oracle's error and the headroom flags."""
    truth = read_truth(d / "truth.json")
    program = read_fixations(d / "fixations.csv", truth.table.outline())
    t, xy = program.t_s, program.table_xy_m
    ends = {s.step: s.t_end_s for s in truth.segments}
    origins = np.asarray([truth.targets_m[j] for j in range(0, len(truth.plan), 2)])
    rows: list[dict[str, float | bool]] = []
    for k, grasp_s in enumerate(grasp_times(truth)):
        if grasp_s is None:
            continue
        inside = (t >= grasp_s - WINDOW_S) & (t <= grasp_s)
        err = np.inf
        oracle = np.full(2, np.nan)
        if inside.any():
            oracle = np.median(xy[inside], axis=0)
            err = float(np.linalg.norm(oracle - origins[k]))
        start_s = ends.get(2 * k - 1, float(t[0])) if k > 0 else float(t[0])
        step = (t >= start_s) & (t <= grasp_s)
        dist = np.linalg.norm(xy[step] - origins[k], axis=1)
        near5 = dist < 0.05
        run3 = bool(near5.size >= 3 and (np.convolve(near5, np.ones(3), "valid") >= 3).any())
        still = origins[k:]
        nearest = np.zeros(0, dtype=bool)
        if step.any():
            gap = np.linalg.norm(xy[step][:, None, :] - still[None], axis=2)
            nearest = (gap.argmin(axis=1) == 0) & (gap.min(axis=1) < 0.05)
        before = np.linalg.norm(xy[t <= grasp_s] - origins[k], axis=1)
        rows.append(
            {
                "err": err,
                "has_gaze": bool(inside.any()),
                "step10": bool((dist < 0.10).any()),
                "step5": bool(near5.any()),
                "run3": run3,
                "nearest3": int(nearest.sum()) >= 3,
                "before5": bool((before < 0.05).any()),
                "ox": float(origins[k][0]),
                "oy": float(origins[k][1]),
                "ex": float(oracle[0] - origins[k][0]),
                "ey": float(oracle[1] - origins[k][1]),
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--gaipat",
        type=Path,
        required=True,
        metavar="DIR",
        help="the GAIPAT data set (participants/ and setup/ inside)",
    )
    parser.add_argument(
        "participants",
        nargs="*",
        type=Path,
        help="participant folders (default: every one in DIR/participants)",
    )
    args = parser.parse_args()
    gaipat = gaipat_folder(args.gaipat)
    roots = [p for f in args.participants for p in participant_folders(f)] or participant_folders(
        gaipat / "participants"
    )
    setup = gaipat / "setup"
    by_who: dict[str, list[dict[str, float | bool]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for root in roots:
            folder = Path(tmp) / root.name
            import_many(root, setup, folder, DOMAIN)
            by_who[root.name] = [r for d in demo_dirs(folder) for r in trial_rows(d)]
    rows = [r for rs in by_who.values() for r in rs]
    misses = [r for r in rows if not float(r["err"]) < 0.10]
    n = len(misses)
    print(f"GAIPAT: {len(by_who)} participants, {len(rows)} graded picks")
    print(
        f"oracle (median gaze in the {WINDOW_S:.1f} s before the grasp) misses {n} "
        f"({n / len(rows):.1%}); {sum(not r['has_gaze'] for r in misses)} of them have no gaze "
        "in the window"
    )
    flags = [
        ("any sample within 10 cm earlier in the step", "step10"),
        ("any sample within 5 cm earlier in the step", "step5"),
        ("3 consecutive samples within 5 cm in the step", "run3"),
        ("3 samples in the step nearest to it of the blocks in storage", "nearest3"),
        ("any sample within 5 cm at any time before its grasp", "before5"),
    ]
    print(
        table(
            [
                [
                    what,
                    str(sum(bool(r[key]) for r in misses)),
                    f"{np.mean([bool(r[key]) for r in misses]):.2f}",
                ]
                for what, key in flags
            ],
            ["the oracle's misses with ...", "picks", "share"],
        )
    )
    out = []
    for who, rs in sorted(by_who.items()):
        seen = [r for r in rs if r["has_gaze"]]
        e = np.array([[r["ex"], r["ey"]] for r in seen])
        o = np.array([[r["ox"], r["oy"], 1.0] for r in seen])
        raw = np.linalg.norm(e, axis=1)
        shifted = np.linalg.norm(e - e.mean(axis=0), axis=1)
        coef, *_ = np.linalg.lstsq(o, e, rcond=None)
        affine = np.linalg.norm(e - o @ coef, axis=1)
        allp = len(rs)
        out.append(
            [
                who,
                str(allp),
                f"{1 - len(seen) / allp:.2f}",
                f"{np.sum(raw < 0.10) / allp:.2f}",
                f"{np.sum(shifted < 0.10) / allp:.2f}",
                f"{np.sum(affine < 0.10) / allp:.2f}",
                f"{e.mean(axis=0)[0] * 100:+.1f}, {e.mean(axis=0)[1] * 100:+.1f}",
                f"{e.std(axis=0)[0] * 100:.1f}, {e.std(axis=0)[1] * 100:.1f}",
            ]
        )
    print("\nper participant: the oracle within 10 cm (all picks), and with labelled corrections")
    print(
        table(
            out,
            [
                "participant",
                "picks",
                "no gaze in window",
                "oracle",
                "- mean offset",
                "- affine",
                "mean error x, y (cm)",
                "sd x, y (cm)",
            ],
        )
    )


if __name__ == "__main__":
    main()
