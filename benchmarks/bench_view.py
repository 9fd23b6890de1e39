"""``glide view`` on long recordings: file size, wall and CPU time, peak RSS.

Run: ``python benchmarks/bench_view.py`` (``--repeat N`` runs per figure, median;
``--minutes M`` the long recording's length, default 10; ``--baseline-rev REV`` the
writer to compare with, default ``bc50b55``, the one that held every message in
memory and rebuilt the whole trail mask for each sample).

Tower-5's example stretched to 200 Hz recordings (its on-table samples linearly
interpolated in time, plus 5 mm of Gaussian gaze noise per axis, ``--noise-m``, seeded),
each grounded once by ``glide ground``, then viewed by fresh ``glide view`` processes
(CPU user + system and ``ru_maxrss`` of the child, from
``resource.getrusage(RUSAGE_CHILDREN)``, and wall time; medians of ``--repeat`` runs,
the largest peak):

1. **1 minute** (12,000 samples): the baseline writer (``REV``'s source tree, extracted
   with ``git archive``), this tree's writer at its default ``--gaze-hz 30``, and at
   ``--gaze-hz 200`` (every sample drawn); the ratio is baseline / this tree.
2. **M minutes** (``200 * 60 * M`` samples; 120,000 at the default 10): this tree's
   writer, at ``--gaze-hz 30`` and, with ``--all-samples``, at 200. Target: under 50 MB.

Each file is checked with the ``mcap`` reader's summary: messages per topic and the
span of the log times, which must cover the recording. Run it under a memory limit
(``ulimit -v 8000000``): the baseline's memory grows with the recording.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from bench_long import EXAMPLE, ROOT, TASK
from common import extract_tree, table

PY = sys.executable
PROBE = (
    "import json, resource, subprocess, sys, time\n"
    "start = time.perf_counter()\n"
    "p = subprocess.run(sys.argv[2:], capture_output=True, text=True, cwd=sys.argv[1])\n"
    "wall = time.perf_counter() - start\n"
    "r = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(json.dumps([wall, r.ru_utime + r.ru_stime, r.ru_maxrss / 1024, p.returncode,\n"
    "                  p.stderr[-400:]]))\n"
)


def write_recording(path: Path, n: int, rate_hz: float, noise_m: float, seed: int = 0) -> None:
    """Tower-5's example stretched to ``n`` samples at ``rate_hz``, with gaze noise.

    The example's on-table samples are interpolated linearly in time over the stretched
    timeline, and Gaussian noise of ``noise_m`` metres per axis is added to every
    sample (a smooth interpolated path would compress far better than real gaze).
    """
    src = np.genfromtxt(EXAMPLE, delimiter=",", names=True)
    ok = np.isfinite(src["x"]) & np.isfinite(src["y"])
    t0, t1 = float(src["t"][0]), float(src["t"][-1])
    t_out = np.arange(n) / rate_hz
    t_src = t0 + t_out * (t1 - t0) / t_out[-1]
    rng = np.random.default_rng(seed)
    x = np.interp(t_src, src["t"][ok], src["x"][ok]) + rng.normal(0, noise_m, n)
    y = np.interp(t_src, src["t"][ok], src["y"][ok]) + rng.normal(0, noise_m, n)
    with path.open("w") as f:
        f.write("t,x,y\n")
        np.savetxt(f, np.column_stack([t_out, x, y]), fmt=["%.5f", "%.5f", "%.5f"], delimiter=",")


def run(tree: Path, args: list[str], repeat: int) -> tuple[float, float, float]:
    """Median wall and CPU seconds and the largest peak RSS (MB) of ``glide ARGS``."""
    walls, cpus, peaks = [], [], []
    for _ in range(repeat):
        cmd = [PY, "-c", PROBE, str(tree), PY, "-m", "glide_plan", *args]
        env = {**os.environ, "PYTHONPATH": str(tree)}
        done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
        if done.returncode != 0 or not done.stdout.strip():
            raise SystemExit(f"glide {' '.join(args)} failed: {done.stderr[-400:]}")
        wall, cpu, rss, code, err = json.loads(done.stdout)
        if code != 0:
            raise SystemExit(f"glide {' '.join(args)} failed ({code}): {err}")
        walls.append(wall)
        cpus.append(cpu)
        peaks.append(rss)
    return statistics.median(walls), statistics.median(cpus), max(peaks)


def summary(path: Path) -> tuple[int, float, dict[str, int]]:
    """Messages, span of log times (s) and messages per topic, from the file's summary."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        s = make_reader(f).get_summary()
    assert s is not None and s.statistics is not None, f"{path}: no summary section"
    stats = s.statistics
    per_topic = {
        s.channels[cid].topic: n for cid, n in sorted(stats.channel_message_counts.items())
    }
    span = (stats.message_end_time - stats.message_start_time) / 1e9
    return stats.message_count, span, per_topic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (median)")
    parser.add_argument("--minutes", type=float, default=10.0, help="the long recording (min)")
    parser.add_argument("--baseline-rev", default="bc50b55", help="the writer to compare with")
    parser.add_argument(
        "--all-samples", action="store_true", help="also view the long one at --gaze-hz 200"
    )
    parser.add_argument(
        "--noise-m", type=float, default=0.005, help="gaze noise per axis (m; default 5 mm)"
    )
    args = parser.parse_args()
    rows: list[list[str]] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        base = extract_tree(
            args.baseline_rev, tmp / "base", ROOT, ["glide_plan", "grounding", "perception"]
        )
        cases = [("1 min", 1.0), (f"{args.minutes:g} min", args.minutes)]
        results: dict[tuple[str, str], tuple[float, float, float, int]] = {}
        for name, minutes in cases:
            n = round(200 * 60 * minutes)
            rec = tmp / f"rec-{n}.csv"
            write_recording(rec, n, 200.0, args.noise_m)
            grounded = tmp / f"grounded-{n}.json"
            wall, cpu, rss = run(ROOT, ["ground", str(rec), *TASK, "--out", str(grounded)], 1)
            rows.append([name, f"{n:,}", "glide ground", f"{wall:.2f}", f"{cpu:.2f}",
                         f"{rss:.0f}", "", "", ""])  # fmt: skip
            writers = [("this tree", ROOT, "30"), ("this tree", ROOT, "200")]
            if minutes == 1.0:
                writers.insert(0, (f"baseline {args.baseline_rev}", base, ""))
            elif not args.all_samples:
                writers = writers[:1]
            for who, tree, hz in writers:
                out = tmp / f"view-{n}-{who[:4]}-{hz}.mcap"
                view = ["view", str(grounded), "--fixations", str(rec), "--out", str(out)]
                if hz:
                    view += ["--gaze-hz", hz]
                wall, cpu, rss = run(tree, view, args.repeat)
                size = out.stat().st_size
                count, span, per_topic = summary(out)
                assert span >= 0.99 * 60 * minutes, f"{out}: spans {span:.1f} s only"
                results[(name, f"{who} {hz}")] = (wall, cpu, rss, size)
                label = f"{who} (--gaze-hz {hz})" if hz else f"{who} (every sample)"
                rows.append([name, f"{n:,}", label, f"{wall:.2f}", f"{cpu:.2f}", f"{rss:.0f}",
                             f"{size / 1e6:.1f}", f"{count:,}", f"{span:.0f}"])  # fmt: skip
                print(f"{name} {label}: {per_topic}", file=sys.stderr)
    header = ["recording", "samples", "writer", "wall s", "CPU s", "peak MB", "file MB",
              "messages", "span s"]  # fmt: skip
    print(table(rows, header))
    b = results[("1 min", f"baseline {args.baseline_rev} ")]
    for hz in ("30", "200"):
        t = results[("1 min", f"this tree {hz}")]
        print(
            f"1 min, baseline / this tree (--gaze-hz {hz}): wall {b[0] / t[0]:.1f}x, "
            f"CPU {b[1] / t[1]:.1f}x, peak RSS {b[2] / t[2]:.1f}x, file {b[3] / t[3]:.1f}x"
        )
    long = results[(f"{args.minutes:g} min", "this tree 30")]
    verdict = "met" if long[3] < 50e6 else "NOT met"
    print(f"{args.minutes:g} min at 200 Hz: {long[3] / 1e6:.1f} MB (target < 50 MB: {verdict})")


if __name__ == "__main__":
    main()
