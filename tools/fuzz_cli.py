"""Fuzz the ``glide`` CLI: the seed cases of ``tests/fuzz/corpus.py`` and seeded mutations.

Each case runs ``python -m glide_plan`` as a subprocess in a fresh work folder with a
timeout and is classified (see ``tests/fuzz/harness.py``); the counts per input kind
and every failure are printed.

    python tools/fuzz_cli.py                      # long form: seeds + 2,000 mutations, 60 s
    python tools/fuzz_cli.py --quick --timeout 20 # the CI form (also run by pytest)
    python tools/fuzz_cli.py --only pddl,options --mutations 200
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the repository before tests/: tests/grounding and its peers mirror the packages' names
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from fuzz.corpus import mutation_cases, quick_cases, seed_cases  # noqa: E402
from fuzz.harness import GOOD, Result, run_cases, summarise  # noqa: E402


def _row(r: Result) -> dict[str, object]:
    return {
        "kind": r.case.kind,
        "name": r.case.name,
        "argv": r.case.argv,
        "outcome": r.outcome,
        "returncode": r.returncode,
        "seconds": round(r.seconds, 2),
        "detail": r.detail,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutations", type=int, default=2000, help="random cases (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the mutations")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per case")
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once")
    parser.add_argument("--quick", action="store_true", help="the CI form only")
    parser.add_argument("--no-seeds", action="store_true", help="mutations only")
    parser.add_argument("--only", help="comma list of input kinds")
    parser.add_argument("--json", type=Path, help="also write every result to this file")
    parser.add_argument(
        "--jsonl", type=Path, help="append each result to this file as it ends (one JSON a line)"
    )
    args = parser.parse_args(argv)
    if args.quick:
        cases = quick_cases()
    else:
        cases = ([] if args.no_seeds else seed_cases()) + mutation_cases(args.mutations, args.seed)
    if args.only:
        kinds = set(args.only.split(","))
        cases = [c for c in cases if c.kind in kinds]
    print(f"{len(cases)} cases, timeout {args.timeout:g} s, {args.jobs} at a time", flush=True)
    start = time.monotonic()
    done = [0]

    log = args.jsonl.open("a") if args.jsonl else None

    def progress(r: Result) -> None:
        done[0] += 1
        if log is not None:
            log.write(json.dumps(_row(r)) + "\n")
            log.flush()
        if r.outcome not in GOOD:
            where = f"{r.case.kind}/{r.case.name}"
            print(f"[{done[0]}/{len(cases)}] {r.outcome}: {where}: {r.detail}", flush=True)
        elif done[0] % 100 == 0:
            print(f"[{done[0]}/{len(cases)}] {time.monotonic() - start:.0f} s", flush=True)

    results = run_cases(cases, timeout_s=args.timeout, jobs=args.jobs, on_result=progress)
    print(summarise(results))
    print(f"wall time {time.monotonic() - start:.0f} s")
    if args.json:
        args.json.write_text(json.dumps([_row(r) for r in results], indent=1) + "\n")
    return 0 if all(r.outcome in GOOD for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
