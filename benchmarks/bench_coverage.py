"""Coverage benchmark: the first problem of every folder of a classical planning corpus.

Run: ``python benchmarks/bench_coverage.py --domains DIR`` where ``DIR`` holds the
folders of AI-Planning/classical-domains (its ``classical/`` folder: one folder per
domain, each with an ``api.py`` listing its (domain, problem) pairs). Add
``--markdown docs/coverage.md`` to write the documentation page.

For each folder, its first problem (the first pair of its ``api.py``; without one, the
first problem file by name with ``domain.pddl``) is read and counted by
``glide --time-limit T plans --count`` in its own process. The outcome is one of:

* ``counted``: the number of shortest plans (in steps);
* ``size``: refused for size (the plan-set search's state or time bound), with its line;
* ``feature``: refused for a PDDL feature or a problem of the file, with its line;
* ``timeout``: no answer within the wall-clock limit (killed);
* ``traceback``: the process ended in a Python traceback (a bug), with its last line;
* ``missing``: the corpus snapshot lacks the file.

Every count is checked by an independent counter where one is installed: kstar's
``plan_topq`` with quality bound 1 (every cost-optimal plan) on the problem with its
``(:metric ...)`` removed, so that Fast Downward's translator gives every action cost 1
and the optimal plans are the shortest in steps. kstar is asked for one plan more than
GLIDE counted (at most ``--max-check`` plans), so a larger plan set shows. Without kstar
(or when kstar fails), unified-planning's sequential simulator counts the shortest
paths by breadth-first search over states, for problems of at most ``--brute-states``
states.

Whether a folder uses numeric or temporal features is decided from the domain's text
(``:durative-action``, numeric-fluent requirements, numeric effects on a function other
than ``total-cost``), independently of GLIDE's reader. At most ``--jobs`` folders (2 by
default) run at once.
"""

from __future__ import annotations

import argparse
import ast
import datetime as dt
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: unified-planning brute force: count the shortest plans of DOMAIN PROBLEM by BFS.
BRUTE = r"""
import sys
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import SequentialSimulator, get_environment
get_environment().credits_stream = None
problem = PDDLReader().parse_problem(sys.argv[1], sys.argv[2])
limit = int(sys.argv[3])
with SequentialSimulator(problem) as sim:
    layer = {sim.get_initial_state(): 1}
    seen = set(layer)
    while layer:
        goals = sum(c for s, c in layer.items() if sim.is_goal(s))
        if goals:
            print(goals)
            break
        nxt = {}
        for s, c in layer.items():
            for action, params in sim.get_applicable_actions(s):
                t = sim.apply_unsafe(s, action, params)
                if t in seen and t not in nxt:
                    continue
                nxt[t] = nxt.get(t, 0) + c
        seen.update(nxt)
        if len(seen) > limit:
            print("too-many-states")
            break
        layer = nxt
    else:
        print(0)
"""

#: kstar's top-quality planner: the distinct cost-optimal plans of DOMAIN PROBLEM.
KSTAR = r"""
import json, sys
from pathlib import Path
from kstar_planner import planners
out = planners.plan_topq(Path(sys.argv[1]), Path(sys.argv[2]), quality_bound=1.0,
                         number_of_plans_bound=int(sys.argv[3]), timeout=int(sys.argv[4]))
plans = {tuple(a.lower() for a in p["actions"]) for p in out.get("plans", [])}
print(json.dumps({"count": len(plans)}))
"""


@dataclass
class Row:
    """One folder's outcome."""

    folder: str
    problem: str = ""
    numeric_or_temporal: bool = False
    outcome: str = ""
    count: int | None = None
    seconds: float | None = None
    line: str = ""
    checker: str = ""
    check_count: int | None = None
    agrees: str = ""
    notes: list[str] = field(default_factory=list)


def first_pair(folder: Path) -> tuple[Path, Path] | None:
    """The (domain, problem) paths of a folder's first problem, or None if it has none."""
    api = folder / "api.py"
    if api.exists():
        tree = ast.parse(api.read_text())
        for node in tree.body:
            if isinstance(node, ast.Assign):
                value = ast.literal_eval(node.value)
                for entry in value:
                    if entry.get("problems"):
                        dom, prob = entry["problems"][0]
                        base = folder.parent
                        return base / dom, base / prob
    problems = sorted(p for p in folder.glob("*.pddl") if "domain" not in p.name)
    if problems and (folder / "domain.pddl").exists():
        return folder / "domain.pddl", problems[0]
    return None


_NUMERIC_REQ = re.compile(
    r":(numeric-fluents|fluents|durative-actions|duration-inequalities|"
    r"timed-initial-literals|continuous-effects)\b"
)
_NUMERIC_EFFECT = re.compile(r"\((increase|decrease|assign|scale-up|scale-down)\s*\(\s*([^\s()]+)")


def numeric_or_temporal(domain_text: str) -> bool:
    """Whether a domain's text uses numeric fluents or durative actions."""
    text = domain_text.lower()
    text = re.sub(r";[^\n]*", "", text)
    if ":durative-action" in text or _NUMERIC_REQ.search(text):
        return True
    return any(m.group(2) != "total-cost" for m in _NUMERIC_EFFECT.finditer(text))


def strip_metric(problem_text: str) -> str:
    """A problem's text without its ``(:metric ...)`` form (unit costs for Fast Downward)."""
    lower = problem_text.lower()
    start = lower.find("(:metric")
    if start < 0:
        return problem_text
    depth = 0
    for i in range(start, len(problem_text)):
        if problem_text[i] == "(":
            depth += 1
        elif problem_text[i] == ")":
            depth -= 1
            if depth == 0:
                return problem_text[:start] + problem_text[i + 1 :]
    return problem_text


def _run(cmd: list[str], timeout: float) -> tuple[int | None, str, str, float]:
    """Run ``cmd`` in its own process group; (exit code or None on time-out, out, err, s)."""
    start = time.perf_counter()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, err = proc.communicate()
        return None, out, err, time.perf_counter() - start
    return proc.returncode, out, err, time.perf_counter() - start


def _last_line(text: str) -> str:
    """The last non-empty line of ``text`` (a traceback's error), or ``"no output"``."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1][:160] if lines else "no output"


def classify(err: str) -> tuple[str, str]:
    """(outcome, line) of a failed ``glide plans`` from its standard error."""
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    if any(ln.startswith("Traceback") for ln in lines):
        return "traceback", lines[-1] if lines else ""
    line = lines[-1] if lines else "(no output)"
    size_words = ("states", "time limit", "too many", "too large", "memory")
    if any(w in line for w in size_words):
        return "size", line
    return "feature", line


def check_count(
    domain: Path, problem: Path, count: int, args: argparse.Namespace
) -> tuple[str, int | None, str]:
    """(checker, its count or None, note) for a problem GLIDE counted ``count`` plans of."""
    note = ""
    if args.kstar and count < args.max_check:
        with tempfile.TemporaryDirectory() as tmp:
            prob = Path(tmp) / problem.name
            prob.write_text(strip_metric(problem.read_text(errors="replace")))
            rc, out, _err, _ = _run(
                [
                    sys.executable,
                    "-c",
                    KSTAR,
                    str(domain),
                    str(prob),
                    str(count + 1),
                    str(int(args.check_limit)),
                ],
                args.check_limit + 30,
            )
        if rc == 0 and out.strip():
            try:
                got = json.loads(out.strip().splitlines()[-1])["count"]
            except (ValueError, KeyError):
                got = None
            if got is not None and (got > 0 or count == 0):
                return "kstar", int(got), ""
            note = "kstar found no plan (time limit or error)"
        else:
            note = "kstar: time limit" if rc is None else "kstar failed"
    elif args.kstar:
        note = f"over {args.max_check:,} plans: not enumerated"
    rc, out, brute_err, _ = _run(
        [sys.executable, "-c", BRUTE, str(domain), str(problem), str(args.brute_states)],
        args.check_limit + 30,
    )
    text = out.strip().splitlines()[-1] if out.strip() else ""
    if rc == 0 and text.isdigit():
        return "UP brute force", int(text), note
    if rc == 0 and text == "too-many-states":
        return "", None, (note + "; " if note else "") + "brute force: too many states"
    return (
        "",
        None,
        (note + "; " if note else "")
        + (
            "brute force: time limit"
            if rc is None
            else "brute force failed: " + _last_line(brute_err)
        ),
    )


def run_folder(folder: Path, args: argparse.Namespace) -> Row:
    """Read and count a folder's first problem, and check the count."""
    row = Row(folder=folder.name)
    pair = first_pair(folder)
    if pair is None:
        row.outcome, row.line = "missing", "no problem listed"
        return row
    domain, problem = pair
    row.problem = problem.name
    if not domain.exists() or not problem.exists():
        row.outcome, row.line = "missing", "file not in the snapshot"
        return row
    row.numeric_or_temporal = numeric_or_temporal(domain.read_text(errors="replace"))
    cmd = [
        sys.executable,
        "-m",
        "glide_plan",
        "--time-limit",
        str(args.time_limit),
        "plans",
        "-d",
        str(domain),
        "-p",
        str(problem),
        "--count",
    ]
    rc, out, err, seconds = _run(cmd, args.wall_limit)
    row.seconds = round(seconds, 1)
    if rc is None:
        row.outcome, row.line = "timeout", f"no answer in {args.wall_limit:g} s (wall clock)"
        return row
    if rc == 0 and out.strip().isdigit():
        row.outcome, row.count = "counted", int(out.strip())
        row.checker, row.check_count, note = check_count(domain, problem, row.count, args)
        if note:
            row.notes.append(note)
        if row.check_count is not None:
            row.agrees = "yes" if row.check_count == row.count else "NO"
        return row
    row.outcome, row.line = classify(err)
    if rc != 1 and row.outcome != "traceback":
        row.line = f"exit {rc}: {row.line}"
    return row


def summary(rows: list[Row]) -> list[str]:
    """The summary lines of a sweep."""
    classical = [
        r for r in rows if not r.numeric_or_temporal and r.outcome not in ("missing", "not run")
    ]
    read = [r for r in classical if r.outcome in ("counted", "size")]
    counted = [r for r in rows if r.outcome == "counted"]
    checked = [r for r in counted if r.agrees]
    agree = [r for r in checked if r.agrees == "yes"]
    tracebacks = [r for r in rows if r.outcome == "traceback"]
    by = {
        k: sum(r.outcome == k for r in rows)
        for k in ("counted", "size", "feature", "timeout", "traceback", "missing", "not run")
    }
    pct = 100.0 * len(read) / len(classical) if classical else 0.0
    return [
        f"{len(rows)} folders: " + ", ".join(f"{v} {k}" for k, v in by.items()),
        f"without numeric or temporal features (and in the snapshot): {len(classical)}; "
        f"read (counted or refused for size): {len(read)} ({pct:.0f}%)",
        f"counts checked independently: {len(checked)} of {len(counted)}; agree: "
        f"{len(agree)} of {len(checked)}",
        f"tracebacks: {len(tracebacks)}",
    ]


def markdown(rows: list[Row], args: argparse.Namespace, elapsed: float) -> str:
    """The documentation page of a sweep."""
    today = dt.date.today().isoformat()
    head = [
        "# Coverage of the classical planning domains",
        "",
        f"Measured on {today}: the first problem of every folder of "
        "[AI-Planning/classical-domains](https://github.com/AI-Planning/classical-domains) "
        f"(commit `{args.commit}`), read and counted by `glide plans --count` with a CPU "
        f"time limit of {args.time_limit:g} s, {args.jobs} processes at once (the seconds "
        "are wall clock on a shared machine; a run is killed after "
        f"{args.wall_limit:g} s). The command:",
        "",
        "```bash",
        "python benchmarks/bench_coverage.py --domains DIR/classical "
        f"--time-limit {args.time_limit:g} --rows rows.jsonl --markdown docs/coverage.md",
        "```",
        "",
        "where `DIR` is a checkout of the corpus. The count is the number of shortest plans "
        "in steps (costs do not choose plans, as in [writing a task](guide/tasks.md)). "
        "*check* names the independent counter: `kstar` is kstar-planner's `plan_topq` with "
        "quality bound 1 on the problem without its `(:metric ...)` (every action costs 1, "
        "so its plans are the shortest in steps), asked for one plan more than GLIDE "
        "counted; `UP brute force` is a breadth-first count of shortest paths with "
        "unified-planning's sequential simulator. *size* rows were refused by the "
        "plan-set search's state or time bound, *feature* rows by the reader; "
        "a *traceback* is a bug. *N/T* marks a domain with numeric or temporal features "
        "(from its text).",
        "",
        "## Summary",
        "",
        *[f"- {s}" for s in summary(rows)],
        "",
        "## Folders",
        "",
        "| folder | problem | N/T | outcome | plans | s | check | check plans | agree | line |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        line = (r.line or "; ".join(r.notes)).replace(f"{args.domains}/", "").replace("|", "\\|")
        if r.line and r.notes:
            line += " (" + "; ".join(r.notes) + ")"
        if len(line) > 240:
            line = line[:237] + "..."
        head.append(
            f"| {r.folder} | {r.problem} | {'yes' if r.numeric_or_temporal else ''} | "
            f"{r.outcome} | {'' if r.count is None else f'{r.count:,}'} | "
            f"{'' if r.seconds is None else r.seconds} | {r.checker} | "
            f"{'' if r.check_count is None else f'{r.check_count:,}'} | {r.agrees} | {line} |"
        )
    return "\n".join(head) + "\n"


def main() -> None:
    """Run the sweep and print (and optionally write) its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--domains", type=Path, required=True, help="folder of domain folders")
    parser.add_argument("--time-limit", type=float, default=20.0, help="glide CPU seconds")
    parser.add_argument("--check-limit", type=float, default=60.0, help="checker seconds")
    parser.add_argument("--max-check", type=int, default=100_000, help="most plans kstar lists")
    parser.add_argument("--brute-states", type=int, default=20_000)
    parser.add_argument("--jobs", type=int, default=2, choices=(1, 2))
    parser.add_argument("--commit", help="the corpus commit to name (default: git's)")
    parser.add_argument("--only", nargs="*", help="these folders only")
    parser.add_argument(
        "--wall-limit",
        type=float,
        help="seconds before a glide run is killed (3 x time limit + 30)",
    )
    parser.add_argument(
        "--rows",
        type=Path,
        help="append each row here (JSON lines); folders already there are kept",
    )
    parser.add_argument(
        "--report-only", action="store_true", help="run nothing: report the --rows file's rows"
    )
    parser.add_argument("--json", type=Path, help="write the rows as JSON here")
    parser.add_argument("--markdown", type=Path, help="write the documentation page here")
    args = parser.parse_args()
    import importlib.util

    args.kstar = importlib.util.find_spec("kstar_planner") is not None
    git = subprocess.run(
        ["git", "-C", str(args.domains), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    )
    if args.commit is None:
        args.commit = git.stdout.strip() if git.returncode == 0 else "unknown"
    folders = sorted(p for p in args.domains.iterdir() if p.is_dir() and not p.name.startswith("."))
    if args.only:
        folders = [f for f in folders if f.name in args.only]
    if args.wall_limit is None:
        args.wall_limit = 3 * args.time_limit + 30
    done: dict[str, Row] = {}
    if args.rows is not None and args.rows.exists():
        for text in args.rows.read_text().splitlines():
            if text.strip():
                row = Row(**json.loads(text))
                done[row.folder] = row
    start = time.perf_counter()

    def one(folder: Path) -> Row:
        if folder.name in done:
            return done[folder.name]
        if args.report_only:
            row = Row(folder=folder.name, outcome="not run")
            pair = first_pair(folder)
            if pair is not None and pair[0].exists():
                row.problem = pair[1].name
                row.numeric_or_temporal = numeric_or_temporal(pair[0].read_text(errors="replace"))
            return row
        row = run_folder(folder, args)
        if args.rows is not None:
            with args.rows.open("a") as f:
                f.write(json.dumps(asdict(row)) + "\n")
        return row

    with ThreadPoolExecutor(args.jobs) as pool:
        rows = []
        for row in pool.map(one, folders):
            rows.append(row)
            print(
                f"{row.folder:32s} {row.outcome:9s} {row.count!s:>10s} {row.checker:14s} "
                f"{row.agrees:3s} {row.line[:120]}",
                flush=True,
            )
    elapsed = time.perf_counter() - start
    print("\n".join(summary(rows)))
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in rows], indent=1))
    if args.markdown:
        args.markdown.write_text(markdown(rows, args, elapsed))


if __name__ == "__main__":
    main()
