"""Where the glances model misses: true against inferred step boundaries, per missed demo.

Run: ``python benchmarks/diagnose_glances.py --rate 200 --seed0 20000 --demos 60``
(``--paper-like``: without glances and distractors; ``--show N``: the first N missed
demos in full; ``--params FILE``: a model JSON instead of GLIDE's robust model).

``--rates 30,60,120,200,250``: instead, the same demos (one behaviour per seed, sampled at
each rate) grounded at every rate; prints, per demo that misses a cube at some rate, its
cubes within 10 cm at each rate, so a rate's own misses stand apart from the demo's.

Simulated tower-5 demos (``bench_grounding``'s hard glances: before half of the picks
one or two looks of 0.2-0.45 s at cubes still on the table and at three distractors)
are grounded with ``exact``. For each demo with a cube 10 cm or more off, it prints
each step's true look (start-end, s) against the inferred item segment, and the true
glances: a slip shows as inferred segments one step late (a glance taken for a look)
until a look is dropped or two are merged.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_grounding import HARD, demos, graph_of, pick_errors  # noqa: E402

from grounding.demos.simulator import SimConfig  # noqa: E402
from grounding.methods.exact import ground_exact  # noqa: E402
from grounding.model.params import ROBUST, ModelParams  # noqa: E402
from perception.fixations.labels import FixationLabel  # noqa: E402


def compare_rates(args: argparse.Namespace, params: ModelParams, rates_hz: list[float]) -> None:
    """Per demo, cubes within 10 cm at each rate (the same behaviour at every rate)."""
    base = SimConfig() if args.paper_like else HARD
    graph = graph_of("tower", "tower-5")
    hits: list[list[int]] = []
    picks: list[list[int]] = []
    for rate in rates_hz:
        row: list[int] = []
        count: list[int] = []
        config = base.model_copy(update={"rate_hz": rate})
        for demo, program in demos(graph, config, args.demos, args.seed0):
            e = np.asarray(
                pick_errors(ground_exact(program, graph, params), demo.plan, demo.targets_m)
            )
            row.append(int(np.sum(e < 0.10)))
            count.append(e.shape[0])
        hits.append(row)
        picks.append(count)
    table = np.asarray(hits)  # (rates, demos)
    counts = np.asarray(picks)
    print("seed    " + "  ".join(f"{r:>6g} Hz" for r in rates_hz))
    for i in np.flatnonzero((table < counts).any(axis=0)):
        print(f"{args.seed0 + i:<7d} " + "  ".join(f"{h:>9d}" for h in table[:, i]))
    shares = "  ".join(
        f"{r:g} Hz {t.sum() / c.sum():.1%}" for r, t, c in zip(rates_hz, table, counts, strict=True)
    )
    print(f"cubes within 10 cm (of {counts[0].sum()}): {shares}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rate", type=float, default=60.0, help="sample rate (Hz)")
    parser.add_argument("--seed0", type=int, default=20000, help="first seed")
    parser.add_argument("--demos", type=int, default=40, help="demos")
    parser.add_argument("--show", type=int, default=5, help="missed demos printed in full")
    parser.add_argument("--paper-like", action="store_true", help="no glances, no distractors")
    parser.add_argument("--params", type=Path, default=None, help="a model JSON file")
    parser.add_argument(
        "--rates", default=None, help="compare these rates (Hz, comma-separated) on the same demos"
    )
    args = parser.parse_args()
    params = ModelParams.model_validate_json(args.params.read_text()) if args.params else ROBUST
    if args.rates:
        compare_rates(args, params, [float(r) for r in args.rates.split(",")])
        return
    config = (SimConfig() if args.paper_like else HARD).model_copy(update={"rate_hz": args.rate})
    graph = graph_of("tower", "tower-5")
    errors: list[float] = []
    shown = missed = 0
    for i, (demo, program) in enumerate(demos(graph, config, args.demos, args.seed0)):
        result = ground_exact(program, graph, params)
        e = pick_errors(result, demo.plan, demo.targets_m)
        errors += e
        if max(e) < 0.10:
            continue
        missed += 1
        if shown >= args.show:
            continue
        shown += 1
        print(f"seed {args.seed0 + i}: pick errors (cm) {[round(x * 100, 1) for x in e]}")
        t = result.program.t_s
        for j, (a, b) in enumerate(result.step_bounds):
            _, start_s, end_s = demo.segments[j]
            print(
                f"  step {j} {demo.plan[j].looks_at:8s} true {start_s:6.2f}-{end_s:6.2f} s"
                f"  inferred {t[int(a)]:6.2f}-{t[int(b)]:6.2f} s"
            )
        glance = np.concatenate([[0], (demo.labels == FixationLabel.GLANCE).astype(int), [0]])
        edges = np.flatnonzero(np.diff(glance))
        runs = zip(edges[::2], edges[1::2], strict=True)
        spans = [f"{demo.t_s[a]:.2f}-{demo.t_s[b - 1]:.2f}" for a, b in runs]
        print(f"  true glance samples (runs, s): {', '.join(spans) or 'none'}")
    e_arr = np.asarray(errors)
    print(
        f"{args.rate:g} Hz, seeds {args.seed0}..{args.seed0 + args.demos - 1}: "
        f"{np.mean(e_arr < 0.10):.1%} of cubes within 10 cm; {missed} of {args.demos} demos "
        "with a cube 10 cm or more off"
    )


if __name__ == "__main__":
    main()
