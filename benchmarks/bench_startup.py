"""Start-up and long-recording benchmark: whole-process CPU of the commands users run.

Run: ``python benchmarks/bench_startup.py`` (``--repeat N`` runs per figure, median;
kstar needs ``pip install -e '.[bench]'``). Every command runs the GLIDE of this
source tree (``PYTHONPATH``), whichever copy is installed.

Every figure is the CPU time (user + system) of a fresh process, from
``resource.getrusage(RUSAGE_CHILDREN)`` around one ``subprocess.run``, the median of
``--repeat`` runs, measured in this run beside its floor or peer. GLIDE's modules are
compiled to bytecode first (``compileall``, as ``pip install`` does; kstar's are
installed so): where ``PYTHONDONTWRITEBYTECODE`` is set and nothing was compiled,
every run compiles them again, which part 1 measures too (``no bytecode cache``).

1. Start-up, all commands interleaved ``--repeat`` times, each beside its peer or
   floor with the ratio: floors ``python -c pass``, ``import numpy``, ``import
   typer``, ``import numpy, matplotlib.pyplot``, unified-planning's reader as GLIDE
   used it before (``PDDLReader()`` with its engine registry, parsing tower-5), kstar's
   whole ``plan_topq`` on sort-6; ``glide --help`` and ``glide plans --help``,
   ``glide plans`` listing sort-6 (peer: kstar), ``glide plans sort-12 --count``, the
   README's main job with and without ``--figure``, and ``glide ground`` on sort-11
   and sort-12 without ``--beam`` (refused; peer: ``glide plans --count`` of the same
   task, the planning it needs). A target is CPU seconds, or a ratio to the peer
   (``glide --help``: at most 2.5 times ``import typer``, both measured in this run).
   ``--parts help``: only the help lines and their floors (no kstar needed).
2. Listing every plan of sort-N and tower-free-N, GLIDE (``glide plans --limit``)
   against kstar's ``plan_topq`` (quality bound 1, whole process), both from the
   PDDL files, the two interleaved; the plan sets are compared (normalised grounded
   actions).
3. A long recording: tower-5's example resampled to T = 500,000 samples (linear
   interpolation in time of its on-table samples, written with 7 decimals), grounded
   whole-process (CPU and peak RSS), and its CSV read in-process: the bulk parse,
   the former row-by-row reader, and numpy's bare C parse of the same text (floor).
   Long recordings at several lengths and rates: ``benchmarks/bench_long.py``.
"""

from __future__ import annotations

import argparse
import compileall
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
PY = sys.executable
#: the console script users run (``python -m glide_plan`` if it is not beside python)
_SCRIPT = Path(PY).parent / "glide"
GLIDE = [str(_SCRIPT)] if _SCRIPT.exists() else [PY, "-m", "glide_plan"]
TOWER = ROOT / "domains" / "tower"
SORT = ROOT / "domains" / "sort"
#: kstar's top-quality planner on DOMAIN PROBLEM: every optimal plan, as JSON
#: (``null`` if it timed out).
KSTAR = (
    "import json, sys\n"
    "from pathlib import Path\n"
    "from kstar_planner import planners\n"
    "out = planners.plan_topq(Path(sys.argv[1]), Path(sys.argv[2]), quality_bound=1.0, "
    "number_of_plans_bound=None, timeout=int(sys.argv[3]) if len(sys.argv) > 3 else 60)\n"
    "print(json.dumps(None if out.get('timeout_triggered') else "
    "[p['actions'] for p in out['plans']]))\n"
)
#: GLIDE's packages (compiled to bytecode before timing, as an installation does).
PACKAGES = ("glide_plan", "grounding", "perception")
TOWER5 = [
    "examples/tower-5/fixations.csv",
    "--domain",
    "domains/tower/domain.pddl",
    "--problem",
    "domains/tower/problems/tower-5.pddl",
    "--table-radius",
    "0.6",
]


_PROBE = (
    "import resource, subprocess, sys, json\n"
    "p = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
    "r = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(json.dumps([r.ru_utime + r.ru_stime, r.ru_maxrss / 1024, p.returncode, "
    "p.stdout, p.stderr[-400:]]))\n"
)


#: The environment of every timed command: this source tree's packages first.
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _once(cmd: list[str], ok_codes: tuple[int, ...] = (0,)) -> tuple[float, float, str, str]:
    """One fresh process: CPU seconds, peak RSS (MB), stdout, stderr's tail."""
    # a child of a fresh wrapper, so that ru_maxrss is this command's own peak
    done = subprocess.run(
        [PY, "-c", _PROBE, *cmd], capture_output=True, text=True, cwd=ROOT, env=ENV
    )
    seconds, rss, code, out, err = json.loads(done.stdout)
    if code not in ok_codes:
        raise SystemExit(f"{' '.join(cmd)} failed ({code}): {err}")
    return seconds, rss, out, err


def cpu(cmd: list[str], repeat: int) -> tuple[float, float, str]:
    """Median CPU seconds of ``repeat`` fresh processes, the last one's peak RSS (MB), stdout."""
    times, rss, out = [], 0.0, ""
    for _ in range(repeat):
        seconds, rss, out, _ = _once(cmd)
        times.append(seconds)
    return statistics.median(times), rss, out


def cpu_paired(
    cmds: dict[str, tuple[list[str], tuple[int, ...]]], repeat: int
) -> dict[str, tuple[float, str, str]]:
    """Median CPU seconds of each command, the commands run in turn ``repeat`` times.

    Interleaved, so a change of the machine's load during the run affects each
    command and its peer alike. Returns name -> (median CPU s, last stdout, last
    stderr's tail).
    """
    times: dict[str, list[float]] = {name: [] for name in cmds}
    said: dict[str, tuple[str, str]] = {}
    for _ in range(repeat):
        for name, (cmd, ok) in cmds.items():
            seconds, _, out, err = _once(cmd, ok)
            times[name].append(seconds)
            said[name] = (out, err)
    return {name: (statistics.median(t), *said[name]) for name, t in times.items()}


#: The help lines of part 1 (name, command, exit codes, floor, target: a ratio to it).
HELP_CASES: list[tuple[str, list[str], tuple[int, ...], str, float | str | None]] = [
    ("glide --help", [*GLIDE, "--help"], (0,), "import typer", "2.5x"),
    ("glide plans --help", [*GLIDE, "plans", "--help"], (0,), "import typer", None),
]
HELP_FLOORS = {"python -c pass": [PY, "-c", "pass"], "import typer": [PY, "-c", "import typer"]}


def _met(seconds: float, peer_s: float, target: float | str | None) -> tuple[str, str]:
    """The target as shown (``<= 1.0`` s, ``<= 2.5x`` the peer) and whether it is met."""
    if target is None:
        return "", ""
    if isinstance(target, str):  # a ratio to the peer, "2.5x"
        bound = float(target.removesuffix("x"))
        return f"<= {bound}x peer", "met" if seconds <= bound * peer_s else "NOT MET"
    return f"<= {target}", "met" if seconds <= target else "NOT MET"


def part_help(repeat: int) -> None:
    """The help lines alone, beside their floors (``--parts help``)."""
    ok_zero: tuple[int, ...] = (0,)
    cmds = {name: (cmd, ok_zero) for name, cmd in HELP_FLOORS.items()}
    cmds.update({name: (cmd, ok) for name, cmd, ok, _, _ in HELP_CASES})
    got = cpu_paired(cmds, repeat)
    print(f"\nStart-up of the help: whole-process CPU seconds (median of {repeat}, interleaved)")
    _print_rows(HELP_CASES, got, HELP_FLOORS)


def _print_rows(
    cases: list[tuple[str, list[str], tuple[int, ...], str, float | str | None]],
    got: dict[str, tuple[float, str, str]],
    floors: dict[str, list[str]],
) -> None:
    rows = []
    for name, _, _, peer, target in cases:
        seconds, _, said = got[name]
        peer_s = got[peer][0]
        shown, met = _met(seconds, peer_s, target)
        if name.endswith("refused (no --beam)"):
            met += (
                "" if "--beam" in said and "partial-plan states" in said else " (NO --beam named)"
            )
        rows.append(
            [name, f"{seconds:.3f}", peer, f"{peer_s:.3f}", f"{seconds / peer_s:.2f}", shown, met]
        )
    print(table(rows, ["command", "CPU s", "peer or floor", "peer s", "ratio", "target", ""]))
    print("   floors: " + ", ".join(f"{n} {got[n][0]:.3f} s" for n in floors))
    help_s, typer_s = got["glide --help"][0], got["import typer"][0]
    print(
        f"   glide --help {help_s:.3f} s / import typer {typer_s:.3f} s = "
        f"{help_s / typer_s:.2f} (medians of this run; target <= 2.5)"
    )


def part1(repeat: int, out_dir: Path) -> None:
    reader = (
        "from unified_planning.io import PDDLReader; "
        f"PDDLReader().parse_problem('{TOWER / 'domain.pddl'}', "
        f"'{TOWER / 'problems' / 'tower-5.pddl'}')"
    )
    sort6 = SORT / "problems" / "sort-6.pddl"
    # GLIDE's own modules without bytecode caches: a copy run with none written, so
    # that every run compiles them (as with PYTHONDONTWRITEBYTECODE and no install)
    bare = out_dir / "no-bytecode"
    for package in PACKAGES:
        shutil.copytree(
            ROOT / package, bare / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    no_bytecode = ["env", f"PYTHONPATH={bare}", "PYTHONDONTWRITEBYTECODE=1", PY, "-P", "-c"]
    no_bytecode += ["import sys; from glide_plan.cli.app import app; sys.argv[0] = 'glide'; app()"]
    demos = {}
    for n in (11, 12):  # demos of sort-11 and sort-12, to be refused without --beam
        demos[n] = out_dir / f"sort-{n}"
        subprocess.run(
            [
                *GLIDE,
                "simulate",
                "-p",
                f"domains/sort/problems/sort-{n}.pddl",
                "--out",
                str(demos[n]),
            ],
            check=True,
            capture_output=True,
            cwd=ROOT,
        )
    floors: dict[str, list[str]] = {
        **HELP_FLOORS,
        "import numpy": [PY, "-c", "import numpy"],
        "import numpy, matplotlib.pyplot": [PY, "-c", "import numpy, matplotlib.pyplot"],
        "UP PDDLReader() + parse tower-5 (the former read path)": [PY, "-c", reader],
        "kstar plan_topq sort-6 (every plan)": [
            PY,
            "-c",
            KSTAR,
            str(SORT / "domain.pddl"),
            str(sort6),
        ],
    }
    out = str(out_dir / "g.json")
    # (name, command, exit codes, its peer or floor, target CPU s)
    cases: list[tuple[str, list[str], tuple[int, ...], str, float | str | None]] = [
        *HELP_CASES,
        (
            "glide plans sort-6 (every plan listed)",
            [*GLIDE, "plans", "-p", str(sort6), "--limit", "1000000"],
            (0,),
            "kstar plan_topq sort-6 (every plan)",
            None,
        ),
        (
            "glide plans sort-6, no bytecode cache",
            [*no_bytecode, "plans", "-p", str(sort6), "--limit", "1000000"],
            (0,),
            "kstar plan_topq sort-6 (every plan)",
            None,
        ),
        (
            "glide plans sort-12 --count",
            [*GLIDE, "plans", "-p", "domains/sort/problems/sort-12.pddl", "--count"],
            (0,),
            "python -c pass",
            0.8,
        ),
        (
            "glide ground tower-5",
            [*GLIDE, "ground", *TOWER5, "--out", out],
            (0,),
            "import numpy",
            1.0,
        ),
        (
            "glide ground tower-5 --figure",
            [*GLIDE, "ground", *TOWER5, "--out", out, "--figure", str(out_dir / "g.png")],
            (0,),
            "import numpy, matplotlib.pyplot",
            1.6,
        ),
    ]
    for n, folder in demos.items():
        problem = str(SORT / "problems" / f"sort-{n}.pddl")
        cmd = [*GLIDE, "ground", "-p", problem, "--table-radius", "0.6", "--out", out]
        cases.append(
            (
                f"glide ground sort-{n}, refused (no --beam)",
                [*cmd, str(folder / "fixations.csv")],
                (1,),
                f"glide plans sort-{n} --count",
                1.0,
            )
        )
        floors[f"glide plans sort-{n} --count"] = [*GLIDE, "plans", "-p", problem, "--count"]
    ok_zero: tuple[int, ...] = (0,)
    cmds = {name: (cmd, ok_zero) for name, cmd in floors.items()}
    cmds.update({name: (cmd, ok) for name, cmd, ok, _, _ in cases})
    got = cpu_paired(cmds, repeat)
    print(f"\n1. Start-up: whole-process CPU seconds (median of {repeat}, commands interleaved)")
    _print_rows(cases, got, floors)


def norm(action: str) -> str:
    text = action.strip().strip("()").replace("(", " ").replace(",", " ").replace(")", " ")
    return "(" + " ".join(text.lower().split()) + ")"


def part2(repeat: int, sizes: dict[str, list[int]], timeout: int) -> None:
    rows = []
    for family, ns in sizes.items():
        for n in ns:
            folder = SORT if family == "sort" else TOWER
            problem = folder / "problems" / f"{family}-{n}.pddl"
            domain = folder / "domain.pddl"
            cmd = [*GLIDE, "plans", "-p", str(problem), "--limit", "1000000"]
            # the set from the JSON listing (its steps carry the grounded PDDL action)
            _, _, as_json = cpu([*cmd, "--json"], 1)
            mine = {tuple(norm(s["pddl"]) for s in p) for p in json.loads(as_json)["plans"]}
            kstar = [PY, "-c", KSTAR, str(domain), str(problem), str(timeout)]
            try:
                got = cpu_paired({"glide": (cmd, (0,)), "kstar": (kstar, (0,))}, repeat)
            except SystemExit as err:
                t_glide, _, _ = cpu(cmd, repeat)
                rows.append([f"{family}-{n}", f"{len(mine):,}", f"{t_glide:.2f}", str(err)[:40]])
                continue
            t_glide, t_kstar = got["glide"][0], got["kstar"][0]
            theirs_list = json.loads(got["kstar"][1])
            if theirs_list is None:
                rows.append([f"{family}-{n}", f"{len(mine):,}", f"{t_glide:.2f}", f">{timeout}"])
                continue
            theirs = {tuple(norm(a) for a in p) for p in theirs_list}
            same = "same" if theirs == mine else f"DIFFERENT ({len(theirs):,})"
            faster = "yes" if t_glide < t_kstar else "NO"
            rows.append(
                [
                    f"{family}-{n}",
                    f"{len(mine):,}",
                    f"{t_glide:.3f}",
                    f"{t_kstar:.3f}",
                    f"{t_glide / t_kstar:.2f}",
                    same,
                    faster,
                ]
            )
            print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    per_plan = listing_us_per_plan(repeat)
    print(
        f"\n2. Every plan listed, whole process from PDDL: GLIDE vs kstar plan_topq "
        f"(median of {repeat}, the two interleaved)"
    )
    print(
        table(
            [r + [""] * (7 - len(r)) for r in rows],
            ["task", "plans", "glide s", "kstar s", "glide/kstar", "plan sets", "glide faster"],
        )
    )
    print(
        f"Listing in-process (plan graph walk + step texts + one join per plan), sort-8's "
        f"40,320 plans: {per_plan:.2f} us per plan (target <= 4 us)"
        f" {'met' if per_plan <= 4 else 'NOT MET'}"
    )


def listing_us_per_plan(repeat: int) -> float:
    """Microseconds per plan of ``glide plans``' text listing, in-process, sort-8 (median).

    The command's own listing function, its output written to memory.
    """
    import contextlib
    import io

    from glide_plan.cli.commands.plans import _echo_plans
    from glide_plan.task.loading import load_plan_set

    graph = load_plan_set(None, SORT / "problems" / "sort-8.pddl", None).graph
    total = graph.count()
    times = []
    for _ in range(repeat):
        out, err = io.StringIO(), io.StringIO()
        start = time.process_time()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            _echo_plans(graph, None, total)
        times.append((time.process_time() - start) / total * 1e6)
        assert out.getvalue().count("\n") == total, err.getvalue()
    return statistics.median(times)


def long_csv(path: Path, n: int = 500_000) -> None:
    import numpy as np

    src = np.genfromtxt(ROOT / "examples" / "tower-5" / "fixations.csv", delimiter=",", names=True)
    ok = np.isfinite(src["x"]) & np.isfinite(src["y"])
    t = np.linspace(src["t"][0], src["t"][-1], n)
    x = np.interp(t, src["t"][ok], src["x"][ok])
    y = np.interp(t, src["t"][ok], src["y"][ok])
    with path.open("w") as f:
        f.write("t,x,y\n")
        np.savetxt(f, np.column_stack([t, x, y]), fmt=["%.7f", "%.5f", "%.5f"], delimiter=",")


def part3(repeat: int, out_dir: Path) -> None:
    import numpy as np

    import perception.fixations.program as fixations
    from perception.geometry.table import CircleTable

    path = out_dir / "long.csv"
    long_csv(path)
    cmd = [*GLIDE, "ground", str(path), *TOWER5[1:], "--out", str(out_dir / "long.json")]
    seconds, rss, _ = cpu(cmd, repeat)
    rows = [
        [
            "glide ground, T = 500,000 (whole process)",
            f"{seconds:.2f}",
            f"{rss:.0f}",
            "<= 2.5 s, <= 250 MB",
            "met" if seconds <= 2.5 and rss <= 250 else "NOT MET",
        ]
    ]
    table_ = CircleTable(0.6)

    def read_time(func: object) -> float:
        times = []
        for _ in range(repeat):
            start = time.process_time()
            func()  # type: ignore[operator]
            times.append(time.process_time() - start)
        return statistics.median(times)

    bulk = read_time(lambda: fixations.read_fixations(path, table_))
    saved = fixations._parse_bulk
    fixations._parse_bulk = lambda *_: None
    try:
        rows_time = read_time(lambda: fixations.read_fixations(path, table_))
    finally:
        fixations._parse_bulk = saved
    body = path.read_text().partition("\n")[2].rstrip("\n")
    floor = read_time(lambda: np.fromstring(body.replace("\n", ","), dtype=float, sep=","))
    rows += [
        ["read_fixations, bulk parse (in-process)", f"{bulk:.3f}", "", "", ""],
        ["read_fixations, row by row (the former reader)", f"{rows_time:.3f}", "", "", ""],
        ["numpy's C parse of the same text (floor)", f"{floor:.3f}", "", "", ""],
    ]
    print(f"\n3. Long recording (tower-5 resampled to 500,000 samples; median of {repeat})")
    print(table(rows, ["what", "CPU s", "peak MB", "target", ""]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--timeout", type=int, default=60, help="kstar seconds per run")
    parser.add_argument("--quick", action="store_true", help="small sizes, 3 runs")
    parser.add_argument(
        "--parts", default="1,2,3", help="which parts to run (1,2,3; help: the help lines only)"
    )
    args = parser.parse_args()
    parts = args.parts.split(",")
    repeat = 3 if args.quick else args.repeat
    if ("1" in parts or "2" in parts) and importlib.util.find_spec("kstar_planner") is None:
        raise SystemExit(
            "bench_startup: parts 1 and 2 compare with kstar, which is not installed: "
            "pip install -e '.[bench]' (or --parts 3)"
        )
    sizes = {"sort": [3, 4, 5, 6], "tower-free": [3, 4, 5, 6]}
    if not args.quick:
        sizes = {"sort": [3, 4, 5, 6, 7, 8], "tower-free": [3, 4, 5, 6, 7, 8]}
    # bytecode for GLIDE's modules, as pip writes it when installing (kstar's is there):
    # without it every run compiles them (PYTHONDONTWRITEBYTECODE); part 1 shows both
    for package in PACKAGES:
        compileall.compile_dir(ROOT / package, quiet=1)
    with tempfile.TemporaryDirectory() as tmp:
        if "help" in parts and "1" not in parts:
            part_help(repeat)
        if "1" in parts:
            part1(repeat, Path(tmp))
        if "2" in parts:
            part2(repeat, sizes, args.timeout)
        if "3" in parts:
            part3(repeat, Path(tmp))


if __name__ == "__main__":
    main()
