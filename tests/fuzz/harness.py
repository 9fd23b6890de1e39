"""Run the ``glide`` CLI on bad inputs and classify what each run did.

A *case* is one command line run in a fresh copy of a small work folder (the bundled
domains, a fixation file, a grounded plan, a simulated demo, a GAIPAT trial) after
some of its files were replaced, removed, or turned into a folder, a FIFO or a link
to a device. Each run ends in one outcome:

* ``ok``: exit 0, every output it wrote is valid (strict JSON, no NaN, no null number).
* ``error``: exit 1, one line ``glide: ...`` on stderr, nothing written or changed.
* ``traceback``: a Python traceback, or a crash by a signal.
* ``hang``: still running at the timeout (it is killed).
* ``silent-accept``: exit 0 on an input the case knows to be invalid.
* ``bad-output``: exit 0 with an output holding NaN, inf or a null number.
* ``multi-line``: a refusal that is not one ``glide:`` line (click's usage box, exit 2).
* ``partial-output``: a refusal that left files behind (or a ``.tmp`` after any run).
* ``input-modified``: an existing file that is not a declared output changed.

``tools/fuzz_cli.py`` is the command line of the long form; the quick form runs in
``tests/fuzz/test_cli_fuzz.py``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: Special file contents a case can ask for instead of bytes.
DIR = "<dir>"
FIFO = "<fifo>"
DEV_ZERO = "<dev-zero>"
DEV_FULL = "<dev-full>"
DELETE = "<delete>"
READ_ONLY_DIR = "<read-only-dir>"

OUTCOMES = (
    "ok",
    "error",
    "traceback",
    "hang",
    "silent-accept",
    "bad-output",
    "multi-line",
    "partial-output",
    "input-modified",
)
#: Outcomes that are not failures.
GOOD = frozenset({"ok", "error"})

#: Address-space limit of one run (bytes): a run that needs more fails (MemoryError)
#: instead of taking the machine down.
MEMORY_LIMIT_B = 3 * 1024**3

#: Keys whose value is a number (or a list of numbers) in GLIDE's JSON outputs.
_NUMERIC_KEYS = frozenset(
    {"x", "y", "z", "w", "mean", "cov", "t_start_s", "t_end_s", "probability", "position"}
)


@dataclass(frozen=True)
class Case:
    """One command run on one prepared work folder.

    Attributes:
        kind: the input kind it exercises (``csv``, ``params``, ``pddl``, ...).
        name: a short description, unique within the kind.
        argv: the ``glide`` arguments (paths relative to the work folder).
        files: files to write before the run: bytes, or one of ``DIR``, ``FIFO``,
            ``DEV_ZERO``, ``DEV_FULL`` (links to the devices), ``DELETE``,
            ``READ_ONLY_DIR``.
        edits: ``(path, function)``: the file's bytes are replaced by the function's
            result on them (after ``files``).
        invalid: the input is invalid, so exit 0 is a silent accept.
        outputs: paths the command may write (files or folders).
    """

    kind: str
    name: str
    argv: tuple[str, ...]
    files: dict[str, bytes | str] = field(default_factory=dict)
    edits: tuple[tuple[str, Callable[[bytes], bytes]], ...] = ()
    invalid: bool = False
    outputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Result:
    """What one case did."""

    case: Case
    outcome: str
    returncode: int | None
    seconds: float
    detail: str


def build_template(folder: Path) -> Path:
    """Make the work folder every case starts from (run once per session).

    It holds ``domains/`` (tower, sort, duplo), ``fix.csv`` (the tower-5 example),
    ``g.json`` (its grounded plan), ``demo/`` (a simulated tower-3 demo), ``params.json``
    (the default model), ``gaipat/`` (the test GAIPAT trial) and ``out/`` (empty).
    """
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copytree(ROOT / "domains", folder / "domains")
    shutil.copy(ROOT / "examples" / "tower-5" / "fixations.csv", folder / "fix.csv")
    shutil.copytree(ROOT / "tests" / "data" / "gaipat", folder / "gaipat")
    (folder / "out").mkdir()
    tower = ("domains/tower/domain.pddl", "domains/tower/problems/tower-5.pddl")
    ground = ["ground", "fix.csv", "--domain", tower[0], "--problem", tower[1]]
    simulate = [
        "simulate",
        "--domain",
        tower[0],
        "--problem",
        "domains/tower/problems/tower-3.pddl",
        "--out",
        "demo",
    ]
    steps = [[*ground, "--table-radius", "0.6", "--out", "g.json"], [*simulate, "--seed", "1"]]
    for argv in steps:
        proc = subprocess.run(
            [sys.executable, "-m", "glide_plan", *argv],
            cwd=folder,
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"template: glide {' '.join(argv)} failed: {proc.stderr}")
    from grounding.methods.registry import DEFAULT_PARAMS

    (folder / "params.json").write_text(DEFAULT_PARAMS["exact"].model_dump_json(indent=2) + "\n")
    from fuzz.recordings import add_to_template  # vendor exports, learn inputs, places

    add_to_template(folder)
    return folder


def _snapshot(folder: Path) -> dict[str, str]:
    """Every path under ``folder`` -> a digest of its content (or its kind)."""
    out: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for d in dirnames:
            p = Path(dirpath) / d
            out[str(p.relative_to(folder))] = "<dir>"
        for f in filenames:
            p = Path(dirpath) / f
            rel = str(p.relative_to(folder))
            try:
                st = p.lstat()
            except OSError:
                continue
            if not os.path.isfile(p) or p.is_symlink():
                out[rel] = f"<special {st.st_mode:o}>"
                continue
            try:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError:
                out[rel] = "<unreadable>"
    return out


def _prepare(folder: Path, files: dict[str, bytes | str]) -> None:
    for rel, content in files.items():
        p = folder / rel
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.exists() or p.is_symlink():
            p.unlink()
        if content == DELETE:
            continue
        p.parent.mkdir(parents=True, exist_ok=True)
        if content == DIR:
            p.mkdir()
        elif content == FIFO:
            os.mkfifo(p)
        elif content == DEV_ZERO:
            p.symlink_to("/dev/zero")
        elif content == DEV_FULL:
            p.symlink_to("/dev/full")
        elif content == READ_ONLY_DIR:
            p.mkdir()
            p.chmod(0o555)
        else:
            assert isinstance(content, bytes)
            p.write_bytes(content)


def _limit_memory() -> None:  # runs in the child before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_B, MEMORY_LIMIT_B))


def _bad_numbers(value: object, key: str = "") -> str | None:
    """A path to a non-finite or null number in a JSON value, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"{key}={value}"
    if isinstance(value, dict):
        for k, v in value.items():
            if v is None and k in _NUMERIC_KEYS:
                return f"{key}.{k}=null"
            found = _bad_numbers(v, f"{key}.{k}")
            if found:
                return found
    if isinstance(value, list):
        for i, v in enumerate(value):
            if v is None:
                return f"{key}[{i}]=null"
            found = _bad_numbers(v, f"{key}[{i}]")
            if found:
                return found
    return None


def _strict_json(text: str) -> object:
    def refuse(name: str) -> object:
        raise ValueError(f"bare {name} (not JSON)")

    return json.loads(text, parse_constant=refuse)


def _check_output(path: Path) -> str | None:
    """Why a written output is not valid, or None."""
    if path.is_dir():
        for p in sorted(path.rglob("*.json")):
            why = _check_output(p)
            if why:
                return why
        return None
    if path.suffix != ".json":
        return None
    try:
        data = _strict_json(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as err:
        return f"{path.name}: {err}"
    bad = _bad_numbers(data)
    return f"{path.name}: {bad}" if bad else None


def classify(
    case: Case,
    returncode: int | None,
    stdout: str,
    stderr: str,
    before: dict[str, str],
    after: dict[str, str],
) -> tuple[str, str]:
    """The outcome of a run and a one-line detail."""
    if returncode is None:
        return "hang", "killed at the timeout"
    if "Traceback (most recent call last)" in stderr or returncode < 0:
        tail = [ln for ln in stderr.strip().splitlines() if ln.strip()]
        last = tail[-1] if tail else f"signal {-returncode}"
        where = [ln.strip() for ln in tail if ln.strip().startswith('File "')]
        return "traceback", f"{last[:160]} @ {where[-1][:160] if where else '?'}"
    declared = {o.rstrip("/") for o in case.outputs}

    def is_output(rel: str) -> bool:
        return any(rel == o or rel.startswith(o + "/") for o in declared)

    changed = sorted(
        rel for rel in before if rel in after and after[rel] != before[rel] and not is_output(rel)
    )
    removed = sorted(rel for rel in before if rel not in after and not is_output(rel))
    new = sorted(rel for rel in after if rel not in before)
    tmp = [rel for rel in new if rel.endswith(".tmp") or ".tmp" in Path(rel).name]
    if changed or removed:
        return "input-modified", f"changed: {(changed + removed)[:3]}"
    if tmp:
        return "partial-output", f"left {tmp[:3]}"
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if returncode != 0:
        written = [rel for rel in new] + [
            rel for rel in before if rel in after and after[rel] != before[rel]
        ]
        if written:
            return "partial-output", f"exit {returncode} but wrote {written[:3]}"
        if len(lines) != 1 or not lines[0].startswith("glide: ") or returncode != 1:
            return "multi-line", f"exit {returncode}: {' | '.join(lines)[:200]}"
        return "error", lines[0][:200]
    if case.invalid:
        return "silent-accept", f"exit 0: {' | '.join(lines)[-200:]}"
    if "--json" in case.argv or (case.argv[:1] == ("execute",) and "--out" not in case.argv):
        try:
            bad = _bad_numbers(_strict_json(stdout))
        except ValueError as err:
            bad = f"stdout: {err}"
        if bad:
            return "bad-output", bad
    for o in case.outputs:
        rel = o.rstrip("/")
        if rel in after and after.get(rel) != before.get(rel):
            why = _check_output(Path(o))  # resolved by the caller's cwd
            if why:
                return "bad-output", why
    return "ok", (lines[-1] if lines else "")[:200]


def run_case(case: Case, template: Path, timeout_s: float, scratch: Path) -> Result:
    """Run one case in a fresh copy of ``template`` and classify it."""
    work = Path(tempfile.mkdtemp(prefix="case-", dir=scratch))
    shutil.copytree(template, work, dirs_exist_ok=True)
    _prepare(work, case.files)
    for rel, edit in case.edits:
        target = work / rel
        target.write_bytes(edit(target.read_bytes()))
    before = _snapshot(work)
    start = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "glide_plan", *case.argv],
        cwd=work,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        errors="replace",
        start_new_session=True,
        preexec_fn=_limit_memory,
        env={**os.environ, "COLUMNS": "100", "PYTHONHASHSEED": "0"},
    )
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
        returncode: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        returncode = None
    seconds = time.monotonic() - start
    after = _snapshot(work)
    cwd = Path.cwd()
    try:
        os.chdir(work)
        outcome, detail = classify(case, returncode, stdout, stderr, before, after)
    finally:
        os.chdir(cwd)
    for dirpath, dirnames, _ in os.walk(work):
        for d in dirnames:
            with contextlib.suppress(OSError):
                os.chmod(Path(dirpath) / d, 0o755)
    shutil.rmtree(work, ignore_errors=True)
    return Result(case, outcome, returncode, seconds, detail)


def run_cases(
    cases: Iterable[Case],
    timeout_s: float = 60.0,
    jobs: int = 2,
    on_result: Callable[[Result], None] | None = None,
) -> list[Result]:
    """Run every case (``jobs`` at a time) and return their results in case order."""
    cases = list(cases)
    with tempfile.TemporaryDirectory(prefix="glide-fuzz-") as tmp:
        scratch = Path(tmp)
        template = build_template(scratch / "template")
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_case, c, template, timeout_s, scratch) for c in cases]
            results = []
            for f in futures:
                r = f.result()
                if on_result is not None:
                    on_result(r)
                results.append(r)
    return results


def summarise(results: list[Result]) -> str:
    """A table of outcome counts per input kind, then every failure on one line."""
    by_kind: dict[str, Counter[str]] = defaultdict(Counter)
    for r in results:
        by_kind[r.case.kind][r.outcome] += 1
    cols = OUTCOMES
    head = f"{'kind':10s} {'cases':>5s} " + " ".join(f"{c[:9]:>9s}" for c in cols)
    lines = [head]
    total: Counter[str] = Counter()
    for kind in sorted(by_kind):
        counts = by_kind[kind]
        total.update(counts)
        n = sum(counts.values())
        lines.append(f"{kind:10s} {n:5d} " + " ".join(f"{counts[c]:9d}" for c in cols))
    n = sum(total.values())
    lines.append(f"{'total':10s} {n:5d} " + " ".join(f"{total[c]:9d}" for c in cols))
    slow = sorted(results, key=lambda r: -r.seconds)[:3]
    lines.append(
        "slowest: " + ", ".join(f"{r.case.kind}/{r.case.name} {r.seconds:.1f} s" for r in slow)
    )
    failures = [r for r in results if r.outcome not in GOOD]
    if failures:
        lines.append(f"failures ({len(failures)}):")
        for r in failures:
            lines.append(f"  {r.outcome:14s} {r.case.kind}/{r.case.name}: {r.detail}")
    return "\n".join(lines)
