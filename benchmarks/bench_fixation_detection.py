"""Fixation detection benchmark: the detectors against the vendors' own fixations.

Run: ``python benchmarks/bench_fixation_detection.py [--repeat 5]``; ``--sweep`` prints
only the parameter sensitivity of ``vendor-like`` on the two Neon Companion fixtures.

Every fixture in ``tests/data/recordings`` is printed with the vendor file that holds its
reference fixations ("none exported" for the Tobii Glasses fixtures). For each one that
ships the tracker software's fixations (Pupil Player's, Pupil Cloud's, the Neon
Companion's, and Tobii Pro Lab's I-VT classification of every sample in a real Pro Lab
data export), the recording is read with its reader and its fixations detected with
``perception.fixations.detection`` (I-DT with Pupil Player's defaults, I-VT with Tobii's
I-VT filter defaults) and, on Neon / Invisible scene-camera gaze, with
``perception.fixations.head_motion`` (``vendor-like``: Pupil Labs' velocity threshold
with their published parameters, head rotation from the recording's IMU gyroscope;
nothing is fitted to a fixture). Two controls of the compensation on the same
recordings: ``vendor-like, no IMU`` (the gyroscope ignored) and ``vendor-like, IMU
reversed`` (the head's rotation applied with the wrong sign). Each is compared with
the vendor's fixations on the kept samples: event F1 (one-to-one matches at interval
IoU >= 0.5) and sample-level Cohen's kappa (in a fixation or not). Baseline, measured
in the same run: a bare per-sample velocity threshold (30 deg/s between consecutive
samples, no window, gap fill, merging or minimum duration). Target: F1 >= 0.9 and
kappa >= 0.8 per fixture. Times are medians of ``--repeat`` runs of the detector
alone. The two surface fixtures are derived (see ``tests/data/recordings/README.md``):
a 500 px square of the scene image mapped to a 0.3 m square, angles from the 0.6 m
viewing distance.

The first table says what limits any agreement: the share of the vendor's fixations
wider than I-DT's 1.5 deg, slower than I-VT's 30 deg/s (median over the fixation), and
lying mostly (more than half their span) in samples the importer dropped (blinks, not
worn): the vendor's detector ran on those samples, ours never sees them. The last table
runs ``vendor-like`` on every sample the tracker wrote, as Pupil Labs' detector does,
and measures agreement over all of them.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import table, timed

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from perception.fixations.agreement import agreement  # noqa: E402
from perception.fixations.detection import (  # noqa: E402
    FixationEvents,
    _dispersion_deg,
    _events,
    angle_deg,
    angular_velocity_deg_s,
    detect_idt,
    detect_ivt,
    events_from_intervals,
)
from perception.fixations.head_motion import (  # noqa: E402
    NEON_COMPANION_IVAT,
    detect_ivat,
    parameters_for,
)
from perception.fixations.imu import ImuSamples  # noqa: E402
from perception.recordings.import_demo import IDT_PARAMETERS, IVT_PARAMETERS  # noqa: E402
from perception.recordings.neon import (  # noqa: E402
    FIXATION_EVENT_DTYPE,
    _parts,
    _records,
    _time_file,
    read_cloud_timeseries,
    read_marker_mapper,
    read_neon_native,
)
from perception.recordings.pupil_core import read_player_export, read_surface_export  # noqa: E402
from perception.recordings.recording import Recording, SurfacePlacement  # noqa: E402
from perception.recordings.tobii import read_tobii  # noqa: E402
from perception.recordings.tobii_pro_lab import read_pro_lab_tsv  # noqa: E402
from perception.recordings.vendor_files import float_column, int_column, read_csv_table  # noqa: E402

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


def _vendor_like(imu: str) -> Callable[[Recording, np.ndarray], FixationEvents | None]:
    """Pupil Labs' detector on a recording: with its IMU, without, or with it reversed."""

    def run(r: Recording, rays: np.ndarray) -> FixationEvents | None:
        if r.gaze_px is None or r.camera is None or r.device not in ("Neon", "Pupil Invisible"):
            return None
        gyro = r.imu
        if imu == "none":
            gyro = None
        elif imu == "reversed":
            if gyro is None:
                return None
            gyro = ImuSamples(gyro.t_s, -gyro.gyro_deg_s, gyro.camera_from_imu, gyro.source)
        return detect_ivat(
            r.t_s, r.gaze_px, r.camera, gyro, parameters_for(r.device, r.source_format)
        )

    return run


def _every_sample(folder: Path, rec: Recording) -> Recording:
    """The recording with every gaze sample the tracker wrote (blinks, not worn included).

    Pupil Labs' detector runs on all of them; the importers drop blinks and not-worn
    samples. Only for this benchmark's last table.
    """
    if rec.source_format == "neon-native":
        hz200 = (folder / "gaze_200hz.raw").is_file()
        raws = [folder / "gaze_200hz.raw"] if hz200 else _parts(folder, "gaze", ".raw")
        times = [_time_file(p.with_suffix(".time")) for p in raws]
        xy = np.dtype([("x", "<f4"), ("y", "<f4")])
        gaze = np.concatenate([_records(p, xy, len(t)) for p, t in zip(raws, times, strict=True)])
        t_ns = np.concatenate(times)
        px = np.column_stack([gaze["x"], gaze["y"]]).astype(np.float64)
    else:
        path = folder / "gaze.csv"
        cols = read_csv_table(path, ["timestamp [ns]", "gaze x [px]", "gaze y [px]"], "Pupil Cloud")
        t_ns = int_column(cols["timestamp [ns]"], "timestamp [ns]", path)
        px = np.column_stack(
            [float_column(cols[c], c, path) for c in ("gaze x [px]", "gaze y [px]")]
        )
    assert rec.start_unix_ns is not None
    ok = np.isfinite(px).all(axis=1)
    t_s = (t_ns[ok] - rec.start_unix_ns) / 1e9
    return replace(rec, t_s=t_s, gaze_px=px[ok], confidence=np.ones(len(t_s)), dropped={})


def _in_dropped(rec: Recording, start_s: np.ndarray, end_s: np.ndarray) -> int:
    """Vendor fixations more than half of whose expected samples the importer dropped."""
    rate = rec.measured_rate_hz
    n = 0
    for a, b in zip(start_s.tolist(), end_s.tolist(), strict=True):
        kept = int(np.searchsorted(rec.t_s, b, "right") - np.searchsorted(rec.t_s, a, "left"))
        n += kept < 0.5 * (b - a) * rate
    return n


def _companion_spans(folder: Path, rec: Recording) -> list[tuple[float, float]]:
    """Per recording part, the span the Neon Companion classified: its first to last event.

    The Companion's event files list fixations and the saccades between them without gaps,
    so their span is where its real-time detector gave a label; before it (the first 25
    grid samples of each part, 125 ms) and after it (an event still open when the
    recording stopped) the app says nothing.
    """
    assert rec.start_unix_ns is not None
    spans = []
    for part in _parts(folder, "fixations", ".raw"):
        ev = _records(part, FIXATION_EVENT_DTYPE)
        if len(ev):
            first, last = int(ev["start_timestamp_ns"][0]), int(ev["end_timestamp_ns"][-1])
            spans.append(((first - rec.start_unix_ns) / 1e9, (last - rec.start_unix_ns) / 1e9))
    return spans


def _within(
    t_s: np.ndarray, start_s: np.ndarray, end_s: np.ndarray, spans: list[tuple[float, float]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples inside the spans, and the events clipped to them."""
    inside = np.zeros(t_s.shape, dtype=bool)
    starts, ends = [], []
    for lo, hi in spans:
        inside |= (t_s >= lo) & (t_s <= hi)
        for a, b in zip(start_s.tolist(), end_s.tolist(), strict=True):
            if min(b, hi) > max(a, lo):
                starts.append(max(a, lo))
                ends.append(min(b, hi))
    return t_s[inside], np.array(starts), np.array(ends)


def _sweep() -> None:
    """Sensitivity of vendor-like on the two Neon Companion fixtures (``--sweep``).

    96 parameter sets: base threshold, microsaccade bridging, adaptive gain, IMU on/off.
    Printed: the best set for each fixture (the smaller of F1 / 0.9 and kappa / 0.8) and
    what the same set gives on the other one (fit on one, report on the other).
    """
    recs = {f: read_neon_native(REC / f) for f in ("neon-native", "neon-native-multipart")}
    rows: list[tuple[tuple[float, float, float, bool], dict[str, tuple[float, float]]]] = []
    for thr, micro, gain, use_imu in itertools.product(
        (800.0, 900.0, 1000.0, 1100.0, 1200.0, 1500.0), (0.0, 0.01, 0.02, 0.03), (0.0, 0.8),
        (True, False),
    ):  # fmt: skip
        params = replace(
            NEON_COMPANION_IVAT,
            velocity_threshold_px_s=thr,
            microsaccade_max_duration_s=micro,
            adaptive_gain=gain,
        )
        scores: dict[str, tuple[float, float]] = {}
        for name, r in recs.items():
            assert r.gaze_px is not None and r.camera is not None and r.vendor_fixations
            found = detect_ivat(r.t_s, r.gaze_px, r.camera, r.imu if use_imu else None, params)
            v = r.vendor_fixations
            a = agreement(r.t_s, found.start_t_s, found.end_t_s, v.start_t_s, v.end_t_s)
            scores[name] = (a.f1, a.kappa)
        rows.append(((thr, micro, gain, use_imu), scores))
    out = []
    for fit in recs:
        key, scores = max(rows, key=lambda r: min(r[1][fit][0] / 0.9, r[1][fit][1] / 0.8))
        thr, micro, gain, use_imu = key
        out.append([fit, f"{thr:.0f}", f"{1e3 * micro:.0f}", f"{gain:.1f}", "yes" if use_imu else "no"]
                   + [f"{scores[n][0]:.3f} / {scores[n][1]:.3f}" for n in recs])  # fmt: skip
    met = sum(all(s[0] >= 0.9 and s[1] >= 0.8 for s in sc.values()) for _, sc in rows)
    print(f"vendor-like, {len(rows)} parameter sets on the Neon Companion fixtures; the best "
          f"for each, and the same set on the other (sets meeting the target on both: {met}):")  # fmt: skip
    print(table(out, ["fitted on", "px/s", "bridge ms", "gain", "IMU",
                      *(f"{n} F1 / kappa" for n in recs)]))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--sweep",
        action="store_true",
        help="only the parameter sweep on the Neon Companion fixtures",
    )
    args = parser.parse_args()
    if args.sweep:
        _sweep()
        return
    # (fixture, the vendor file holding the reference fixations, reader)
    fixtures: list[tuple[str, str, Callable[[], Recording]]] = [
        (
            "pupil-player",
            "fixations.csv (Pupil Player I-DT)",
            lambda: read_player_export(REC / "pupil-player"),
        ),
        (
            "invisible-cloud",
            "fixations.csv (Pupil Cloud)",
            lambda: read_cloud_timeseries(REC / "invisible-cloud"),
        ),
        (
            "neon-native",
            "fixations ps1.raw (Neon Companion)",
            lambda: read_neon_native(REC / "neon-native"),
        ),
        (
            "neon-native-multipart",
            "fixations ps1-3.raw (Neon Companion)",
            lambda: read_neon_native(REC / "neon-native-multipart"),
        ),
        (
            "neon-surface (derived)",
            "fixations.csv (Pupil Cloud, written)",
            lambda: read_marker_mapper(REC / "neon-surface", SurfacePlacement(0.3, 0.3)),
        ),
        (
            "pupil-surface (derived)",
            "fixations_on_surface_Table.csv (Pupil Player I-DT)",
            lambda: read_surface_export(REC / "pupil-surface", SurfacePlacement(0.3, 0.3)),
        ),
        (
            "tobii-pro-lab",
            "Data Export.tsv 'Eye movement type' (Tobii I-VT (Fixation))",
            lambda: read_pro_lab_tsv(REC / "tobii-pro-lab"),
        ),
        ("tobii-glasses2", "none exported", lambda: read_tobii(REC / "tobii-glasses2")),
        ("tobii-glasses3 (derived)", "none exported", lambda: read_tobii(REC / "tobii-glasses3")),
    ]
    detectors: list[tuple[str, Callable[[Recording, np.ndarray], FixationEvents | None]]] = [
        ("I-DT", lambda r, rays: detect_idt(r.t_s, rays, r.confidence, **IDT_PARAMETERS)),
        ("I-VT", lambda r, rays: detect_ivt(r.t_s, rays, **IVT_PARAMETERS)),
        ("vendor-like", _vendor_like("imu")),
        ("vendor-like, no IMU", _vendor_like("none")),
        ("vendor-like, IMU reversed", _vendor_like("reversed")),
        ("baseline", lambda r, rays: _bare_velocity(r.t_s, rays)),
    ]
    rows: list[list[str]] = []
    rows_why: list[list[str]] = []
    met: list[str] = []
    best: dict[str, tuple[float, float, str]] = {}
    for name, reference, read in fixtures:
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
            n_vendor = len(vendor.start_t_s)
            lost = _in_dropped(rec, vendor.start_t_s, vendor.end_t_s)
            rows_why.append([name, reference, f"{n_vendor}", f"{wide / k:.0%}", f"{slow / k:.0%}",
                             f"{lost} ({lost / max(n_vendor, 1):.0%})",
                             "-" if rec.imu is None else f"{rec.imu.rate_hz:.0f} Hz"])  # fmt: skip
        for det_name, detect in detectors:
            if detect(rec, rays) is None:  # a detector for another kind of recording
                continue
            found, secs = timed(functools.partial(detect, rec, rays), args.repeat)
            assert found is not None
            events = found
            if vendor is None:
                rows.append([name, reference, det_name, f"{len(rec)}", f"{len(events)}", "-", "-",
                             "-", "-", f"{secs * 1e3:.1f}"])  # fmt: skip
                continue
            a = agreement(
                rec.t_s, events.start_t_s, events.end_t_s, vendor.start_t_s, vendor.end_t_s
            )
            ok = a.f1 >= 0.9 and a.kappa >= 0.8
            if det_name in ("I-DT", "I-VT", "vendor-like") and ok:  # not the controls
                met.append(f"{name}: {det_name}")
            if det_name in ("I-DT", "I-VT", "vendor-like"):
                best[name] = max(best.get(name, (0.0, 0.0, "")), (a.f1, a.kappa, det_name))
            rows.append([name, reference, det_name, f"{len(rec)}", f"{a.n_detected}",
                         f"{a.n_reference}",
                         f"{a.n_matched}", f"{a.f1:.3f}", f"{a.kappa:.3f}", f"{secs * 1e3:.1f}"])  # fmt: skip
    print(table(rows_why, ["fixture", "reference (vendor file)", "vendor fixations", "dispersion > 1.5 deg",
                           "median velocity (20 ms) > 30 deg/s", "mostly in dropped samples",
                           "IMU"]))  # fmt: skip
    print("(share of the vendor's fixations that I-DT, resp. I-VT, cannot return as one "
          "fixation with the vendors' parameters, and that lie in samples no detector here "
          "sees: the limits of any agreement)")  # fmt: skip
    print()
    header = ["fixture", "reference (vendor file)", "detector", "samples", "detected", "vendor", "matched",
              "F1@0.5", "kappa", "ms (median)"]  # fmt: skip
    print(table(rows, header))
    print()
    print("target F1 >= 0.9 and kappa >= 0.8 met by: " + ("; ".join(met) if met else "none"))
    print()
    summary = [[name, det, f"{f1:.3f}", f"{kappa:.3f}", "yes" if f1 >= 0.9 and kappa >= 0.8 else "NO"]
               for name, (f1, kappa, det) in best.items()]  # fmt: skip
    print("Per fixture with a reference, its best detector (I-DT, I-VT or vendor-like):")
    print(table(summary, ["fixture", "detector", "F1@0.5", "kappa", "target met"]))
    print("(derived: surface files written here from a scene-camera recording; their reference "
          "is that recording's vendor fixations, detected on the scene-camera gaze)")  # fmt: skip
    print()
    every: list[list[str]] = []
    for folder, reference, read_rec in (
        (REC / "neon-native", "fixations ps1.raw (Neon Companion)", read_neon_native),
        (REC / "neon-native-multipart", "fixations ps1-3.raw (Neon Companion)", read_neon_native),
        (REC / "invisible-cloud", "fixations.csv (Pupil Cloud)", read_cloud_timeseries),
    ):
        rec = _every_sample(folder, read_rec(folder))
        vendor = rec.vendor_fixations
        assert vendor is not None
        for det_name in ("vendor-like", "vendor-like, no IMU"):
            found = _vendor_like("imu" if det_name == "vendor-like" else "none")(rec, np.zeros(0))
            if found is None or (det_name == "vendor-like" and rec.imu is None):
                continue
            a = agreement(rec.t_s, found.start_t_s, found.end_t_s, vendor.start_t_s, vendor.end_t_s)
            every.append([folder.name, reference, det_name, f"{len(rec)}", f"{a.n_detected}",
                          f"{a.n_reference}", f"{a.n_matched}", f"{a.f1:.3f}",
                          f"{a.kappa:.3f}"])  # fmt: skip
    print("On every sample the tracker wrote (blinks and not-worn samples included, as "
          "Pupil Labs' detector runs; the importers drop them), agreement over those samples:")  # fmt: skip
    print(table(every, header[:-1]))
    print()
    spans_rows: list[list[str]] = []
    for folder in (REC / "neon-native", REC / "neon-native-multipart"):
        rec = read_neon_native(folder)
        vendor = rec.vendor_fixations
        assert vendor is not None
        spans = _companion_spans(folder, rec)
        assert rec.start_unix_ns is not None
        part_starts = [(_time_file(g.with_suffix(".time"))[0] - rec.start_unix_ns) / 1e9
                       for g in _parts(folder, "gaze", ".raw")]  # fmt: skip
        lead = [lo - p0 for (lo, _), p0 in zip(spans, part_starts, strict=True)]
        for det_name in ("vendor-like", "vendor-like, no IMU"):
            found = _vendor_like("imu" if det_name == "vendor-like" else "none")(rec, np.zeros(0))
            assert found is not None
            t_in, s_in, e_in = _within(rec.t_s, found.start_t_s, found.end_t_s, spans)
            a = agreement(t_in, s_in, e_in, vendor.start_t_s, vendor.end_t_s)
            spans_rows.append([folder.name, det_name, f"{len(t_in)} of {len(rec)}",
                               " ".join(f"{1e3 * x:.0f}" for x in lead), f"{a.n_detected}",
                               f"{a.n_reference}", f"{a.n_matched}", f"{a.f1:.3f}",
                               f"{a.kappa:.3f}"])  # fmt: skip
    print("Neon Companion fixtures on the span the app classified (its event files list "
          "fixations and saccades without gaps; it labels nothing before its first event, "
          "125 ms into each part, nor after its last), our events clipped to it:")  # fmt: skip
    print(table(spans_rows, ["fixture", "detector", "samples in span",
                             "first label after part start (ms)", "detected", "vendor",
                             "matched", "F1@0.5", "kappa"]))  # fmt: skip


if __name__ == "__main__":
    main()
