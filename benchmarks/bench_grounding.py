"""Grounding benchmark on simulated demonstrations: accuracy, speed, robustness.

Run: ``python benchmarks/bench_grounding.py`` (``--demos N`` per setting, default 40;
``--is-samples 1000,10000,100000``: the sample counts of the ``is`` runs; ``--only 6,7``:
some parts only).

``--seed-offset N`` shifts every part's seeds by N (fresh demonstrations). Every
figure is measured in this run on the same seeded demonstrations (``glide
simulate``'s demonstrator, 60 Hz, round table of radius 0.6 m):

1. tower-5 at paper-like noise, and with searching glances and distractors: share of
   cubes localised within 10 cm (the k-th picked cube's instance against the true
   position of the k-th cube picked), median error, median time per demo, for
   ``exact`` (GLIDE's robust model), ``exact`` with the paper's likelihood, and the
   paper's importance sampling (``is``, by default with 1,000, 10,000 and 100,000
   samples: more samples buy accuracy at a proportional cost); the time ratio to
   ``exact``.
2. ``exact`` on T = 5,000 fixations and L = 10 actions: median of 20 runs.
3. sort-6 (720 plans) grounded through the plan graph: time, and how often the
   executed plan is identified (exactly, and up to renamings gaze cannot see).
4. Robustness: each switch of the robust model turned off in turn, on the setting
   that stresses it.
5. sort-8, sort-10 and sort-12 with the beam-search plan posterior (``--beam 10``;
   sort-10 and sort-12 are beyond the exact pass): accuracy, plan identification, time.
6. Searching glances: the hard simulator (before half of the picks one or two looks
   of 0.2-0.45 s at cubes still on the table and at three distractors), the robust
   model without glance segments (and without resampling), the robust model with plain
   glance segments (no look durations, no jump term) and GLIDE's robust model, also
   with a soft minimum look (``item_rise``, off by default), at 60 and 200 Hz, on this
   run's seeds and on fresh ones.
7. Any sample rate: tower-5 within 10 cm at 30, 60, 120, 200 and 250 Hz,
   paper-like and with hard glances, on two seed sets, and 60 Hz demos upsampled
   (linear interpolation) to 120 and 240 Hz. Paired: the simulator draws a demo's
   behaviour in continuous time before sampling it, so one seed is the same
   behaviour at every rate, and each rate's difference to 60 Hz is on the same
   demos, with a bootstrap 95% interval over demos (2,000 resamples). Models: GLIDE's
   robust model, and with the lagged-pair term (``segmentation.glances.lag_s`` 0.1 s,
   off by default).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.task.loading import load_task  # noqa: E402
from grounding.demos.scoring import partition  # noqa: E402
from grounding.demos.simulator import SimConfig, SimulatedDemo, simulate  # noqa: E402
from grounding.methods.exact import ground_exact  # noqa: E402
from grounding.methods.importance_sampling import ground_is  # noqa: E402
from grounding.model.params import PAPER, ROBUST, ModelParams, with_values  # noqa: E402
from grounding.model.plan_protocol import PlanSet, Step  # noqa: E402
from grounding.posterior.grounding_result import Grounding  # noqa: E402
from perception.fixations.program import FixationProgram  # noqa: E402
from perception.geometry.table import CircleTable  # noqa: E402

TABLE = CircleTable(0.6)
DOMAINS = ROOT / "domains"


def graph_of(domain: str, name: str) -> PlanSet:
    return load_task(
        DOMAINS / domain / "domain.pddl", DOMAINS / domain / "problems" / f"{name}.pddl"
    ).graph


#: Added to every part's first seed (``--seed-offset``).
SEED_OFFSET = 0


def demos(
    graph: PlanSet, config: SimConfig, n: int, seed0: int
) -> list[tuple[SimulatedDemo, FixationProgram]]:
    out = []
    for seed in range(seed0 + SEED_OFFSET, seed0 + SEED_OFFSET + n):
        rng = np.random.default_rng(seed)
        demo = simulate(graph.sample(rng), config, rng)
        ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
        out.append(
            (demo, FixationProgram(demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0))
        )
    return out


def pick_errors(result: Grounding, plan: tuple[Step, ...], targets: np.ndarray) -> list[float]:
    true_picks = [j for j, s in enumerate(plan) if s.looks_at == "object"]
    est_picks = [j for j, s in enumerate(result.plan) if s.looks_at == "object"]
    return [
        float(np.linalg.norm(result.instances[result.step_keys[je]].mean_m - targets[jt]))
        for jt, je in zip(true_picks, est_picks, strict=False)
    ]


def location_errors(result: Grounding, demo: SimulatedDemo) -> list[float]:
    out = []
    for key, belief in result.instances.items():
        if (
            all(result.plan[j].looks_at == "location" for j in belief.steps)
            and key[0] in demo.positions_m
        ):
            out.append(float(np.linalg.norm(belief.mean_m - demo.positions_m[key[0]])))
    return out


Method = Callable[[FixationProgram, PlanSet], Grounding]


def run(
    method: Method, graph: PlanSet, cases: list[tuple[SimulatedDemo, FixationProgram]]
) -> dict[str, float]:
    errs, locs, times, exact_plan, equivalent = [], [], [], 0, 0
    method(cases[0][1], graph)  # warm-up (imports, caches), untimed
    for demo, program in cases:
        start = time.perf_counter()
        result = method(program, graph)
        times.append(time.perf_counter() - start)
        errs += pick_errors(result, demo.plan, demo.targets_m)
        locs += location_errors(result, demo)
        exact_plan += [s.pddl for s in result.plan] == [s.pddl for s in demo.plan]
        equivalent += partition(result.plan) == partition(demo.plan)
    e = np.asarray(errs)
    return {
        "within10": float(np.mean(e < 0.10)),
        "within5": float(np.mean(e < 0.05)),
        "median_cm": float(np.median(e) * 100),
        "loc_median_cm": float(np.median(locs) * 100) if locs else float("nan"),
        "ms": statistics.median(times) * 1e3,
        "plan_exact": exact_plan / len(cases),
        "plan_equiv": equivalent / len(cases),
    }


def exact_with(params: ModelParams) -> Method:
    return lambda program, graph: ground_exact(program, graph, params)


def is_with(params: ModelParams, n_samples: int = 10_000) -> Method:
    return lambda program, graph: ground_is(program, graph, params, n_samples=n_samples, seed=0)


def accuracy(n: int, is_samples: list[int]) -> None:
    graph = graph_of("tower", "tower-5")
    settings = {
        "paper-like noise": SimConfig(),
        "glances + 3 distractors": SimConfig(glances=2, distractors=3),
    }
    methods = {
        "exact (robust)": exact_with(ROBUST),
        "exact (paper likelihood)": exact_with(PAPER),
    }
    for k in is_samples:
        methods[f"is (paper, {k:,} samples)"] = is_with(PAPER, k)
    rows = []
    for setting, config in settings.items():
        cases = demos(graph, config, n, 1000)
        results = {name: run(m, graph, cases) for name, m in methods.items()}
        base = results["exact (robust)"]["ms"]
        for name, r in results.items():
            rows.append(
                [
                    setting,
                    name,
                    f"{r['within10']:.1%}",
                    f"{r['within5']:.1%}",
                    f"{r['median_cm']:.2f}",
                    f"{r['ms']:.1f}",
                    f"{r['ms'] / base:.1f}x",
                ]
            )
    print(f"1. tower-5, {n} simulated demos per setting (5 cubes each)")
    header = ["setting", "method", "<10 cm", "<5 cm", "median cm", "ms/demo", "time vs exact"]
    print(table(rows, header))


def long_program() -> None:
    graph = graph_of("tower", "tower-5")
    config = SimConfig(dwell_s=(9.5, 10.5), outlier_burst_prob=0.3)  # T > 5,000
    [(demo, program)] = demos(graph, config, 1, 7)
    times = []
    for _ in range(20):
        start = time.perf_counter()
        result = ground_exact(program, graph, ROBUST)
        times.append(time.perf_counter() - start)
    errs = pick_errors(result, demo.plan, demo.targets_m)
    paper_times = []
    for _ in range(20):
        start = time.perf_counter()
        ground_exact(program, graph, PAPER)
        paper_times.append(time.perf_counter() - start)
    print(
        f"\n2. exact on T = {len(program)} fixations, L = {len(demo.plan)} actions (median of 20)"
    )
    print(
        f"   robust model {statistics.median(times) * 1e3:.2f} ms, paper likelihood "
        f"{statistics.median(paper_times) * 1e3:.2f} ms (a timing check: with 10 s dwells the "
        f"simulated gaze drifts far off the cube, so the pick errors, up to {max(errs) * 100:.0f} cm, "
        "are not a localisation figure)"
    )


def sort6(n: int) -> None:
    graph = graph_of("sort", "sort-6")
    cases = demos(graph, SimConfig(), n, 2000)
    r = run(exact_with(ROBUST), graph, cases)
    print(f"\n3. sort-6 ({graph.count()} plans) through the plan graph, {n} demos")
    print(
        f"   median {r['ms']:.1f} ms per demo; cubes within 10 cm {r['within10']:.1%}; "
        f"bins median error by name {r['loc_median_cm']:.1f} cm (bins of equal use may swap names)"
    )
    print(
        f"   executed plan identified: {r['plan_equiv']:.1%} up to renamings gaze cannot see "
        f"(same-colour cubes, bins of equal use), {r['plan_exact']:.1%} exactly"
    )


def beam(n: int, width: int = 10) -> None:
    rows = []
    for name, count in (("sort-8", n), ("sort-10", n), ("sort-12", max(n // 2, 2))):
        graph = graph_of("sort", name)
        cases = demos(graph, SimConfig(), count, 4000)
        r = run(lambda program, g: ground_exact(program, g, ROBUST, beam=width), graph, cases)
        agree = "-"
        if name == "sort-8":  # small enough for the exact pass: compare the MAP plans'
            # classes (plans of one class tie, so which one is listed first is arbitrary)
            same = [
                partition(ground_exact(p, graph, ROBUST, beam=width).plan)
                == partition(ground_exact(p, graph, ROBUST).plan)
                for _, p in cases
            ]
            agree = f"{np.mean(same):.0%}"
        rows.append(
            [
                name,
                f"{graph.count():,}",
                str(count),
                f"{r['within10']:.1%}",
                f"{r['plan_equiv']:.1%}",
                agree,
                f"{r['ms'] / 1e3:.2f}",
            ]
        )
    print(f"\n5. plan sets too large for the exact plan posterior: exact with --beam {width}")
    header = [
        "task",
        "plans",
        "demos",
        "cubes <10 cm",
        "plan up to renaming",
        "MAP class = exact's",
        "s/demo",
    ]
    print(table(rows, header))


def robustness(n: int) -> None:
    graph = graph_of("tower", "tower-5")
    glances = SimConfig(glances=2, distractors=3)
    glances_30 = glances.model_copy(update={"rate_hz": 30.0})
    stress: dict[str, tuple[str, SimConfig, dict[str, Any]]] = {
        "despike + outlier weight": (
            "outlier bursts",
            SimConfig(outlier_burst_prob=0.8),
            {"despike": False, "likelihood.outlier_weight": 0.0},
        ),
        "min_item_s": ("glances", glances, {"segmentation.min_item_s": 0.0}),
        "free_ends": ("glances", glances, {"segmentation.free_ends": None}),
        "trim": ("glances", glances, {"instances.trim": None}),
        "glance_weight": ("glances", glances, {"likelihood.glance_weight": 0.0}),
        "glances (segments)": ("glances", glances, {"segmentation.glances": None}),
        "glances.prob_before_place": (
            "glances",
            glances,
            {"segmentation.glances.prob_before_place": None},
        ),
        "jump_weight": ("30 Hz glances", glances_30, {"likelihood.jump_weight": 0.0}),
        "pair_weight_hz": ("30 Hz glances", glances_30, {"pair_weight_hz": None}),
        "resample_hz": ("200 Hz", SimConfig(rate_hz=200.0), {"resample_hz": None}),
        "likelihood=step": ("paper-like noise", SimConfig(), {"likelihood.kind": "paper"}),
        "tower_drift": ("tower drift", SimConfig(), {"instances.tower_drift": False}),
    }
    rows = []
    cache: dict[str, list[tuple[SimulatedDemo, FixationProgram]]] = {}
    full_cache: dict[str, dict[str, float]] = {}
    for switch, (setting, config, off) in stress.items():
        cases = cache.setdefault(setting, demos(graph, config, n, 3000))
        full = full_cache.setdefault(setting, run(exact_with(ROBUST), graph, cases))
        ablated = run(exact_with(with_values(ROBUST, off)), graph, cases)
        metric = "loc_median_cm" if switch == "tower_drift" else "within10"
        fmt = (lambda v: f"{v:.1f} cm") if metric == "loc_median_cm" else (lambda v: f"{v:.1%}")
        rows.append([switch, setting, fmt(full[metric]), fmt(ablated[metric])])
    print(
        f"\n4. robustness switches ({n} demos each; cubes within 10 cm, or building-area median error)"
    )
    print(table(rows, ["switch", "stressed by", "robust model", "switch off"]))


#: The robust model with plain glance segments: 60 Hz binning, but no look durations
#: (rising stages), glances of mean 0.3 s everywhere, no jump term, no per-second weights.
PLAIN_GLANCES = with_values(
    ROBUST,
    {
        "segmentation.glances.mean_s": 0.3,
        "segmentation.glances.prob_before_place": None,
        "segmentation.item_rise": None,
        "likelihood.jump_weight": 0.0,
        "pair_weight_hz": None,
    },
)
#: :data:`PLAIN_GLANCES` without glance segments and without resampling to 60 Hz.
NO_GLANCES = with_values(PLAIN_GLANCES, {"segmentation.glances": None, "resample_hz": None})
#: The robust model with lagged-pair terms in dwells (off by default: measured in part 7).
LAGGED = with_values(ROBUST, {"segmentation.glances.lag_s": 0.1})
#: The robust model with a soft minimum look (rising stages; off by default: part 6).
RISE = with_values(ROBUST, {"segmentation.item_rise": {"stages": 3}})
#: The hard simulator: searching glances as people search, three distractors.
HARD = SimConfig(glances=2, distractors=3)


def glances(n: int) -> None:
    graph = graph_of("tower", "tower-5")
    rows = []
    for seeds, seed0 in (("this run's", 1000), ("fresh", 7000)):
        for rate in (60.0, 200.0):
            for setting, config in (("paper-like", SimConfig()), ("hard glances", HARD)):
                cases = demos(graph, config.model_copy(update={"rate_hz": rate}), n, seed0)
                bare = run(exact_with(NO_GLANCES), graph, cases)
                mid = run(exact_with(PLAIN_GLANCES), graph, cases)
                robust = run(exact_with(ROBUST), graph, cases)
                rise = run(exact_with(RISE), graph, cases)
                rows.append(
                    [
                        setting,
                        f"{rate:g}",
                        f"{seeds} ({seed0 + SEED_OFFSET}..)",
                        f"{bare['within10']:.1%}",
                        f"{mid['within10']:.1%}",
                        f"{robust['within10']:.1%}",
                        f"{rise['within10']:.1%}",
                        f"{bare['within5']:.1%}",
                        f"{robust['within5']:.1%}",
                        f"{bare['ms']:.1f}",
                        f"{robust['ms']:.1f}",
                    ]
                )
    print(
        f"\n6. searching glances, tower-5, {n} demos per row: robust model without glance "
        "segments (no glances) -> with plain glance segments (plain) -> GLIDE's robust model"
    )
    header = ["setting", "Hz", "seeds", "<10 no glances", "<10 plain", "<10 robust"]
    header += ["<10 + rise", "<5 no glances"]
    print(table(rows, [*header, "<5 robust", "ms no glances", "ms robust"]))


def upsampled(
    cases: list[tuple[SimulatedDemo, FixationProgram]], factor: int
) -> list[tuple[SimulatedDemo, FixationProgram]]:
    """The same demos with their programs linearly interpolated ``factor`` times denser."""
    out = []
    for demo, program in cases:
        t = program.t_s
        fine = np.linspace(t[0], t[-1], (len(t) - 1) * factor + 1)
        xy = np.stack([np.interp(fine, t, program.table_xy_m[:, a]) for a in (0, 1)], axis=1)
        out.append((demo, FixationProgram(fine, xy, TABLE, "sim", len(fine), 0, 0)))
    return out


def hits_per_demo(
    method: Method, graph: PlanSet, cases: list[tuple[SimulatedDemo, FixationProgram]]
) -> tuple[np.ndarray, np.ndarray]:
    """Per demo: cubes within 10 cm, and cubes scored (arrays of shape ``(n,)``)."""
    hits, counts = [], []
    for demo, program in cases:
        e = np.asarray(pick_errors(method(program, graph), demo.plan, demo.targets_m))
        hits.append(int(np.sum(e < 0.10)))
        counts.append(e.shape[0])
    return np.asarray(hits), np.asarray(counts)


def paired_difference(
    hits: np.ndarray, base: np.ndarray, counts: np.ndarray, resamples: int = 2000
) -> tuple[float, float, float]:
    """Points (within 10 cm) of ``hits`` minus ``base`` on the same demos, with a
    bootstrap 95% interval over demos (``resamples`` draws, seeded)."""
    diff = hits - base
    point = float(diff.sum() / counts.sum() * 100)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, diff.shape[0], (resamples, diff.shape[0]))
    boot = diff[idx].sum(axis=1) / counts[idx].sum(axis=1) * 100
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return point, float(lo), float(hi)


#: The models of part 7 (the rate table).
RATE_MODELS: dict[str, ModelParams] = {
    "robust": ROBUST,
    "robust + lag": LAGGED,
}
#: Part 7's seed sets (first seeds; ``--seed-offset`` is added).
RATE_SEEDS = (5000, 6000)
RATES_HZ = (30.0, 60.0, 120.0, 200.0, 250.0)


def rates(n: int) -> None:
    graph = graph_of("tower", "tower-5")
    rows = []
    for setting, config in (("paper-like", SimConfig()), ("hard glances", HARD)):
        for seed0 in RATE_SEEDS:
            # the same seeds at every rate: the same behaviour, sampled at each rate
            figures: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
            for rate in RATES_HZ:
                cases = demos(graph, config.model_copy(update={"rate_hz": rate}), n, seed0)
                figures[f"{rate:g} Hz"] = {
                    name: hits_per_demo(exact_with(model), graph, cases)
                    for name, model in RATE_MODELS.items()
                }
                if rate == 60.0:
                    for factor in (2, 4):
                        up = upsampled(cases, factor)
                        figures[f"60 Hz upsampled x{factor}"] = {
                            name: hits_per_demo(exact_with(model), graph, up)
                            for name, model in RATE_MODELS.items()
                        }
            base = figures["60 Hz"]
            for name, f in figures.items():
                cells = [setting, f"{seed0 + SEED_OFFSET}..", name]
                for m in RATE_MODELS:
                    hits, counts = f[m]
                    cells.append(f"{hits.sum() / counts.sum():.1%}")
                    if name == "60 Hz":
                        cells.append("-")
                    else:
                        point, lo, hi = paired_difference(hits, base[m][0], counts)
                        cells.append(f"{point:+.1f} [{lo:+.1f}, {hi:+.1f}]")
                rows.append(cells)
    print(
        f"\n7. any sample rate, tower-5, {n} demos per row, paired: the same simulated "
        "behaviour sampled at each rate; within 10 cm, and points against 60 Hz on the "
        "same demos with a bootstrap 95% interval over demos"
    )
    header = ["setting", "seeds", "rate"]
    for m in RATE_MODELS:
        header += [m, "pts vs 60 Hz [95%]"]
    print(table(rows, header))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=40, help="demos per setting")
    parser.add_argument("--only", default=None, help="run only these parts, comma-separated (1-7)")
    parser.add_argument(
        "--seed-offset",
        type=int,
        default=0,
        help="added to every part's first seed (fresh demonstrations for held-out figures)",
    )
    parser.add_argument(
        "--is-samples",
        default="1000,10000,100000",
        help="sample counts of the is runs in part 1, comma-separated",
    )
    args = parser.parse_args()
    global SEED_OFFSET
    SEED_OFFSET = args.seed_offset
    parts = set(args.only.split(",")) if args.only else {str(i) for i in range(1, 8)}
    if "1" in parts:
        accuracy(args.demos, [int(k) for k in args.is_samples.split(",")])
    if "2" in parts:
        long_program()
    if "3" in parts:
        sort6(max(args.demos // 2, 5))
    if "4" in parts:
        robustness(max(args.demos // 2, 5))
    if "5" in parts:
        beam(max(args.demos // 8, 3))
    if "6" in parts:
        glances(args.demos)
    if "7" in parts:
        rates(args.demos)


if __name__ == "__main__":
    main()
