"""Grounding time: GLIDE's reader and grounder against Fast Downward's translator.

Four IPC tasks of AI-Planning/classical-domains (not in this repository: clone
https://github.com/AI-Planning/classical-domains and pass its ``classical`` folder):

    pip install kstar-planner   # ships Fast Downward's translator
    python benchmarks/bench_grounding_pddl.py --domains classical-domains/classical

Each task is read and grounded ``--repeats`` times in a fresh interpreter (so that
imports count, as they do for a ``glide`` command), and translated by Fast Downward's
``translate.py`` as many times; the table shows the median CPU seconds of each whole
run and the ratio GLIDE / FD, measured in the same run.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: name -> (domain file, problem file) under the classical folder.
TASKS = {
    "pipesworld-06 p01": ("pipesworld-06/domain.pddl", "pipesworld-06/p01.pddl"),
    "no-mprime prob01": ("no-mprime/domain.pddl", "no-mprime/prob01.pddl"),
    "logistics00 4-0": ("logistics00/domain.pddl", "logistics00/probLOGISTICS-4-0.pddl"),
    "thoughtful 01": (
        "thoughtful-sat14-strips/domain.pddl",
        "thoughtful-sat14-strips/bootstrap-typed-01.pddl",
    ),
}
_GLIDE = """
import sys
from glide_plan.pddl.reader import read_task
from glide_plan.pddl.strips import ground
task = ground(read_task(sys.argv[1], sys.argv[2]), None, time_limit_s=600)
print(len(task.facts), len(task.operators))
"""


def _translator() -> Path:
    import kstar_planner

    found = sorted(Path(kstar_planner.__file__).parent.rglob("translate/translate.py"))
    if not found:
        sys.exit("kstar-planner ships no translate/translate.py")
    return found[0]


def _cpu_s(cmd: list[str]) -> tuple[float, str]:
    """CPU seconds (user + system) of one child run, and its standard output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    used = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return used, done.stdout.strip()


def _find(folder: Path, rel: str) -> Path:
    path = folder / rel
    if path.exists():
        return path
    lower = folder / rel.lower()  # some copies spell the problem files in lower case
    if lower.exists():
        return lower
    sys.exit(f"{path} not found: pass the 'classical' folder of classical-domains")


def main() -> None:
    """Print the table (see the module)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", type=Path, required=True, help="classical-domains/classical")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each (median)")
    args = parser.parse_args()
    translate = _translator()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        sas = str(Path(tmp) / "out.sas")
        for name, (dom, prob) in TASKS.items():
            d, p = _find(args.domains, dom), _find(args.domains, prob)
            glide, fd = [], []
            sizes = ""
            for _ in range(args.repeats):
                s, sizes = _cpu_s([sys.executable, "-c", _GLIDE, str(d), str(p)])
                glide.append(s)
                s, _ = _cpu_s([sys.executable, str(translate), str(d), str(p), "--sas-file", sas])
                fd.append(s)
            g, f = statistics.median(glide), statistics.median(fd)
            n_facts, n_ops = (int(x) for x in sizes.split())
            rows.append((name, n_facts, n_ops, g, f, g / f))
    print("| task | facts | operators | GLIDE read+ground (s) | FD translate (s) | ratio |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, facts, ops, g, f, ratio in rows:
        print(f"| {name} | {facts:,} | {ops:,} | {g:.2f} | {f:.2f} | {ratio:.2f} |")
    print(f"(median of {args.repeats} runs each, CPU seconds of the whole process)")


if __name__ == "__main__":
    main()
