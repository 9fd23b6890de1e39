"""The whole chain on rendered tower-5 demonstrations: simulate -> Neon export -> import -> ground.

For each seed, ``glide simulate`` makes a tower-5 demonstration (table-frame gaze at
200 Hz following the plan, with its truth). The gaze is rendered as a Neon Cloud export:
a round table (radius 0.6 m, as the simulator's) with 12 AprilTags near its rim, seen
through Neon's real lens from a head above the simulator's person that follows the gaze
(fast turns on jumps); each gaze point is projected into the moving camera at its true
pose (plus ``--noise`` degrees per axis). ``glide import neon --markers`` maps it back
onto the table and both folders are grounded and scored with ``glide evaluate``: the
cubes found within 10 cm from the imported gaze against those from the table-frame gaze
itself (target: within 1 point).

The cubes themselves are not drawn (only the table and the tags): the renderer is flat.

Run: ``python benchmarks/bench_gaze3d_chain.py`` (``--seeds 4 --noise 0.5``).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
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

from perception.gaze3d.markers import MarkersFile, layout_from_model  # noqa: E402

PROBLEM = ROOT / "domains" / "tower" / "problems" / "tower-5.pddl"
RADIUS_M = 0.6
#: Tags near the rim of the round table: id -> (x, y, yaw), every 30 degrees at r = 0.52 m.
RIM_TAGS = {
    i: (
        round(0.52 * math.cos(math.radians(30 * i)), 4),
        round(0.52 * math.sin(math.radians(30 * i)), 4),
        float(30 * i),
    )
    for i in range(12)
}


def run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:3])} failed: {proc.stderr.strip()}")
    return proc.stdout + proc.stderr


def read_sim(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    data = np.genfromtxt(folder / "fixations.csv", delimiter=",", names=True)
    return np.asarray(data["t"], float), np.column_stack([data["x"], data["y"]])


def evaluate(folder: Path) -> dict[str, float]:
    out = run(["glide", "evaluate", str(folder), "--json"])
    start = out.index("{")
    summary = json.loads(out[start : out.rindex("}") + 1])
    return dict(summary)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--noise", type=float, default=0.5, help="gaze noise, degrees per axis")
    parser.add_argument("--size", default="640x480")
    parser.add_argument(
        "--head-order",
        type=int,
        default=1,
        help="1: head turns start at full speed; 2: they accelerate smoothly",
    )
    parser.add_argument(
        "--fixations",
        default="none",
        help="detector of the import (none: every sample, like the simulator's fixations.csv)",
    )
    parser.add_argument("--keep", type=Path, default=None)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    layout = layout_from_model(MarkersFile(family="tag36h11", size_m=0.06, tags=RIM_TAGS))
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        sim_root, cam_root = root / "sim", root / "camera"
        for r in (sim_root, cam_root):
            shutil.rmtree(r, ignore_errors=True)
            r.mkdir(parents=True)
        markers = root / "markers.toml"
        markers.write_text(render_neon.markers_toml(RIM_TAGS, 0.06))
        per_sample = []
        start = time.perf_counter()
        for seed in range(args.seeds):
            name = f"tower5-seed{seed}"
            sim = sim_root / name
            run(
                [
                    "glide",
                    "simulate",
                    "--problem",
                    str(PROBLEM),
                    "--out",
                    str(sim),
                    "--rate",
                    "200",
                    "--seed",
                    str(seed),
                ]
            )
            t, xy = read_sim(sim)
            finite = np.all(np.isfinite(xy), axis=1)
            on = finite & (np.hypot(xy[:, 0], xy[:, 1]) <= RADIUS_M)
            xyz = np.column_stack([np.where(finite[:, None], xy, np.nan), np.zeros(t.shape[0])])
            rng = np.random.default_rng(100 + seed)
            pose_fn = render_neon.following_head(
                t, xyz, (0.0, -0.70, 0.60), rng, aim_offset_y_m=0.05, order=args.head_order
            )
            scenario = render_neon.Scenario(t - t[0], xyz, on, pose_fn)
            export_dir = root / "exports" / name
            shutil.rmtree(export_dir, ignore_errors=True)
            (export,) = render_neon.render_exports(
                [export_dir],
                [args.noise],
                duration_s=float(t[-1] - t[0]) + 0.05,
                size_px=(w, h),
                seed=seed,
                tags=layout,
                scenario=scenario,
                table_origin_m=(-RADIUS_M, -RADIUS_M),
                table_size_m=(2 * RADIUS_M, 2 * RADIUS_M),
                table_radius_m=RADIUS_M,
            )
            demo = cam_root / name
            run(
                [
                    "glide",
                    "import",
                    "neon",
                    str(export.folder),
                    "--markers",
                    str(markers),
                    "--out",
                    str(demo),
                    "--fixations",
                    args.fixations,
                    "--no-figure",
                ]
            )
            for extra in ("truth.json", "scene.json"):
                shutil.copyfile(sim / extra, demo / extra)
            diag = np.genfromtxt(
                demo / "gaze_table_diagnostics.csv",
                delimiter=",",
                names=True,
                dtype=None,
                encoding="utf-8",
            )
            placed = diag["status"] == "placed"
            written = np.all(np.isfinite(export.gaze_px), axis=1)
            truth = xy[written]
            got = np.column_stack([diag["x"], diag["y"]])
            counted = on[written] & export.in_view[written]
            err = np.linalg.norm(got - truth, axis=1)[placed & counted]
            floor = np.linalg.norm(export.floor_xy_m[written] - truth, axis=1)[placed & counted]
            per_sample.append((name, placed[counted].mean(), np.median(err), np.median(floor)))
        sim_eval, cam_eval = evaluate(sim_root), evaluate(cam_root)
        took = time.perf_counter() - start
    print(
        f"{args.seeds} tower-5 demonstrations, gaze noise {args.noise:g} deg per axis, video {w}x{h}, "
        f"import --fixations {args.fixations}, head order {args.head_order}; {took:.0f} s"
    )
    print(f"{'demo':<16} {'coverage':>9} {'median cm':>10} {'floor cm':>9}")
    for name, cov, med, fl in per_sample:
        print(f"{name:<16} {100 * cov:>8.2f}% {100 * med:>10.3f} {100 * fl:>9.3f}")
    keys = [
        k
        for k in (
            "within_10cm",
            "within_5cm",
            "median_error_m",
            "plan_exact_rate",
            "plan_equivalent_rate",
        )
        if k in sim_eval
    ]
    print(f"\n{'glide evaluate':<22} {'table-frame gaze':>18} {'via the scene video':>20}")
    for k in keys:
        a, b = sim_eval.get(k), cam_eval.get(k)
        print(f"{k:<22} {a!s:>18.6} {b!s:>20.6}")
    if "within_10cm" in sim_eval:
        diff = 100 * (float(sim_eval["within_10cm"]) - float(cam_eval["within_10cm"]))
        print(
            f"\nwithin 10 cm: {diff:+.1f} points lost through the video ({'met' if diff <= 1.0 else 'NOT MET'}: target <= 1 point)"
        )


if __name__ == "__main__":
    main()
