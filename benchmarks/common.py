"""Small helpers shared by the benchmarks: timings, peak memory, tables, git trees."""

from __future__ import annotations

import statistics
import subprocess
import tarfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from io import BytesIO
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


def timed(func: Callable[[], T], repeat: int = 5) -> tuple[T, float]:
    """Run ``func`` ``repeat`` times; return its last result and the median seconds."""
    times = []
    result: T | None = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = func()
        times.append(time.perf_counter() - start)
    assert result is not None
    return result, statistics.median(times)


def peak_mb(func: Callable[[], T]) -> tuple[T, float]:
    """Run ``func`` once under tracemalloc; return its result and the peak in MB."""
    tracemalloc.start()
    try:
        result = func()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return result, peak / 1e6


def table(rows: list[list[str]], header: list[str]) -> str:
    """A plain text table."""
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*map(str, r)) for r in rows]
    return "\n".join(lines)


def extract_tree(rev: str, into: Path, repo: Path, paths: Sequence[str]) -> Path:
    """The folders ``paths`` of git revision ``rev`` of ``repo``, extracted under ``into``.

    Exits with one line naming the revision when git cannot archive it.
    """
    proc = subprocess.run(
        ["git", "-C", str(repo), "archive", rev, *paths], capture_output=True, check=False
    )
    if proc.returncode != 0:
        message = proc.stderr.decode(errors="replace").strip().splitlines()
        raise SystemExit(f"git archive {rev} failed: {message[-1] if message else 'no output'}")
    into.mkdir(parents=True)
    with tarfile.open(fileobj=BytesIO(proc.stdout)) as tar:
        tar.extractall(into, filter="data")
    return into
