"""Rendered benchmark of 3D gaze: Neon exports -> ``glide import neon --markers`` -> table error.

A textured table with 10 AprilTags (tag36h11, 6 cm) is rendered through Neon's real
distorted lens (1600x1200 intrinsics scaled to the video size) from a seated person's
moving head (sway, fast head turns when the gaze jumps, two look-aways with no tag in
view); gaze at 200 Hz with 0, 0.5 and 1 degree of angular noise (standard deviation per
axis) is written in the Pupil Cloud export format. Each export is imported with the real
command (``glide import neon EXPORT --markers M --out DEMO --fixations none``) and its
per-sample ``gaze_table_diagnostics.csv`` is scored against the true table points.

Figures, per noise level:

- coverage: share of on-table gaze samples placed, among samples whose frame shows at
  least one whole tag (target >= 95 %);
- median and 95th-percentile table error (cm) of the placed samples;
- the geometric floor: the error of the same noisy ray cast under the TRUE head pose
  (targets: median <= 1.2x floor and <= 2 mm at zero noise; p95 <= 3x floor);
- a reference measured in the same run: tags per frame, each sample taking its nearest
  frame's tag pose (no interpolation), scored the same way.

Run: ``python benchmarks/bench_gaze3d.py`` (add ``--seconds 20 --size 800x600`` for a
longer, larger render; ``--keep DIR`` keeps the exports and demo folders).
"""

from __future__ import annotations

import argparse
import csv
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

from perception.gaze3d.head_pose import estimate_frame_poses  # noqa: E402
from perception.gaze3d.scene_video import SceneVideo, read_neon_world_timestamps  # noqa: E402
from perception.geometry.camera import read_neon_scene_camera  # noqa: E402
from perception.geometry.raycast import cast_to_table  # noqa: E402

NOISE_DEG = [0.0, 0.5, 1.0]


def read_diagnostics(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(r["t"]) for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    placed = np.array([r["status"] == "placed" for r in rows])
    return t, xy.reshape(-1, 2), placed


def nearest_frame_reference(export: render_neon.RenderedExport) -> np.ndarray:
    """Table points from each sample's nearest frame's tag pose (no interpolation)."""
    folder = export.folder
    ts = read_neon_world_timestamps(folder / "world_timestamps.csv")
    frame_t = (ts - export.start_ns) / 1e9
    cam = read_neon_scene_camera(
        folder / "scene_camera.json", (export.camera.width_px, export.camera.height_px)
    )
    video = SceneVideo(next(folder.glob("*.mp4")), frame_t.shape[0])
    frames = estimate_frame_poses(video.frames(), frame_t, render_neon.layout(), cam)
    idx = np.clip(np.searchsorted(frame_t, export.gaze_t_s), 1, frame_t.shape[0] - 1)
    near = np.where(
        np.abs(frame_t[idx - 1] - export.gaze_t_s) < np.abs(frame_t[idx] - export.gaze_t_s),
        idx - 1,
        idx,
    )
    poses = frames.table_from_camera[near]
    rays = cam.pixels_to_rays(export.gaze_px)
    hits = cast_to_table(rays, poses)
    return hits.table_xy_m


def score(export: render_neon.RenderedExport, demo: Path) -> dict[str, float]:
    t, xy, placed = read_diagnostics(demo / "gaze_table_diagnostics.csv")
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    gt_t = export.gaze_t_s[written]
    if t.shape[0] != gt_t.shape[0] or np.max(np.abs(t - gt_t)) > 1e-3:
        raise SystemExit(f"{demo}: diagnostics rows do not match the written gaze samples")
    truth = export.true_xy_m[written]
    floor = export.floor_xy_m[written]
    den = export.on_table[written] & export.in_view[written]
    ok = den & placed
    err = np.linalg.norm(xy - truth, axis=1)
    ferr = np.linalg.norm(floor - truth, axis=1)
    ref = nearest_frame_reference(export)[written]
    rerr = np.linalg.norm(ref - truth, axis=1)
    rok = ok & np.isfinite(rerr)
    false_placed = int(np.count_nonzero(placed & ~export.on_table[written]))
    return {
        "samples": float(written.sum()),
        "denominator": float(den.sum()),
        "coverage": float(ok.sum() / max(den.sum(), 1)),
        "median_cm": float(np.median(err[ok]) * 100),
        "p95_cm": float(np.percentile(err[ok], 95) * 100),
        "floor_median_cm": float(np.median(ferr[ok]) * 100),
        "floor_p95_cm": float(np.percentile(ferr[ok], 95) * 100),
        "ref_median_cm": float(np.median(rerr[rok]) * 100),
        "ref_p95_cm": float(np.percentile(rerr[rok], 95) * 100),
        "false_placed": float(false_placed),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument(
        "--size", default="640x480", help="video WxH (Neon's 1600x1200 lens scaled)"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--keep", type=Path, default=None, help="keep exports and demo folders here"
    )
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        markers = root / "markers.toml"
        markers.write_text(render_neon.markers_toml())
        folders = [root / f"export_noise_{n:g}deg" for n in NOISE_DEG]
        start = time.perf_counter()
        exports = render_neon.render_exports(folders, NOISE_DEG, args.seconds, (w, h), args.seed)
        render_s = time.perf_counter() - start
        n_frames = exports[0].frame_t_s.shape[0]
        print(
            f"rendered {n_frames} frames of {w}x{h} ({args.seconds:g} s, 200 Hz gaze) in {render_s:.1f} s; "
            f"gaze samples whose frame shows a whole tag: {render_neon_in_view(exports[0]):.1%}"
        )
        rows = []
        for noise, export in zip(NOISE_DEG, exports, strict=True):
            demo = root / f"demo_noise_{noise:g}deg"
            cmd = ["glide", "import", "neon", str(export.folder), "--markers", str(markers)]
            cmd += ["--out", str(demo), "--fixations", "none", "--no-figure"]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            import_s = time.perf_counter() - t0
            if proc.returncode != 0:
                raise SystemExit(f"import failed: {proc.stderr.strip()}")
            rows.append((noise, score(export, demo), import_s))
    print()
    head = (
        f"{'noise':>6} {'cover':>7} {'median':>7} {'p95':>7} {'floor50':>7} {'floor95':>7} "
        f"{'med/fl':>6} {'p95/fl':>6} {'ref50':>6} {'ref95':>6} {'ref/fl':>6} {'false':>5} {'import':>7}"
    )
    print(head)
    print(
        f"{'deg':>6} {'%':>7} {'cm':>7} {'cm':>7} {'cm':>7} {'cm':>7} {'':>6} {'':>6} {'cm':>6} {'cm':>6} {'':>6} {'n':>5} {'s':>7}"
    )
    verdicts = []
    for noise, s, import_s in rows:
        med_ratio = s["median_cm"] / s["floor_median_cm"]
        p95_ratio = s["p95_cm"] / s["floor_p95_cm"]
        ref_ratio = s["ref_median_cm"] / s["floor_median_cm"]
        print(
            f"{noise:>6.1f} {100 * s['coverage']:>7.2f} {s['median_cm']:>7.3f} {s['p95_cm']:>7.3f} "
            f"{s['floor_median_cm']:>7.3f} {s['floor_p95_cm']:>7.3f} {med_ratio:>6.3f} {p95_ratio:>6.3f} "
            f"{s['ref_median_cm']:>6.3f} {s['ref_p95_cm']:>6.3f} {ref_ratio:>6.3f} {int(s['false_placed']):>5} "
            f"{import_s:>7.1f}"
        )
        verdicts.append((f"coverage >= 95% at {noise:g} deg", s["coverage"] >= 0.95))
        if noise == 0:
            verdicts.append(("median <= 2 mm at 0 deg", s["median_cm"] <= 0.2))
        else:
            verdicts.append((f"median <= 1.2x floor at {noise:g} deg", med_ratio <= 1.2))
            verdicts.append((f"p95 <= 3x floor at {noise:g} deg", p95_ratio <= 3.0))
    print()
    for name, ok in verdicts:
        print(f"  {'met    ' if ok else 'NOT MET'}  {name}")
    print(
        "\n(the floor at 0 deg is only the 0.001 px rounding of the written pixels, so its "
        "ratios are not targets)"
    )


def render_neon_in_view(export: render_neon.RenderedExport) -> float:
    return float(np.mean(export.in_view))


if __name__ == "__main__":
    main()
