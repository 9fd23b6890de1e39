"""Corpus benchmark: glide evaluate serially, on a local Dask cluster, on a started one.

Run: ``python benchmarks/bench_corpus.py`` (``--demos N``, default 16;
``--task sort-6``; needs ``pip install -e '.[cluster]'``).

Simulates N demonstrations of the task (``glide simulate --count N``), then runs
``glide evaluate DEMOS --json --grounded-dir OUT`` three ways, each as a fresh
process, wall-clock seconds (the point of a cluster), in this run:

1. serially in one process;
2. ``--dask``: a local cluster of one worker process per core (``os.cpu_count()``);
3. ``--scheduler tcp://127.0.0.1:PORT`` against ``dask scheduler`` and
   ``dask worker`` processes this script starts (as a user would on a cluster),
   one worker per core, one thread each.

The JSON summaries and every grounded.json must be identical to the serial run's.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import table

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
_SCRIPT = Path(PY).parent / "glide"
GLIDE = [str(_SCRIPT)] if _SCRIPT.exists() else [PY, "-m", "glide_plan"]
_DASK = Path(PY).parent / "dask"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run(args: list[str]) -> tuple[float, str]:
    start = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed: {done.stderr[-500:]}")
    return seconds, done.stdout


def same_tree(a: Path, b: Path) -> bool:
    files_a = sorted(p.relative_to(a) for p in a.rglob("*.json"))
    files_b = sorted(p.relative_to(b) for p in b.rglob("*.json"))
    return files_a == files_b and all(filecmp.cmp(a / f, b / f, shallow=False) for f in files_a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=16)
    parser.add_argument("--task", default="sort-6")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    folder = "sort" if args.task.startswith("sort") else "tower"
    problem = ROOT / "domains" / folder / "problems" / f"{args.task}.pddl"
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        demos = tmp / "demos"
        run(
            [
                *GLIDE,
                "simulate",
                "-p",
                str(problem),
                "--out",
                str(demos),
                "--count",
                str(args.demos),
            ]
        )
        evaluate = [*GLIDE, "evaluate", str(demos), "--json", "--grounded-dir"]
        t_serial, serial = run([*evaluate, str(tmp / "serial")])
        rows = [["serial (one process)", f"{t_serial:.1f}", "1.00x", "reference"]]
        t_local, local = run([*evaluate, str(tmp / "local"), "--dask"])
        ok = local == serial and same_tree(tmp / "serial", tmp / "local")
        rows.append(
            [
                f"--dask (local cluster, {cores} workers)",
                f"{t_local:.1f}",
                f"{t_serial / t_local:.2f}x",
                "identical" if ok else "DIFFERENT",
            ]
        )
        port = free_port()
        address = f"tcp://127.0.0.1:{port}"
        dask = [str(_DASK)] if _DASK.exists() else [PY, "-m", "distributed.cli.dask_scheduler"]
        scheduler = subprocess.Popen(
            [*dask, "scheduler", "--port", str(port), "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        worker = subprocess.Popen(
            [*dask, "worker", address, "--nworkers", str(cores), "--nthreads", "1"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            time.sleep(5)  # let the workers register
            t_remote, remote = run([*evaluate, str(tmp / "remote"), "--scheduler", address])
        finally:
            worker.terminate()
            scheduler.terminate()
            worker.wait(30)
            scheduler.wait(30)
        ok = remote == serial and same_tree(tmp / "serial", tmp / "remote")
        rows.append(
            [
                f"--scheduler (dask scheduler + worker, {cores} procs)",
                f"{t_remote:.1f}",
                f"{t_serial / t_remote:.2f}x",
                "identical" if ok else "DIFFERENT",
            ]
        )
    print(
        f"\nglide evaluate on {args.demos} simulated {args.task} demos (wall seconds, one run each)"
    )
    print(table(rows, ["run", "wall s", "speed-up", "output vs serial"]))


if __name__ == "__main__":
    main()
