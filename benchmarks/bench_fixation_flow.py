"""Head motion from the scene video: ``--fixations vendor-like-flow`` on rendered Neon exports.

No fixture with vendor fixations has a scene video (the Neon native fixtures' videos
are stubs upstream), so the optic-flow compensation is measured on rendered Pupil Cloud
exports whose true fixations are known: the eye holds a table point while the head
turns at 20-100 deg/s (VOR), through Neon's real lens at Neon's 1600x1200 and 200 Hz
gaze (``tests/perception/gaze3d/render_vor.py``). Each export is imported with the real
command three ways:

- ``vendor-like-flow``: head rotation from the scene video's optic flow;
- ``vendor-like, IMU``: the same export with an ``imu.csv`` of the same head motion
  (Neon's gyroscope axes, 110 Hz, 0.2 deg/s noise and a 0.3 deg/s bias per axis);
- ``vendor-like, no IMU`` (the baseline, measured in the same run): no compensation.

Printed per render and gaze noise: event F1 (IoU >= 0.5) and sample kappa of each
detector's ``fixations_camera.csv`` against the true fixations, and of
``vendor-like-flow`` against ``vendor-like, IMU``; the import's CPU time over the
recording's length; and the flow's rate error against the true head rotation per frame
pair (median and 95th percentile of the vector error, deg/s). Then medians over the
renders and the ratio of each detector's medians to the baseline's. Target (the
vendor's own agreement asked of a video-compensated detector): F1 >= 0.9 and kappa >=
0.8 against the truth.

First, the one real recording with a scene video found with a permissive licence
(``tests/data/recordings/neon-cloud-video``: a real Neon recording, 4.7 s, its video
re-encoded at 400x300, its gyroscope kept; no vendor fixations): the flow's rate
against the recording's gyroscope per frame pair, and ``vendor-like-flow`` and
``vendor-like`` without the gyroscope against ``vendor-like`` with it.

Run: ``python benchmarks/bench_fixation_flow.py`` (``--seeds 1 2 3``, ``--seconds 15``,
``--noise 0.1 0.3``, ``--peak 20 100``, ``--size 1600x1200``, ``--keep DIR``;
``--real-only``: the real recording only, a few seconds). About 2-5 minutes per render
on one core.
"""

from __future__ import annotations

import argparse
import csv
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "perception" / "gaze3d"))  # the tests' renderers

import render_neon  # noqa: E402
import render_vor  # noqa: E402
from common import table  # noqa: E402

from perception.fixations.agreement import agreement  # noqa: E402
from perception.gaze3d.video_head_motion import recording_scene_flow  # noqa: E402
from perception.recordings.import_demo import detect_fixations  # noqa: E402
from perception.recordings.neon import read_cloud_timeseries  # noqa: E402

REAL = ROOT / "tests" / "data" / "recordings" / "neon-cloud-video"

DETECTORS = ("vendor-like-flow", "vendor-like, IMU", "vendor-like, no IMU")


def import_cpu_s(cmd: list[str]) -> float:
    """Run one import; its CPU time (user + system of the child), seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"import failed: {proc.stderr.strip()}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def read_events(demo: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(t_start, t_end)`` of a demo folder's ``fixations_camera.csv``, seconds."""
    with (demo / "fixations_camera.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    return (
        np.array([float(r["t_start"]) for r in rows]),
        np.array([float(r["t_end"]) for r in rows]),
    )


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.asarray(np.degrees(np.arctan2(cross, np.sum(a * b, axis=1))))


def flow_errors(
    export: render_neon.RenderedExport, vor: render_vor.VorScenario
) -> tuple[float, float, float, float, float, float]:
    """How well the flow predicts the gazed point's image motion, per frame pair.

    For each pair of frames inside a true fixation, the gazed table point's true ray in
    the later frame against the earlier ray turned by the flow's rotation (and, for
    comparison, by the true head rotation, what an ideal gyroscope gives: the rest is
    the parallax of the head's translation), over the frames' time step.

    Returns:
        ``(share of pairs measured, flow median, flow p95, ideal-gyro median, ideal-gyro
        p95, p95 head speed)``, deg/s.
    """
    rec = read_cloud_timeseries(export.folder)
    flow = recording_scene_flow(rec, export.folder)
    poses = export.frame_table_from_camera
    ft = export.frame_t_s
    dt = np.diff(ft)
    rel = np.einsum("kji,kjl->kil", poses[:-1, :3, :3], poses[1:, :3, :3])
    speed = np.degrees(Rotation.from_matrix(rel).as_rotvec()) / dt[:, None]
    sc = vor.scenario
    j = np.clip(np.searchsorted(sc.gaze_t_s, ft[:-1]), 0, sc.gaze_t_s.shape[0] - 1)
    target = sc.gaze_xyz_m[j]
    inside = np.zeros(ft.shape[0] - 1, dtype=bool)
    for a, b in zip(vor.fixation_start_s, vor.fixation_end_s, strict=True):
        inside |= (ft[:-1] >= a) & (ft[1:] <= b)

    def ray(pose: np.ndarray, p: np.ndarray) -> np.ndarray:
        inv = np.linalg.inv(pose)
        r = np.einsum("nij,nj->ni", inv[:, :3, :3], p) + inv[:, :3, 3]
        return np.asarray(r / np.linalg.norm(r, axis=1, keepdims=True))

    r0, r1 = ray(poses[:-1], target), ray(poses[1:], target)
    ok = flow.measured & inside
    rot_flow = Rotation.from_rotvec(np.radians(np.nan_to_num(flow.rate_deg_s)) * dt[:, None])
    by_flow = np.einsum("kji,kj->ki", rot_flow.as_matrix(), r0)  # R.T @ r0
    by_gyro = np.einsum("kji,kj->ki", rel, r0)
    e_flow = _angle_deg(by_flow, r1)[ok] / dt[ok]
    e_gyro = _angle_deg(by_gyro, r1)[inside] / dt[inside]
    return (
        float(flow.measured.mean()),
        float(np.median(e_flow)),
        float(np.percentile(e_flow, 95)),
        float(np.median(e_gyro)),
        float(np.percentile(e_gyro, 95)),
        float(np.percentile(np.linalg.norm(speed[inside], axis=1), 95)),
    )


def real_recording() -> None:
    """The real Neon recording with its scene video: flow against its own gyroscope."""
    rec = read_cloud_timeseries(REAL)
    assert rec.imu is not None
    flow = recording_scene_flow(rec, REAL)
    ok = flow.measured & rec.imu.covered(flow.t_s)
    gyro = np.degrees(rec.imu.camera_rate_rad_s(flow.t_s))
    err = np.linalg.norm(flow.rate_deg_s[ok] - gyro[ok], axis=1)
    speed = np.linalg.norm(gyro[ok], axis=1)
    print(f"{REAL.name} (a real Neon recording, 400x300 re-encoded scene video, "
          f"{flow.t_s.shape[0] + 1} frames, {len(rec)} gaze samples): rotation in "
          f"{flow.measured.mean():.1%} of the frame pairs; against the recording's gyroscope "
          f"(head speed median {np.median(speed):.1f}, p95 {np.percentile(speed, 95):.1f} "
          f"deg/s) the flow's rate is off by a median {np.median(err):.2f} deg/s, p95 "
          f"{np.percentile(err, 95):.2f} deg/s")  # fmt: skip
    from dataclasses import replace

    found = {
        "vendor-like-flow": detect_fixations(replace(rec, imu=flow.head_rotation()),
                                             "vendor-like-flow")[0],
        "vendor-like, IMU": detect_fixations(rec, "vendor-like")[0],
        "vendor-like, no IMU": detect_fixations(replace(rec, imu=None), "vendor-like")[0],
    }  # fmt: skip
    ref = found["vendor-like, IMU"]
    assert ref is not None
    rows = []
    for det in ("vendor-like-flow", "vendor-like, no IMU"):
        ev = found[det]
        assert ev is not None
        a = agreement(rec.t_s, ev.start_t_s, ev.end_t_s, ref.start_t_s, ref.end_t_s)
        rows.append([det, f"{a.n_detected}", f"{a.n_reference}", f"{a.n_matched}",
                     f"{a.f1:.3f}", f"{a.kappa:.3f}"])  # fmt: skip
    print("Its fixations against vendor-like with its gyroscope (it has no vendor fixations):")
    print(table(rows, ["detector", "detected", "vendor-like, IMU", "matched", "F1@0.5",
                       "kappa"]))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--noise", type=float, nargs="*", default=[0.1, 0.3])
    parser.add_argument("--peak", type=float, nargs=2, default=[20.0, 100.0])
    parser.add_argument("--size", default="1600x1200", help="video WxH (Neon's is 1600x1200)")
    parser.add_argument("--keep", type=Path, default=None, help="keep exports and demos here")
    parser.add_argument(
        "--real-only", action="store_true", help="only the real recording with a scene video"
    )
    args = parser.parse_args()
    real_recording()
    print()
    if args.real_only:
        return
    w, h = (int(v) for v in args.size.split("x"))
    rows: list[list[str]] = []
    flow_rows: list[list[str]] = []
    scores: dict[str, list[tuple[float, float, float]]] = {d: [] for d in DETECTORS}
    versus: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        for seed in args.seeds:
            vor = render_vor.vor_scenario(
                args.seconds, np.random.default_rng([seed, 1]), head_peak_deg_s=tuple(args.peak)
            )
            folders = [root / f"export_seed{seed}_noise_{n:g}deg" for n in args.noise]
            start = time.perf_counter()
            exports = render_neon.render_exports(
                folders, args.noise, args.seconds, (w, h), seed, away_at_s=(),
                scenario=vor.scenario, supersample=1,
            )  # fmt: skip
            print(
                f"seed {seed}: rendered {exports[0].frame_t_s.shape[0]} frames of {w}x{h} "
                f"in {time.perf_counter() - start:.0f} s; {len(vor.fixation_start_s)} true "
                f"fixations, head peak speeds {vor.head_peak_deg_s.min():.0f}-"
                f"{vor.head_peak_deg_s.max():.0f} deg/s",
                flush=True,
            )
            share, med, p95, g_med, g_p95, speed95 = flow_errors(exports[0], vor)
            flow_rows.append([f"{seed}", f"{share:.1%}", f"{med:.2f}", f"{p95:.2f}",
                              f"{g_med:.2f}", f"{g_p95:.2f}", f"{speed95:.0f}"])  # fmt: skip
            for noise, export in zip(args.noise, exports, strict=True):
                with_imu = export.folder.with_name(export.folder.name + "_imu")
                shutil.copytree(export.folder, with_imu, copy_function=shutil.copy)
                render_vor.write_cloud_imu(
                    with_imu, vor.scenario, export.start_ns, args.seconds,
                    np.random.default_rng([seed, 2]),
                )  # fmt: skip
                written = np.all(np.isfinite(export.gaze_px), axis=1)
                t_s = export.gaze_t_s[written]
                found: dict[str, tuple[np.ndarray, np.ndarray]] = {}
                for det, folder, method in (
                    ("vendor-like-flow", export.folder, "vendor-like-flow"),
                    ("vendor-like, IMU", with_imu, "vendor-like"),
                    ("vendor-like, no IMU", export.folder, "vendor-like"),
                ):
                    demo = root / f"demo_seed{seed}_noise_{noise:g}_{det.replace(' ', '')}"
                    cmd = [sys.executable, "-m", "glide_plan", "import", "neon", str(folder)]
                    cmd += ["--out", str(demo), "--fixations", method]
                    cpu_s = import_cpu_s(cmd)
                    found[det] = read_events(demo)
                    a = agreement(t_s, *found[det], vor.fixation_start_s, vor.fixation_end_s)
                    scores[det].append((a.f1, a.kappa, cpu_s / args.seconds))
                    rows.append([f"{seed}", f"{noise:g}", det, f"{a.n_detected}",
                                 f"{a.n_reference}", f"{a.n_matched}", f"{a.f1:.3f}",
                                 f"{a.kappa:.3f}", f"{cpu_s:.1f}",
                                 f"{cpu_s / args.seconds:.2f}"])  # fmt: skip
                v = agreement(t_s, *found["vendor-like-flow"], *found["vendor-like, IMU"])
                versus.append((v.f1, v.kappa))
                rows.append([f"{seed}", f"{noise:g}", "flow vs IMU", f"{v.n_detected}",
                             f"{v.n_reference}", f"{v.n_matched}", f"{v.f1:.3f}",
                             f"{v.kappa:.3f}", "-", "-"])  # fmt: skip
    print()
    print("Against the true fixations (flow vs IMU: vendor-like-flow against vendor-like, IMU):")
    print(table(rows, ["seed", "noise deg", "detector", "detected", "reference", "matched",
                       "F1@0.5", "kappa", "import cpu s", "cpu / duration"]))  # fmt: skip
    print()
    print("Image motion of the gazed point predicted by the flow's rotation, and by the "
          "true head rotation (an ideal gyroscope), against its true motion, per frame pair "
          "inside a fixation:")  # fmt: skip
    print(table(flow_rows, ["seed", "pairs measured", "flow median deg/s", "flow p95 deg/s",
                            "ideal gyro median deg/s", "ideal gyro p95 deg/s",
                            "p95 head speed deg/s"]))  # fmt: skip
    print()
    base = np.median(np.array(scores["vendor-like, no IMU"]), axis=0)
    summary = []
    for det in DETECTORS:
        m = np.median(np.array(scores[det]), axis=0)
        summary.append([det, f"{m[0]:.3f}", f"{m[1]:.3f}", f"{m[0] / base[0]:.2f}",
                        f"{m[1] / base[1]:.2f}", f"{m[2]:.2f}", f"{m[2] / base[2]:.2f}",
                        "yes" if m[0] >= 0.9 and m[1] >= 0.8 else "NO"])  # fmt: skip
    vs = np.median(np.array(versus), axis=0)
    print(f"Medians over {len(scores[DETECTORS[0]])} imports each; ratios to the baseline "
          "(vendor-like, no IMU) measured in the same run:")  # fmt: skip
    print(table(summary, ["detector", "F1", "kappa", "F1 / base", "kappa / base",
                          "cpu / duration", "cpu / base", "F1 >= 0.9, kappa >= 0.8"]))  # fmt: skip
    print(f"vendor-like-flow against vendor-like, IMU: median F1 {vs[0]:.3f}, kappa {vs[1]:.3f}")


if __name__ == "__main__":
    main()
