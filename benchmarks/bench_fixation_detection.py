"""Fixation detection benchmark: I-DT and I-VT against the vendors' own fixations.

Run: ``python benchmarks/bench_fixation_detection.py [--repeat 5]``

For each real fixture in ``tests/data/recordings`` that ships the tracker software's
fixations, the recording is read with its importer and its fixations detected with
``perception.fixation_detection`` (I-DT with Pupil Player's defaults, I-VT with Tobii's
I-VT filter defaults). Each is compared with the vendor's fixations on the kept
samples: event F1 (one-to-one matches at interval IoU >= 0.5) and sample-level
Cohen's kappa (in a fixation or not). Baseline, measured in the same run: a bare
per-sample velocity threshold (30 deg/s between consecutive samples, no window, gap
fill, merging or minimum duration). Target: F1 >= 0.9 and kappa >= 0.8 per fixture.
Times are medians of ``--repeat`` runs of the detector alone. The two surface
fixtures are derived (see ``tests/data/recordings/README.md``): a 500 px square of the
scene image mapped to a 0.3 m square, angles from the 0.6 m viewing distance.
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from common import table, timed

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from perception.demo_import import IDT_PARAMETERS, IVT_PARAMETERS  # noqa: E402
from perception.fixation_agreement import agreement  # noqa: E402
from perception.fixation_detection import (  # noqa: E402
    FixationEvents,
    _dispersion_deg,
    _events,
    angle_deg,
    angular_velocity_deg_s,
    detect_idt,
    detect_ivt,
    events_from_intervals,
)
from perception.neon import (  # noqa: E402
    read_cloud_timeseries,
    read_marker_mapper,
    read_neon_native,
)
from perception.pupil_core import read_player_export, read_surface_export  # noqa: E402
from perception.recording import Recording, SurfacePlacement  # noqa: E402
from perception.tobii import read_tobii  # noqa: E402

REC = ROOT / "tests" / "data" / "recordings"


def _bare_velocity(t_s: np.ndarray, rays: np.ndarray) -> FixationEvents:
    """Baseline: consecutive samples slower than 30 deg/s form fixations, nothing else."""
    v = angle_deg(rays[:-1], rays[1:]) / np.diff(t_s)
    slow = np.concatenate([v < 30.0, [False]])
    spans, i = [], 0
    while i < len(slow):
        if slow[i]:
            j = i
            while j + 1 < len(slow) and slow[j + 1]:
                j += 1
            spans.append((i, j + 1))
            i = j + 1
        else:
            i += 1
    return _events(t_s, rays, spans)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    fixtures: list[tuple[str, Callable[[], Recording]]] = [
        ("pupil-player (Pupil Player I-DT)", lambda: read_player_export(REC / "pupil-player")),
        ("invisible-cloud (Pupil Cloud)", lambda: read_cloud_timeseries(REC / "invisible-cloud")),
        ("neon-native (Neon Companion)", lambda: read_neon_native(REC / "neon-native")),
        (
            "neon-native-multipart (Neon Companion)",
            lambda: read_neon_native(REC / "neon-native-multipart"),
        ),
        (
            "neon-surface (Pupil Cloud, derived)",
            lambda: read_marker_mapper(REC / "neon-surface", SurfacePlacement(0.3, 0.3)),
        ),
        (
            "pupil-surface (Pupil Player I-DT, derived)",
            lambda: read_surface_export(REC / "pupil-surface", SurfacePlacement(0.3, 0.3)),
        ),
        ("tobii-glasses2 (none exported)", lambda: read_tobii(REC / "tobii-glasses2")),
    ]
    detectors: list[tuple[str, Callable[[Recording, np.ndarray], FixationEvents]]] = [
        ("I-DT", lambda r, rays: detect_idt(r.t_s, rays, r.confidence, **IDT_PARAMETERS)),
        ("I-VT", lambda r, rays: detect_ivt(r.t_s, rays, **IVT_PARAMETERS)),
        ("baseline", lambda r, rays: _bare_velocity(r.t_s, rays)),
    ]
    rows: list[list[str]] = []
    rows_why: list[list[str]] = []
    met: list[str] = []
    for name, read in fixtures:
        rec = read()
        rays = rec.gaze_rays()
        vendor = rec.vendor_fixations
        if vendor is not None:
            ev = events_from_intervals(rec.t_s, rays, vendor.start_t_s, vendor.end_t_s)
            wide = slow = 0
            vel = angular_velocity_deg_s(rec.t_s, rays, IVT_PARAMETERS["window_s"])
            for i, j in zip(ev.start_index.tolist(), ev.end_index.tolist(), strict=True):
                wide += _dispersion_deg(rays[i : j + 1]) > 1.5
                slow += float(np.median(vel[i : j + 1])) > 30.0
            k = max(len(ev), 1)
            rows_why.append([name, f"{len(ev)}", f"{wide / k:.0%}", f"{slow / k:.0%}"])
        for det_name, detect in detectors:
            events, secs = timed(functools.partial(detect, rec, rays), args.repeat)
            if vendor is None:
                rows.append([name, det_name, f"{len(rec)}", f"{len(events)}", "-", "-", "-", "-",
                             f"{secs * 1e3:.1f}"])  # fmt: skip
                continue
            a = agreement(
                rec.t_s, events.start_t_s, events.end_t_s, vendor.start_t_s, vendor.end_t_s
            )
            ok = a.f1 >= 0.9 and a.kappa >= 0.8
            if det_name != "baseline" and ok:
                met.append(f"{name}: {det_name}")
            rows.append([name, det_name, f"{len(rec)}", f"{a.n_detected}", f"{a.n_reference}",
                         f"{a.n_matched}", f"{a.f1:.3f}", f"{a.kappa:.3f}", f"{secs * 1e3:.1f}"])  # fmt: skip
    print(table(rows_why, ["fixture", "vendor fixations", "dispersion > 1.5 deg",
                           "median velocity (20 ms) > 30 deg/s"]))  # fmt: skip
    print("(share of the vendor's fixations that I-DT, resp. I-VT, cannot return as one "
          "fixation with the vendors' parameters: the limit of any agreement)")  # fmt: skip
    print()
    header = ["fixture (vendor detector)", "detector", "samples", "detected", "vendor", "matched",
              "F1@0.5", "kappa", "ms (median)"]  # fmt: skip
    print(table(rows, header))
    print()
    print("target F1 >= 0.9 and kappa >= 0.8 met by: " + ("; ".join(met) if met else "none"))


if __name__ == "__main__":
    main()
