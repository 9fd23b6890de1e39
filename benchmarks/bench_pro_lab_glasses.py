"""Pro Lab Glasses exports onto the table: the same rendered recording as Neon and as Pro Lab.

A rendered recording of the table with AprilTags (``tests/perception/gaze3d/render_neon.py``:
Neon's lens, a seated person's moving head, two look-aways, 200 Hz gaze with angular
noise) is written twice: as the Pupil Cloud export it is rendered as, and as a Tobii Pro
Lab data export of a Glasses recording (``render_neon.write_pro_lab_export``: the gaze in
``Gaze point X/Y [MCS px]`` in whole pixels as Pro Lab writes them, the recording clock
in ms, the scene video and the camera model given with ``--video`` and ``--camera``).
Both are imported with the real commands, ``python -m glide_plan import neon EXPORT
--markers M`` (the baseline, measured in the same run) and ``python -m glide_plan import
tobii-pro-lab EXPORT.tsv --camera C --video V --markers M``, and scored sample by sample
over the on-table samples: coverage (share placed), median and 95th-percentile table
error (cm) against the geometric floor (the same noisy ray cast under the true head
pose), and the ratio of the Pro Lab import's figures to the Neon import's.

Run: ``python benchmarks/bench_pro_lab_glasses.py`` (``--noise 0.5 1``, ``--seconds 8``,
``--seed 0``, ``--keep DIR``).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "perception" / "gaze3d"))  # the tests' renderer

import render_neon  # noqa: E402


def score(export: render_neon.RenderedExport, demo: Path) -> dict[str, float]:
    """Coverage, median and p95 error (cm) of the placed on-table samples, and the floor's."""
    with (demo / "gaze_table_diagnostics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    on = export.on_table[written]
    placed = np.array([r["status"] == "placed" for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    truth = export.true_xy_m[written]
    err = np.linalg.norm(xy - truth, axis=1)[placed & on]
    floor = np.linalg.norm(export.floor_xy_m[written] - truth, axis=1)[placed & on]
    return {
        "coverage": float(placed[on].mean()),
        "median_cm": float(np.median(err) * 100),
        "p95_cm": float(np.percentile(err, 95) * 100),
        "floor_median_cm": float(np.nanmedian(floor) * 100),
    }


def run_import(args: list[str]) -> None:
    """One ``glide import`` in its own process; a failure ends the benchmark with its line."""
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", "import", *args, "--fixations", "none"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(done.stderr.strip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise", type=float, nargs="+", default=[0.5, 1.0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", type=Path, default=None)
    opts = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = opts.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        markers = root / "markers.toml"
        markers.write_text(render_neon.markers_toml())
        folders = [root / f"neon-{n:g}" for n in opts.noise]
        exports = render_neon.render_exports(
            folders, opts.noise, duration_s=opts.seconds, size_px=(640, 480), seed=opts.seed
        )
        print("noise  import         coverage  median cm  p95 cm  floor cm")
        for noise, export in zip(opts.noise, exports, strict=True):
            tsv, video, camera = render_neon.write_pro_lab_export(
                export, root / f"pro-lab-{noise:g}"
            )
            runs = {
                "neon": [str(export.folder)],
                "tobii-pro-lab": [str(tsv), "--camera", str(camera), "--video", str(video)],
            }
            figures = {}
            for command, args in runs.items():
                demo = root / f"demo-{command}-{noise:g}"
                run_import([command, *args, "--markers", str(markers), "--out", str(demo)])
                figures[command] = f = score(export, demo)
                print(
                    f"{noise:5.2f}  {command:13s}  {f['coverage']:8.3f}  {f['median_cm']:9.2f}  "
                    f"{f['p95_cm']:6.2f}  {f['floor_median_cm']:8.2f}"
                )
            a, b = figures["tobii-pro-lab"], figures["neon"]
            print(
                f"{noise:5.2f}  ratio pro-lab/neon: coverage {a['coverage'] / b['coverage']:.3f}, "
                f"median {a['median_cm'] / b['median_cm']:.3f}, p95 {a['p95_cm'] / b['p95_cm']:.3f}"
            )


if __name__ == "__main__":
    main()
