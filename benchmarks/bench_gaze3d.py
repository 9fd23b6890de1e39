"""Rendered benchmark of 3D gaze: Neon exports -> ``glide import neon --markers`` -> table error.

A table with wood grain, a few flat things on it and 10 AprilTags (tag36h11, 6 cm) is
rendered through Neon's real distorted lens (1600x1200 intrinsics scaled to the video
size) from a seated person's moving head (sway, fast head turns when the gaze jumps,
two look-aways with no tag in view); gaze at 200 Hz with 0.5 and 1 degree of angular
noise (standard deviation per axis) is written in the Pupil Cloud export format. Two
renders: the tags in view throughout, and every tag covered by an object after
``--cover-after`` seconds (default 3). Each export is imported twice with the real
command (``python -m glide_plan import neon EXPORT --markers M --out DEMO --fixations
none``): with tag poses only (``--no-tracking``, the baseline measured in the same run)
and with tracking on the table's texture between tag sightings (the default), and its
per-sample ``gaze_table_diagnostics.csv`` is scored against the true table points.

Figures, per render, noise level and pose source:

- coverage: share of on-table gaze samples placed: with the tags covered, of every
  on-table sample (target >= 90 %); with the tags in view, of those whose frame shows a
  whole tag, as before (target: no lower than tags only);
- median and 95th-percentile table error (cm) of the placed samples, and the geometric
  floor: the error of the same noisy ray cast under the TRUE head pose (targets with
  the tags covered: median <= 1.5x floor, p95 <= 4x; in view: no worse than tags only);
- import CPU: the import process's user + system time over the recording's duration
  (target <= 2).

Run: ``python benchmarks/bench_gaze3d.py`` (``--cover-after 2 5``, ``--seed 2``,
``--noise 0 0.5 1``, ``--plain-table`` for a table without grain or things on it,
``--seconds 20 --size 800x600`` for a longer, larger render; ``--keep DIR`` keeps the
exports and demo folders).
"""

from __future__ import annotations

import argparse
import csv
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "perception" / "gaze3d"))  # the tests' Neon renderer

import render_neon  # noqa: E402

NOISE_DEG = [0.5, 1.0]


def read_diagnostics(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(r["t"]) for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    placed = np.array([r["status"] == "placed" for r in rows])
    return t, xy.reshape(-1, 2), placed


def score(export: render_neon.RenderedExport, demo: Path, all_on_table: bool) -> dict[str, float]:
    """Sample-by-sample figures of one import.

    ``all_on_table``: the denominator is every on-table sample (tags covered); else the
    on-table samples whose frame shows a whole tag (as for tags in view throughout).
    """
    t, xy, placed = read_diagnostics(demo / "gaze_table_diagnostics.csv")
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    gt_t = export.gaze_t_s[written]
    if t.shape[0] != gt_t.shape[0] or np.max(np.abs(t - gt_t)) > 1e-3:
        raise SystemExit(f"{demo}: diagnostics rows do not match the written gaze samples")
    truth = export.true_xy_m[written]
    floor = export.floor_xy_m[written]
    on = export.on_table[written]
    den = on if all_on_table else on & export.in_view[written]
    ok = den & placed
    err = np.linalg.norm(xy - truth, axis=1)
    ferr = np.linalg.norm(floor - truth, axis=1)
    false_placed = int(np.count_nonzero(placed & ~on))
    if not np.any(ok):
        nan = float("nan")
        return {
            "denominator": float(den.sum()),
            "coverage": 0.0,
            "median_cm": nan,
            "p95_cm": nan,
            "floor_median_cm": nan,
            "floor_p95_cm": nan,
            "false_placed": float(false_placed),
            "coverage_all": 0.0,
        }
    return {
        "samples": float(written.sum()),
        "denominator": float(den.sum()),
        "coverage": float(ok.sum() / max(den.sum(), 1)),
        "coverage_all": float((on & placed).sum() / max(on.sum(), 1)),
        "median_cm": float(np.median(err[ok]) * 100),
        "p95_cm": float(np.percentile(err[ok], 95) * 100),
        "floor_median_cm": float(np.median(ferr[ok]) * 100),
        "floor_p95_cm": float(np.percentile(ferr[ok], 95) * 100),
        "false_placed": float(false_placed),
    }


def import_cpu_s(cmd: list[str]) -> float:
    """Run one import; its CPU time (user + system of the child), seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"import failed: {proc.stderr.strip()}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument(
        "--size", default="640x480", help="video WxH (Neon's 1600x1200 lens scaled)"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--cover-after",
        type=float,
        nargs="*",
        default=[3.0],
        help="renders whose tags are covered after these seconds (besides tags in view)",
    )
    parser.add_argument("--noise", type=float, nargs="*", default=NOISE_DEG)
    parser.add_argument(
        "--plain-table",
        action="store_true",
        help="the table without grain or things on it (only smooth blotches)",
    )
    parser.add_argument(
        "--keep", type=Path, default=None, help="keep exports and demo folders here"
    )
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    scenarios: list[float | None] = [None, *args.cover_after]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        markers = root / "markers.toml"
        markers.write_text(render_neon.markers_toml())
        for cover in scenarios:
            tag = "in-view" if cover is None else f"cover{cover:g}s"
            folders = [root / f"export_{tag}_noise_{n:g}deg" for n in args.noise]
            start = time.perf_counter()
            exports = render_neon.render_exports(
                folders,
                args.noise,
                args.seconds,
                (w, h),
                args.seed,
                cover_tags_after_s=cover,
                detail=not args.plain_table,
            )
            print(
                f"{tag}: rendered {exports[0].frame_t_s.shape[0]} frames of {w}x{h} "
                f"({args.seconds:g} s, 200 Hz gaze) in {time.perf_counter() - start:.1f} s; "
                f"gaze samples whose frame shows a whole tag: {np.mean(exports[0].in_view):.1%}",
                flush=True,
            )
            for noise, export in zip(args.noise, exports, strict=True):
                for tracking in (False, True):
                    demo = root / f"demo_{tag}_noise_{noise:g}deg_{'vo' if tracking else 'tags'}"
                    cmd = [sys.executable, "-m", "glide_plan", "import", "neon"]
                    cmd += [str(export.folder), "--markers", str(markers), "--out", str(demo)]
                    cmd += ["--fixations", "none", "--no-figure"]
                    cmd += ["--tracking" if tracking else "--no-tracking"]
                    cpu_s = import_cpu_s(cmd)
                    s = score(export, demo, all_on_table=cover is not None)
                    rows.append((tag, noise, tracking, s, cpu_s))
    print()
    print(
        "coverage: placed share of the on-table samples (tags covered: all of them; tags in "
        "view: those whose frame shows a whole tag, as before); errors over the placed ones"
    )
    head = (
        f"{'render':>10} {'noise':>5} {'poses':>12} {'cover%':>7} {'all%':>6} {'median':>7} "
        f"{'p95':>7} {'floor50':>7} {'floor95':>7} {'med/fl':>6} {'p95/fl':>6} {'false':>5} "
        f"{'cpu s':>6} {'cpu/dur':>7}"
    )
    print(head)
    verdicts = []
    for tag, noise, tracking, s, cpu_s in rows:
        med_ratio = s["median_cm"] / s["floor_median_cm"]
        p95_ratio = s["p95_cm"] / s["floor_p95_cm"]
        how = "tags+tracked" if tracking else "tags only"
        print(
            f"{tag:>10} {noise:>5.1f} {how:>12} {100 * s['coverage']:>7.2f} "
            f"{100 * s['coverage_all']:>6.1f} {s['median_cm']:>7.3f} {s['p95_cm']:>7.3f} "
            f"{s['floor_median_cm']:>7.3f} {s['floor_p95_cm']:>7.3f} {med_ratio:>6.3f} "
            f"{p95_ratio:>6.3f} {int(s['false_placed']):>5} {cpu_s:>6.1f} "
            f"{cpu_s / args.seconds:>7.2f}"
        )
        if not tracking or noise == 0:
            continue
        if tag == "in-view":
            base = next(r[3] for r in rows if r[0] == tag and r[1] == noise and not r[2])
            verdicts.append(
                (
                    f"{tag} {noise:g} deg: coverage no lower than tags only",
                    s["coverage"] >= base["coverage"] - 0.002,
                )
            )
            verdicts.append(
                (
                    f"{tag} {noise:g} deg: median no worse than tags only (+2%)",
                    s["median_cm"] <= 1.02 * base["median_cm"],
                )
            )
        else:
            verdicts.append((f"{tag} {noise:g} deg: coverage >= 90%", s["coverage"] >= 0.90))
            verdicts.append((f"{tag} {noise:g} deg: median <= 1.5x floor", med_ratio <= 1.5))
            verdicts.append((f"{tag} {noise:g} deg: p95 <= 4x floor", p95_ratio <= 4.0))
        verdicts.append(
            (f"{tag} {noise:g} deg: import CPU <= 2x the duration", cpu_s <= 2 * args.seconds)
        )
    print()
    for name, ok in verdicts:
        print(f"  {'met    ' if ok else 'NOT MET'}  {name}")


if __name__ == "__main__":
    main()
