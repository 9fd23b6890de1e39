"""Write ``neon-cloud-video/`` from a real Neon native recording with its scene video.

The source is the first part of the multi-part test recording that
``pupil-labs/pl-neon-recording`` held in commit ``df16ae5`` (2025-03-14, MIT): the only
public Neon recording found whose scene video is a real file (later commits keep Git LFS
stubs; the other parts' videos are missing from that commit too). Extract the files it
reads, one by one (``git -C pl-neon-recording show "df16ae5:tests/data/multi_part/NAME"
> /tmp/src/NAME`` for ``info.json``, ``calibration.bin``, ``gaze_200hz.raw``/``.time``,
``extimu ps1.raw``/``.time``, ``Neon Scene Camera v1 ps1.mp4``/``.time``), and run this
script from the repository root: ``python tests/data/recordings/make_neon_cloud_video.py
/tmp/src``.

It writes the Pupil Cloud timeseries layout (what ``glide import neon`` reads) from the
recording's own data, over the span of its first scene video part (144 frames, 4.7 s):

- ``gaze.csv``: the 200 Hz gaze (``gaze_200hz.raw``/``.time``), azimuth and elevation
  through the scene camera's model; ``worn`` 1 (the recording's ``worn_200hz.raw`` has
  one record more than its times, so it is not read);
- ``world_timestamps.csv``: ``Neon Scene Camera v1 ps1.time``;
- ``imu.csv``: the gyroscope and accelerometer of ``extimu ps1.raw`` (protobuf
  ``ImuPacket``, each prefixed by its 16-bit length), at their ``.time`` timestamps;
- ``scene_camera.json``: ``calibration.bin``'s scene camera matrix and distortion;
- ``info.json`` unchanged, ``events.csv`` with the recording's begin;
- the scene video re-encoded at 400x300 (H.264, CRF 28, with PyAV: OpenCV's writers
  here have no bitrate control): 183 kB instead of 3.9 MB.

No fixations: the app that made this recording wrote none.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from perception.recordings.neon import _time_file, read_neon_calibration  # noqa: E402

OUT = Path(__file__).resolve().parent / "neon-cloud-video"
VIDEO_SIZE = (400, 300)
SECTION, RECORDING = "c0ffee00-0000-4000-8000-000000000001", "1829668d-e7af-4219-b131-b30c70646cfb"


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        byte = buf[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _fields(buf: bytes) -> dict[int, int | float | bytes]:
    """The fields of one protobuf message (varint, 32-bit float and bytes wire types)."""
    out: dict[int, int | float | bytes] = {}
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            out[field], i = _varint(buf, i)
        elif wire == 5:
            out[field] = struct.unpack("<f", buf[i : i + 4])[0]
            i += 4
        elif wire == 2:
            n, i = _varint(buf, i)
            out[field] = buf[i : i + n]
            i += n
        else:
            raise ValueError(f"wire type {wire} not expected in an ImuPacket")
    return out


def read_extimu(path: Path) -> np.ndarray:
    """``(M, 6)``: gyroscope x, y, z (deg/s) and acceleration x, y, z (G) per packet."""
    raw = path.read_bytes()
    rows, i = [], 0
    while i < len(raw):
        n = raw[i] | (raw[i + 1] << 8)
        packet = _fields(raw[i + 2 : i + 2 + n])
        i += 2 + n
        acc = _fields(bytes(packet.get(2, b"")))  # type: ignore[arg-type]
        gyro = _fields(bytes(packet.get(3, b"")))  # type: ignore[arg-type]
        values = [gyro.get(k, 0.0) for k in (1, 2, 3)] + [acc.get(k, 0.0) for k in (1, 2, 3)]
        rows.append([v if isinstance(v, float) else 0.0 for v in values])
    return np.array(rows)


def _encode(src: Path, dest: Path, n_frames: int) -> None:
    import av  # only to write this fixture: pip install av

    cap = cv2.VideoCapture(str(src))
    out = av.open(str(dest), "w")
    stream = out.add_stream("libx264", rate=30)
    stream.width, stream.height = VIDEO_SIZE
    stream.pix_fmt = "yuv420p"
    stream.options = {"crf": "28", "preset": "slow"}
    done = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        small = cv2.resize(frame, VIDEO_SIZE, interpolation=cv2.INTER_AREA)
        rgb = cv2.cvtColor(small, cv2.COLOR_BGR2RGB)
        for packet in stream.encode(av.VideoFrame.from_ndarray(rgb, format="rgb24")):
            out.mux(packet)
        done += 1
    for packet in stream.encode():
        out.mux(packet)
    out.close()
    cap.release()
    if done != n_frames:
        raise SystemExit(f"{src}: decoded {done} frames, its .time file lists {n_frames}")


def main(src: Path) -> None:
    OUT.mkdir(exist_ok=True)
    info = json.loads((src / "info.json").read_text())
    start_ns = int(info["start_time"])
    frames_ns = _time_file(src / "Neon Scene Camera v1 ps1.time")
    lo, hi = int(frames_ns[0]), int(frames_ns[-1])
    camera = read_neon_calibration(src / "calibration.bin")
    gaze_ns = _time_file(src / "gaze_200hz.time")
    gaze = np.fromfile(src / "gaze_200hz.raw", dtype="<f4").reshape(-1, 2).astype(np.float64)
    keep = (gaze_ns >= lo) & (gaze_ns <= hi) & np.isfinite(gaze).all(axis=1)
    rays = camera.pixels_to_rays(gaze[keep])
    az = np.degrees(np.arctan2(rays[:, 0], rays[:, 2]))
    el = np.degrees(np.arctan2(-rays[:, 1], np.hypot(rays[:, 0], rays[:, 2])))
    rows = ["section id,recording id,timestamp [ns],gaze x [px],gaze y [px],worn,fixation id,"
            "blink id,azimuth [deg],elevation [deg]"]  # fmt: skip
    rows += [
        f"{SECTION},{RECORDING},{t},{x:.3f},{y:.3f},1.0,,,{a:.6f},{e:.6f}"
        for t, (x, y), a, e in zip(gaze_ns[keep].tolist(), gaze[keep], az, el, strict=True)
    ]
    (OUT / "gaze.csv").write_text("\n".join(rows) + "\n")
    rows = ["section id,recording id,timestamp [ns]"]
    rows += [f"{SECTION},{RECORDING},{t}" for t in frames_ns.tolist()]
    (OUT / "world_timestamps.csv").write_text("\n".join(rows) + "\n")
    imu_ns = _time_file(src / "extimu ps1.time")
    imu = read_extimu(src / "extimu ps1.raw")
    if imu.shape[0] != imu_ns.shape[0]:
        raise SystemExit(f"extimu: {imu.shape[0]} packets, {imu_ns.shape[0]} times")
    within = (imu_ns >= lo - 50_000_000) & (imu_ns <= hi + 50_000_000)
    rows = ["section id,recording id,timestamp [ns],gyro x [deg/s],gyro y [deg/s],"
            "gyro z [deg/s],acceleration x [G],acceleration y [G],acceleration z [G]"]  # fmt: skip
    rows += [
        f"{SECTION},{RECORDING},{t}," + ",".join(f"{v:.6f}" for v in r)
        for t, r in zip(imu_ns[within].tolist(), imu[within], strict=True)
    ]
    (OUT / "imu.csv").write_text("\n".join(rows) + "\n")
    (OUT / "scene_camera.json").write_text(
        json.dumps(
            {
                "camera_matrix": camera.camera_matrix.tolist(),
                "distortion_coefficients": [camera.dist_coefs.tolist()],
                "serial_number": info.get("module_serial_number", ""),
            },
            indent=1,
        )
        + "\n"
    )
    (OUT / "info.json").write_text((src / "info.json").read_text())
    (OUT / "events.csv").write_text(
        f"recording id,timestamp [ns],name,type\n{RECORDING},{start_ns},recording.begin,recording\n"
    )
    _encode(src / "Neon Scene Camera v1 ps1.mp4", OUT / "scene.mp4", int(frames_ns.shape[0]))
    print(f"wrote {OUT}: {int(keep.sum())} gaze samples, {frames_ns.shape[0]} frames, "
          f"{int(within.sum())} IMU samples")  # fmt: skip


if __name__ == "__main__":
    main(Path(sys.argv[1]))
