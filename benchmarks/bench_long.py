"""Long recordings: whole-process CPU and peak RSS of ``glide ground`` at T = 100k, 250k, 500k.

Run: ``python benchmarks/bench_long.py`` (``--repeat N`` runs per figure, median;
``--quick``: one run each, T = 100k and 500k only).

Three recordings of tower-5 (its example, linearly interpolated in time on its
on-table samples, written with 7 decimals), each grounded by a fresh ``glide ground``
process (CPU user + system and ``ru_maxrss`` of the child, from
``resource.getrusage(RUSAGE_CHILDREN)``; medians of ``--repeat`` runs, the largest
peak):

1. **60 Hz**: the example's timeline stretched so that T samples at 60 Hz cover it
   (500,000 samples: 2.3 hours). The robust model's 60 Hz binning keeps every
   sample, so the segmentation runs over all T: the case the memory layout is for.
2. **dense**: T samples over the example's own 11 s (45 kHz at 500,000). The robust
   model bins it to 60 Hz (about 650 samples): reading the CSV dominates.
3. **dense, paper model** (``--params`` with the paper's model: no binning, the
   plain segment chain over all T).

Peers in the same run: ``python -c pass`` and ``import numpy`` (start-up floors,
whole process), and the segmentation of each 60 Hz program, each in a fresh process
(in-process CPU of the pass, median of ``--repeat``; the process's peak RSS):
GLIDE's pass (:mod:`grounding.segmentation.segment_graph`: blocked cumulative log-sum-exp
(:mod:`grounding.segmentation.log_cumsum`), the prior count on scaled linear rows, checkpointed
rows), the same pass with sequential kernels (numpy's
``logaddexp.accumulate``, the count in the log domain), and a plain numpy forward +
Viterbi over the same segment graph (``plain_forward_viterbi`` below: one sequential
log-sum-exp and one max accumulate per node, every row kept, no minimum durations,
no prior count, no checkpoints): the floor of the arithmetic the MAP path needs with
numpy's own accumulate. Last, what an event formulation would compress (runs where
the gaze stays put, each run one state: approximate, since a step boundary could not
fall inside a run), on the tower-5 example and on the longest 60 Hz recording: not
built, since a real 60 Hz program hardly compresses. Targets: T = 500,000 in <= 2.5 s
CPU and <= 250 MB.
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

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
PY = sys.executable
_SCRIPT = Path(PY).parent / "glide"
GLIDE = [str(_SCRIPT)] if _SCRIPT.exists() else [PY, "-m", "glide_plan"]
TASK = [
    "--domain",
    "domains/tower/domain.pddl",
    "--problem",
    "domains/tower/problems/tower-5.pddl",
    "--table-radius",
    "0.6",
]
EXAMPLE = ROOT / "examples" / "tower-5" / "fixations.csv"


def write_recording(path: Path, n: int, rate_hz: float | None) -> None:
    """Tower-5's example as ``n`` samples: at ``rate_hz`` (stretched), or over its 11 s."""
    src = np.genfromtxt(EXAMPLE, delimiter=",", names=True)
    ok = np.isfinite(src["x"]) & np.isfinite(src["y"])
    t0, t1 = float(src["t"][0]), float(src["t"][-1])
    if rate_hz is None:
        t_out = np.linspace(t0, t1, n)
        t_src = t_out
    else:
        t_out = np.arange(n) / rate_hz
        t_src = t0 + t_out * (t1 - t0) / t_out[-1]
    x = np.interp(t_src, src["t"][ok], src["x"][ok])
    y = np.interp(t_src, src["t"][ok], src["y"][ok])
    with path.open("w") as f:
        f.write("t,x,y\n")
        np.savetxt(f, np.column_stack([t_out, x, y]), fmt=["%.7f", "%.5f", "%.5f"], delimiter=",")


def whole_process(cmd: list[str], repeat: int) -> tuple[float, float]:
    """Median CPU seconds and the largest peak RSS (MB) of ``repeat`` fresh processes."""
    probe = (
        "import resource, subprocess, sys, json\n"
        "p = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "r = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
        "print(json.dumps([r.ru_utime + r.ru_stime, r.ru_maxrss / 1024, p.returncode, "
        "p.stderr[-400:]]))\n"
    )
    times, peaks = [], []
    for _ in range(repeat):
        done = subprocess.run([PY, "-c", probe, *cmd], capture_output=True, text=True, cwd=ROOT)
        seconds, rss, code, err = json.loads(done.stdout)
        if code != 0:
            raise SystemExit(f"{' '.join(cmd)} failed ({code}): {err}")
        times.append(seconds)
        peaks.append(rss)
    return statistics.median(times), max(peaks)


def plain_forward_viterbi(
    g: list[np.ndarray], f: list[np.ndarray], enters: list[np.ndarray], preds: list[tuple[int, ...]]
) -> tuple[float, float]:
    """The bare forward and Viterbi passes over a segment graph (every row kept).

    Node i spanning ``[a, b]`` scores ``f[i][b] - g[i][a]``, entering at ``a`` scores
    ``enters[i][a - 1]``; nodes without preds may start at 0; the last node ends
    at the last fixation. Returns ``(log Z, best score)``.
    """
    t_len = g[0].shape[0]
    ends_sum: list[np.ndarray] = []
    ends_max: list[np.ndarray] = []
    for i, ps in enumerate(preds):
        s_sum = np.full(t_len, -np.inf)
        s_max = np.full(t_len, -np.inf)
        if not ps:
            s_sum[0] = s_max[0] = 0.0
        for p in ps:
            s_sum[1:] = np.logaddexp(s_sum[1:], ends_sum[p][:-1] + enters[i])
            s_max[1:] = np.maximum(s_max[1:], ends_max[p][:-1] + enters[i])
        ends_sum.append(np.logaddexp.accumulate(s_sum - g[i]) + f[i])
        ends_max.append(np.maximum.accumulate(s_max - g[i]) + f[i])
    return float(ends_sum[-1][-1]), float(ends_max[-1][-1])


def _segment_graph(path: Path) -> tuple[int, list[Any]]:
    """The 60 Hz program of ``path`` as ``glide ground`` segments it: T and its graph."""
    import grounding.segmentation.glances as glances
    from glide_plan.task.loading import load_task
    from grounding.methods.step_segments import roles_by_step, segment_for
    from grounding.model.likelihood import pair_loglik, per_second
    from grounding.model.params import ROBUST
    from grounding.model.preparation import prepare
    from grounding.segmentation.segment_options import SegmentationOptions
    from perception.fixations.program import read_fixations
    from perception.geometry.table import CircleTable

    task = load_task(ROOT / TASK[1], ROOT / TASK[3], None)
    params = task.params_for("exact")
    assert params == ROBUST and params.pair_weight_hz is not None
    program = prepare(read_fixations(path, CircleTable(0.6)), params)
    xy = program.table_xy_m
    pairs = per_second(
        pair_loglik(xy, program.table.d_max_m, params.likelihood),
        program.t_s,
        params.pair_weight_hz,
    )
    length = min(task.plan_set.plan_lengths())
    free = params.segmentation.free_ends
    assert free is not None
    captured: list[Any] = []

    class Capture:
        def __init__(self, nodes: list[Any]) -> None:
            captured.extend(nodes)
            raise _Captured

    real = glances.GraphPass
    glances.GraphPass = Capture  # type: ignore[assignment, misc]
    try:
        options = SegmentationOptions(
            free_ends=True, min_item_s=params.segmentation.min_item_s, item_bonus=None,
            trans_bonus=None, min_head_s=free.min_head_s, t0_s=program.t0_s,
        )  # fmt: skip
        segment_for(
            params, pairs, length, program.t_s, options, xy, program.table.d_max_m,
            roles_by_step(task.plan_set, length),
        )  # fmt: skip
    except _Captured:
        pass
    finally:
        glances.GraphPass = real  # type: ignore[misc]
    return len(program), captured


class _Captured(Exception):
    """The segment graph was built (raised to stop before it runs)."""


def segmentation_child(path: Path, which: str, repeat: int) -> None:
    """In this process: CPU of one segmentation of ``path`` (median), peak RSS; JSON."""
    import resource

    import grounding.segmentation.segment_graph as segment_graph

    t_len, nodes = _segment_graph(path)
    if which == "glide-sequential":  # numpy's accumulate, the count in the log domain

        def sequential(x: np.ndarray, out: np.ndarray) -> np.ndarray:
            return np.logaddexp.accumulate(x, out=out)

        segment_graph.log_cumsum_exp = sequential  # type: ignore[assignment]
        segment_graph.GraphPass._count_is_linear = lambda self: False  # type: ignore[method-assign]
    if which == "plain":
        g = [n.g for n in nodes]
        f = [n.f for n in nodes]
        enters = [n.enters for n in nodes]
        preds = [n.preds for n in nodes]

        def run() -> object:
            return plain_forward_viterbi(g, f, enters, preds)
    else:

        def run() -> object:
            return segment_graph.GraphPass(nodes)

    times = []
    for _ in range(repeat):
        start = time.process_time()
        run()
        times.append(time.process_time() - start)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps([t_len, len(nodes), statistics.median(times), peak]))


def segmentation_vs_plain(path: Path, repeat: int) -> list[str]:
    """GLIDE's segmentation of ``path`` (blocked and sequential kernels) and the plain passes.

    Each in a fresh process: in-process CPU (median of ``repeat``) and the process's
    peak RSS (the program, its graph's score rows, and the pass's own rows).
    """
    got = {}
    for which in ("glide", "glide-sequential", "plain"):
        cmd = [PY, __file__, "--segmentation-child", str(path), which, str(repeat)]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if done.returncode != 0:
            raise SystemExit(f"segmentation child failed: {done.stderr[-400:]}")
        got[which] = json.loads(done.stdout)
    t_len, n_nodes = got["glide"][0], got["glide"][1]
    glide_s, glide_mb = got["glide"][2:]
    seq_s = got["glide-sequential"][2]
    plain_s, plain_mb = got["plain"][2:]
    return [
        f"{t_len:,}",
        str(n_nodes),
        f"{glide_s:.2f}",
        f"{glide_mb:.0f}",
        f"{seq_s:.2f}",
        f"{plain_s:.2f}",
        f"{plain_mb:.0f}",
        f"{glide_s / plain_s:.2f}",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--quick", action="store_true", help="one run each, T = 100k and 500k")
    parser.add_argument("--segmentation-child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.segmentation_child:
        path, which, times = args.segmentation_child
        segmentation_child(Path(path), which, int(times))
        return
    repeat = 1 if args.quick else args.repeat
    sizes = [100_000, 500_000] if args.quick else [100_000, 250_000, 500_000]
    rows = []
    floors = [("python -c pass", [PY, "-c", "pass"]), ("import numpy", [PY, "-c", "import numpy"])]
    for name, cmd in floors:
        seconds, rss = whole_process(cmd, repeat)
        rows.append([name + " (floor)", "", "", f"{seconds:.3f}", f"{rss:.0f}", "", ""])
    seg_rows = []
    run_rows: list[list[str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paper = folder / "paper.json"
        from grounding.model.params import PAPER

        paper.write_text(PAPER.model_dump_json())
        for n in sizes:
            slow, dense = folder / f"slow{n}.csv", folder / f"dense{n}.csv"
            write_recording(slow, n, 60.0)
            write_recording(dense, n, None)
            cases = [
                ("60 Hz", slow, []),
                ("dense", dense, []),
                ("dense, paper model", dense, ["--params", str(paper)]),
            ]
            for name, path, extra in cases:
                cmd = [*GLIDE, "ground", str(path), *TASK, *extra, "--out", str(folder / "g.json")]
                seconds, rss = whole_process(cmd, repeat)
                target = n == 500_000
                met = "met" if seconds <= 2.5 and rss <= 250 else "NOT MET"
                rows.append(
                    [
                        name,
                        f"{n:,}",
                        f"{n / 60 / 3600:.2f} h" if name == "60 Hz" else "11 s",
                        f"{seconds:.2f}",
                        f"{rss:.0f}",
                        "<= 2.5 s, <= 250 MB" if target else "",
                        met if target else "",
                    ]
                )
                print(" ".join(rows[-1]), file=sys.stderr, flush=True)
            seg_rows.append([f"{n:,}", *segmentation_vs_plain(slow, repeat)])
            print(" ".join(seg_rows[-1]), file=sys.stderr, flush=True)
            if n == sizes[-1]:
                run_rows = [runs_row("tower-5 example (60 Hz)", EXAMPLE)]
                run_rows.append(runs_row(f"60 Hz, T = {n:,}", slow))
    print(f"\n1. glide ground tower-5, whole process (median CPU of {repeat}, largest peak RSS)")
    print(table(rows, ["recording", "samples", "duration", "CPU s", "peak MB", "target", ""]))
    print(
        f"\n2. The segmentation alone (60 Hz recordings, in-process CPU, median of {repeat}; "
        "peak RSS of its process), against the plain numpy forward + Viterbi over the same "
        "graph (peer: sequential logaddexp.accumulate, every row kept); 'sequential kernels': "
        "GLIDE's pass with the sequential accumulate and the log-domain count"
    )
    print(
        table(
            seg_rows,
            [
                "samples",
                "T after binning",
                "graph nodes",
                "GLIDE s",
                "GLIDE MB",
                "sequential kernels s",
                "plain s",
                "plain MB",
                "GLIDE/plain",
            ],
        )
    )
    print(
        "\n3. The event formulation, not built: samples grouped into runs where the gaze "
        "stays put (each run one state), how many runs a program would have"
    )
    print(
        table(
            run_rows,
            ["program", "samples", "steps < 2 mm joined", "runs within 5 mm", "within 1 cm"],
        )
    )


def runs_row(name: str, path: Path) -> list[str]:
    """How far a program compresses into runs: consecutive steps under 2 mm, or runs
    that stay within 5 mm / 1 cm of their first sample (greedy)."""
    from perception.fixations.program import read_fixations
    from perception.geometry.table import CircleTable

    xy = read_fixations(path, CircleTable(0.6)).table_xy_m
    steps = np.hypot(*np.diff(xy, axis=0).T)

    def within(radius_m: float) -> int:
        count, i = 0, 0
        while i < len(xy):
            far = np.flatnonzero(np.hypot(*(xy[i : i + 5000] - xy[i]).T) > radius_m)
            i += int(far[0]) if far.size else min(5000, len(xy) - i)
            count += 1
        return count

    joined = int((steps >= 0.002).sum()) + 1
    return [name, f"{len(xy):,}", f"{joined:,}", f"{within(0.005):,}", f"{within(0.01):,}"]


if __name__ == "__main__":
    main()
