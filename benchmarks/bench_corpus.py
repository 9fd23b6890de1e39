"""Corpus benchmark: many demos serially, on a local Dask cluster, on a started one.

Run: ``python benchmarks/bench_corpus.py`` (``--demos N``, default 16; ``--task sort-6``;
``--gaipat DIR``: a copy of the GAIPAT data set, for part 2; ``--is-samples N`` for part
2's heavy rows; ``--no-gaipat``: skip part 2 even with ``--gaipat``; needs
``pip install -e '.[cluster]'``).

Each workload runs three ways, each as a fresh process, wall-clock seconds (the
point of a cluster) and, where the workers are its children, the CPU seconds of the
whole process tree, in this run:

* serially in one process (the peer every speed-up is measured against);
* on a local cluster of one worker process per core (``os.cpu_count()``), one thread
  each;
* against ``dask scheduler`` and ``dask worker`` processes this script starts first
  (as a user would on a cluster), one worker per core, one thread each.

Workloads:

1. ``glide evaluate DEMOS --json --grounded-dir OUT`` on N simulated demos (tasks of
   milliseconds: chunked, so the cluster's overhead is per chunk, not per demo).
2. Leave-one-participant-out on the GAIPAT participants of ``--gaipat DIR``
   (``DIR/participants``, imported first with ``DIR/setup``; skipped without it):
   :func:`glide_plan.jobs.corpus.leave_one_group_out`, one task per held-out participant
   (fit the model with the role prior on the others, then ground and score the held-out
   trials), scored with ``exact`` and with ``is`` (``--is-samples``): tasks of seconds.

Every distributed run's results must be identical to the serial run's (the JSON
summaries and every grounded.json; for part 2 a digest of every fitted model,
grounded plan and score). A cluster has a fixed start-up cost (worker processes
importing GLIDE), printed as its own line: the start-up of a local cluster and a
client, with nothing run.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import socket
import subprocess
import sys
import tempfile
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


def run(args: list[str]) -> tuple[float, float, str]:
    """Wall seconds, CPU seconds of the process tree, and stdout of a fresh process."""
    probe = (
        "import resource, subprocess, sys, json, time\n"
        "w = time.perf_counter()\n"
        "p = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "w = time.perf_counter() - w\n"
        "r = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
        "print(json.dumps([w, r.ru_utime + r.ru_stime, p.returncode, p.stdout, p.stderr[-800:]]))\n"
    )
    done = subprocess.run([PY, "-c", probe, *args], capture_output=True, text=True, cwd=ROOT)
    wall, cpu, code, out, err = json.loads(done.stdout)
    if code != 0:
        raise SystemExit(f"{' '.join(args)} failed: {err}")
    return wall, cpu, out


#: Part 2's task, in a fresh process: LOPO on the participants, a digest of the results.
LOPO = """
import hashlib, json, sys
from pathlib import Path
from glide_plan.jobs.corpus import leave_one_group_out
from grounding.model.params import ROBUST, with_values
if __name__ == "__main__":
    groups = sorted(p for p in Path(sys.argv[1]).iterdir() if p.is_dir())
    base = with_values(ROBUST, {"segmentation.free_ends.min_head_s": 1.0})
    held = leave_one_group_out(
        groups, base, role_prior=True, method=sys.argv[2], samples=int(sys.argv[3]),
        scheduler=sys.argv[4], workers=int(sys.argv[5]),
    )
    text = repr([(h.group, h.params.model_dump_json() if h.params else None, h.error,
                  [(o.folder, o.grounded_json, o.score, o.error) for o in h.outcomes])
                 for h in held])
    print(json.dumps({"digest": hashlib.sha256(text.encode()).hexdigest(),
                      "trials": sum(len(h.outcomes) for h in held),
                      "failed": sum(h.error is not None for h in held)}))
"""

#: A local cluster and a client started and closed, nothing run: the fixed cost.
STARTUP = """
from glide_plan.jobs.corpus import _client
if __name__ == "__main__":
    client = _client("local", 2)
    client.run(lambda: __import__("glide_plan.jobs.ground_demo"))
    cluster = client.cluster
    client.close()
    cluster.close()
"""


def same_tree(a: Path, b: Path) -> bool:
    files_a = sorted(p.relative_to(a) for p in a.rglob("*.json"))
    files_b = sorted(p.relative_to(b) for p in b.rglob("*.json"))
    return files_a == files_b and all(filecmp.cmp(a / f, b / f, shallow=False) for f in files_a)


class StartedCluster:
    """``dask scheduler`` and ``dask worker`` as separate processes (context manager)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.address = f"tcp://127.0.0.1:{free_port()}"

    def __enter__(self) -> str:
        dask = [str(_DASK)] if _DASK.exists() else [PY, "-m", "distributed.cli.dask_scheduler"]
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = subprocess.Popen(
            [*dask, "scheduler", "--port", port, "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.worker = subprocess.Popen(
            [*dask, "worker", self.address, "--nworkers", str(self.workers), "--nthreads", "1"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        from dask.distributed import Client

        with Client(self.address, timeout="60s") as client:  # wait for the workers
            client.wait_for_workers(self.workers, timeout=120)
            client.run(lambda: __import__("glide_plan.jobs.ground_demo"))  # as a warm cluster would
        return self.address

    def __exit__(self, *_: object) -> None:
        self.worker.terminate()
        self.scheduler.terminate()
        self.worker.wait(30)
        self.scheduler.wait(30)


def part1(tmp: Path, demos_n: int, task: str, cores: int) -> list[list[str]]:
    folder = "sort" if task.startswith("sort") else "tower"
    problem = ROOT / "domains" / folder / "problems" / f"{task}.pddl"
    demos = tmp / "demos"
    run([*GLIDE, "simulate", "-p", str(problem), "--out", str(demos), "--count", str(demos_n)])
    evaluate = [*GLIDE, "evaluate", str(demos), "--json", "--grounded-dir"]
    name = f"evaluate {demos_n} {task}"
    t_serial, c_serial, serial = run([*evaluate, str(tmp / "serial")])
    rows = [[name, "serial (peer)", f"{t_serial:.1f}", f"{c_serial:.1f}", "1.00x", "reference"]]
    t_local, c_local, local = run([*evaluate, str(tmp / "local"), "--dask"])
    ok = local == serial and same_tree(tmp / "serial", tmp / "local")
    rows.append(
        [
            name,
            f"--dask ({cores} workers)",
            f"{t_local:.1f}",
            f"{c_local:.1f}",
            f"{t_serial / t_local:.2f}x",
            "identical" if ok else "DIFFERENT",
        ]
    )
    with StartedCluster(cores) as address:
        t_remote, _, remote = run([*evaluate, str(tmp / "remote"), "--scheduler", address])
    ok = remote == serial and same_tree(tmp / "serial", tmp / "remote")
    rows.append(
        [
            name,
            f"--scheduler (dask scheduler + {cores} workers)",
            f"{t_remote:.1f}",
            "",
            f"{t_serial / t_remote:.2f}x",
            "identical" if ok else "DIFFERENT",
        ]
    )
    for r in rows:
        print(" ".join(r), file=sys.stderr, flush=True)
    return rows


def part2(tmp: Path, gaipat: Path, is_samples: int, cores: int) -> list[list[str]]:
    sys.path.insert(0, str(ROOT))
    from glide_plan.jobs.gaipat_trials import import_many

    groups = tmp / "gaipat"
    for root in sorted((gaipat / "participants").iterdir()):
        import_many(
            root, gaipat / "setup", groups / root.name, ROOT / "domains" / "duplo" / "domain.pddl"
        )
    n = len(list(groups.iterdir()))
    rows = []
    for method, samples in (("exact", 1), ("is", is_samples)):
        name = f"LOPO {n} participants, {method}" + (f" {samples:,}" if method == "is" else "")
        job = [PY, "-c", LOPO, str(groups), method, str(samples)]
        t_serial, c_serial, serial = run([*job, "serial", str(cores)])
        digest = json.loads(serial)
        rows.append([name, "serial (peer)", f"{t_serial:.1f}", f"{c_serial:.1f}", "1.00x",
                     f"reference ({digest['trials']} trials)"])  # fmt: skip
        t_local, c_local, local = run([*job, "local", str(cores)])
        rows.append([name, f"local cluster ({cores} workers)", f"{t_local:.1f}", f"{c_local:.1f}",
                     f"{t_serial / t_local:.2f}x",
                     "identical" if local == serial else "DIFFERENT"])  # fmt: skip
        with StartedCluster(cores) as address:
            t_remote, _, remote = run([*job, address, str(cores)])
        rows.append([name, f"dask scheduler + {cores} workers", f"{t_remote:.1f}", "",
                     f"{t_serial / t_remote:.2f}x",
                     "identical" if remote == serial else "DIFFERENT"])  # fmt: skip
        for r in rows[-3:]:
            print(" ".join(r), file=sys.stderr, flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=16)
    parser.add_argument("--task", default="sort-6")
    parser.add_argument(
        "--gaipat",
        type=Path,
        default=None,
        metavar="DIR",
        help="the GAIPAT data set, for part 2 (LOPO)",
    )
    parser.add_argument("--is-samples", type=int, default=20_000, help="part 2's is rows")
    parser.add_argument("--no-gaipat", action="store_true", help="skip part 2")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    gaipat = None if args.no_gaipat else args.gaipat
    if gaipat is None:
        print("part 2 (GAIPAT) skipped: no --gaipat DIR given", file=sys.stderr)
    elif not (gaipat / "participants").is_dir():
        sys.exit(f"--gaipat {gaipat}: no participants folder in it (a copy of the GAIPAT data)")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        t_start, c_start, _ = run([PY, "-c", STARTUP])
        rows = [["cluster start-up (nothing run)", f"local cluster ({cores} workers)",
                 f"{t_start:.1f}", f"{c_start:.1f}", "", ""]]  # fmt: skip
        rows += part1(tmp, args.demos, args.task, cores)
        if gaipat is not None:
            rows += part2(tmp, gaipat, args.is_samples, cores)
    print(f"\nCorpora as Dask tasks on this machine's {cores} cores (one run each)")
    print(table(rows, ["workload", "run", "wall s", "CPU s (tree)", "speed-up", "vs serial"]))


if __name__ == "__main__":
    main()
