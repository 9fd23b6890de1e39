"""Write the Tobii Pro Lab Glasses export fixture from real gaze (run from the repository root).

No real Pro Lab data export of a Glasses recording with a permissive licence was
reachable, so ``tobii-pro-lab-glasses/Data Export.tsv`` is written in Pro Lab's
documented column layout for a Glasses project from the real Glasses 2 recording of
``tobii-glasses2/`` (``livedata.json.gz``): one ``Eye Tracker`` row per gaze sample
from the scene video's first frame on (``gp`` times the 1920x1080 scene video for
``Gaze point X/Y [MCS px]``, ``gp3`` for ``Gaze point 3D X/Y/Z [HUCS mm]``, per-eye
``gd``, ``pc`` and ``pd``, and a sample's status for ``Validity left/right``), and one
``Gyroscope`` or ``Accelerometer`` row per IMU sample, on Pro Lab's recording clock
(milliseconds from the scene video's start). The timing, noise, blinks and invalid
samples are the real recording's; no fixation filter was run, so its columns are absent.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

ROOT = Path("tests/data/recordings")
SOURCE = ROOT / "tobii-glasses2" / "segments" / "1" / "livedata.json.gz"
OUT = ROOT / "tobii-pro-lab-glasses" / "Data Export.tsv"

EYE = [
    *(f"Gaze direction {e} {c} [HUCS norm]" for e in ("left", "right") for c in "XYZ"),
    *(f"Pupil position {e} {c} [HUCS mm]" for e in ("left", "right") for c in "XYZ"),
    "Pupil diameter left [mm]",
    "Pupil diameter right [mm]",
]
COLUMNS = [
    "Recording timestamp [ms]",
    "Sensor",
    "Recording name",
    "Recording media name",
    "Recording media width [px]",
    "Recording media height [px]",
    "Event",
    "Gaze point X [MCS px]",
    "Gaze point Y [MCS px]",
    "Gaze point 3D X [HUCS mm]",
    "Gaze point 3D Y [HUCS mm]",
    "Gaze point 3D Z [HUCS mm]",
    *EYE,
    "Validity left",
    "Validity right",
    *(f"Gyro {c} [°/s]" for c in "XYZ"),
    *(f"Accelerometer {c} [m/s²]" for c in "XYZ"),
]


def _num(v: float, digits: int) -> str:
    return f"{v:.{digits}f}"


def main() -> None:
    with gzip.open(SOURCE, "rt", encoding="utf-8") as handle:
        lines = [json.loads(line) for line in handle if line.strip()]
    start_us = min(o["ts"] for o in lines if o.get("vts") == 0 and o.get("s", 0) == 0)
    samples: dict[int, dict[str, Any]] = {}
    imu: list[tuple[int, str, list[float]]] = []
    for o in lines:
        if "gidx" in o:
            rec = samples.setdefault(o["gidx"], {"ts": o["ts"]})
            eye = o.get("eye")
            for key in ("pc", "pd", "gd", "gp", "gp3"):
                if key in o:
                    name = f"{key}_{eye}" if eye else key
                    rec[name] = o[key] if o.get("s", 1) == 0 else None
        elif "gy" in o or "ac" in o:
            kind = "Gyroscope" if "gy" in o else "Accelerometer"
            imu.append((o["ts"], kind, o.get("gy") or o["ac"]))
    rows: list[tuple[int, int, list[str]]] = []
    base = {
        "Recording name": "Recording020",
        "Recording media name": "Recording020.mp4",
        "Recording media width [px]": "1920",
        "Recording media height [px]": "1080",
    }
    event = {"Recording timestamp [ms]": "0", "Event": "RecordingStart", **base}
    rows.append((start_us, 0, [event.get(c, "") for c in COLUMNS]))
    for gidx in sorted(samples):
        rec = samples[gidx]
        if rec["ts"] < start_us:
            continue
        cells = {**base, "Sensor": "Eye Tracker"}
        if rec.get("gp") is not None and rec.get("gp3") is not None:
            cells["Gaze point X [MCS px]"] = _num(rec["gp"][0] * 1920, 0)
            cells["Gaze point Y [MCS px]"] = _num(rec["gp"][1] * 1080, 0)
            for c, v in zip("XYZ", rec["gp3"], strict=True):
                cells[f"Gaze point 3D {c} [HUCS mm]"] = _num(v, 2)
        for eye in ("left", "right"):
            valid = all(rec.get(f"{k}_{eye}") is not None for k in ("pc", "pd", "gd"))
            cells[f"Validity {eye}"] = "Valid" if valid else "Invalid"
            if valid:
                for c, v in zip("XYZ", rec[f"gd_{eye}"], strict=True):
                    cells[f"Gaze direction {eye} {c} [HUCS norm]"] = _num(v, 4)
                for c, v in zip("XYZ", rec[f"pc_{eye}"], strict=True):
                    cells[f"Pupil position {eye} {c} [HUCS mm]"] = _num(v, 2)
                cells[f"Pupil diameter {eye} [mm]"] = _num(rec[f"pd_{eye}"], 2)
        t_ms = round((rec["ts"] - start_us) / 1000)
        rows.append((rec["ts"], 1, [cells.get(c, "") for c in COLUMNS]))
        rows[-1][2][0] = str(t_ms)
    for ts, kind, values in imu:
        if ts < start_us:
            continue
        cells = {**base, "Sensor": kind}
        names = "Gyro {} [°/s]" if kind == "Gyroscope" else "Accelerometer {} [m/s²]"
        for c, v in zip("XYZ", values, strict=True):
            cells[names.format(c)] = _num(v, 3)
        cells["Recording timestamp [ms]"] = str(round((ts - start_us) / 1000))
        rows.append((ts, 2, [cells.get(c, "") for c in COLUMNS]))
    rows.sort(key=lambda r: (r[0], r[1]))
    text = "\t".join(COLUMNS) + "\n" + "".join("\t".join(r[2]) + "\n" for r in rows)
    OUT.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
