"""What a surface import should write as the fixation program: samples or fixation events?

Run: ``python benchmarks/bench_fixation_program.py [--demos 12] [--rate 60]``

``glide simulate`` writes N tower-5 demonstrations (round table, radius 0.6 m). Each is
grounded (``glide evaluate``, exact) three ways: from every sample (what
``glide import ... --fixations none`` writes), from one point per I-DT fixation, and
from one point per I-VT fixation (the mean of its samples at its start time, what
``--fixations idt|ivt`` write), the detectors' angles from a 0.6 m viewing distance,
as for surface exports. Printed: objects within 10 cm and 5 cm, median error, and how
many demos could be grounded at all. The baseline is the sample stream.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from perception.fixations.detection import detect_idt, detect_ivt, rays_from_plane  # noqa: E402
from perception.recordings.import_demo import IDT_PARAMETERS, IVT_PARAMETERS  # noqa: E402

PROBLEM = ROOT / "domains" / "tower" / "problems" / "tower-5.pddl"


def _events_program(src: Path, dst: Path, method: str) -> None:
    """Copy a demo folder, its fixations.csv replaced by one row per detected fixation."""
    shutil.copytree(src, dst)
    a = np.genfromtxt(src / "fixations.csv", delimiter=",", names=True)
    ok = np.isfinite(a["x"]) & np.isfinite(a["y"])
    t, xy, label = a["t"][ok], np.column_stack([a["x"], a["y"]])[ok], a["label"][ok]
    rays = rays_from_plane(xy, 0.6)
    if method == "idt":
        ev = detect_idt(t, rays, None, **IDT_PARAMETERS)
    else:
        ev = detect_ivt(t, rays, **IVT_PARAMETERS)
    rows = ["t,x,y,label"]
    for s, e in zip(ev.start_index.tolist(), ev.end_index.tolist(), strict=True):
        m = xy[s : e + 1].mean(axis=0)
        values, counts = np.unique(label[s : e + 1], return_counts=True)
        rows.append(f"{t[s]:.4f},{m[0]:.5f},{m[1]:.5f},{int(values[counts.argmax()])}")
    (dst / "fixations.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")


def _evaluate(folder: Path) -> tuple[dict[str, float], int]:
    """``glide evaluate --json`` (per demo if one cannot be grounded: it counts as failed)."""
    errors: list[float] = []
    failed = 0
    whole = subprocess.run(
        [sys.executable, "-m", "glide_plan", "evaluate", str(folder), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    demos = [] if whole.returncode == 0 else sorted(folder.iterdir())
    if whole.returncode == 0:
        errors = json.loads(whole.stdout)["errors_m"]
    for demo in demos:  # one demo failed: find which, score the others
        res = subprocess.run(
            [sys.executable, "-m", "glide_plan", "evaluate", str(demo), "--json"],
            capture_output=True,
            text=True,
            check=False,
        )
        if res.returncode != 0:
            failed += 1
            continue
        errors += json.loads(res.stdout)["errors_m"]
    e = np.asarray(errors)
    stats = {
        "within_10cm": float(np.mean(e <= 0.10)) if e.size else float("nan"),
        "within_5cm": float(np.mean(e <= 0.05)) if e.size else float("nan"),
        "median_cm": float(np.median(e) * 100) if e.size else float("nan"),
    }
    return stats, failed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=12)
    parser.add_argument("--rate", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=100)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "samples"
        subprocess.run(
            [sys.executable, "-m", "glide_plan", "simulate", "--problem", str(PROBLEM),
             "--out", str(raw), "--count", str(args.demos), "--seed", str(args.seed),
             "--table-radius", "0.6", "--rate", str(args.rate)],
            check=True, capture_output=True,
        )  # fmt: skip
        rows = []
        for name in ("samples", "idt", "ivt"):
            folder = raw if name == "samples" else Path(tmp) / name
            if name != "samples":
                folder.mkdir()
                for demo in sorted(raw.iterdir()):
                    _events_program(demo, folder / demo.name, name)
            stats, failed = _evaluate(folder)
            rows.append([
                "every sample (baseline)" if name == "samples" else f"one row per {name.upper()} fixation",
                f"{args.demos - failed}/{args.demos}",
                f"{stats['within_10cm']:.1%}", f"{stats['within_5cm']:.1%}", f"{stats['median_cm']:.2f}",
            ])  # fmt: skip
    print(f"tower-5, {args.demos} simulated demos at {args.rate:g} Hz (seeds {args.seed}..)")
    print(table(rows, ["fixation program", "grounded", "within 10 cm", "within 5 cm", "median cm"]))


if __name__ == "__main__":
    main()
