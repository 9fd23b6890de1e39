from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError
from perception.recordings.tobii import read_glasses2, read_glasses3, read_tobii

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
G2, G3 = REC / "tobii-glasses2", REC / "tobii-glasses3"


def _lines() -> list[str]:
    with gzip.open(G3 / "gazedata.gz", "rt") as fh:
        return str(fh.read()).splitlines()


def test_glasses2_recording_folder() -> None:
    rec = read_tobii(G2)
    assert rec.device == "Tobii Pro Glasses 2"
    assert rec.n_read == 965  # recording.json: rec_et_samples
    assert rec.dropped == {
        "invalid": 5,
        "before scene video": 20,
    }  # 960 valid (rec_et_valid_samples)
    assert rec.measured_rate_hz == pytest.approx(50.0, rel=0.01)
    assert rec.clock.startswith("Tobii us - scene video start")
    assert rec.rays is not None
    np.testing.assert_allclose(np.linalg.norm(rec.rays, axis=1), 1.0)
    # gp left of and above the image centre <-> ray to the left (x < 0) and up (y < 0)
    assert rec.gaze_px is not None and rec.gaze_px[0, 0] < 960 and rec.rays[0, 0] < 0
    assert rec.gaze_px[0, 1] < 540 and rec.rays[0, 1] < 0


def test_glasses3_gazedata() -> None:
    rec = read_glasses3(G3 / "gazedata.gz")
    assert rec.device == "Tobii Pro Glasses 3" and rec.n_read == 150
    assert rec.dropped == {"missing": 2, "outside image": 0}
    assert rec.t_s[0] == pytest.approx(0.019919)


def test_not_gzip(tmp_path: Path) -> None:
    (tmp_path / "gazedata.gz").write_text('{"type": "gaze"}\n', encoding="utf-8")
    with pytest.raises(InputFileError, match=r"gazedata.gz: not a gzip file"):
        read_tobii(tmp_path)


def test_glasses3_timestamps_out_of_order(tmp_path: Path) -> None:
    lines = _lines()
    lines[5], lines[6] = lines[6], lines[5]
    with gzip.open(tmp_path / "gazedata.gz", "wt") as fh:
        fh.write("\n".join(lines) + "\n")
    with pytest.raises(
        InputFileError,
        match=r"gazedata.gz: timestamps not increasing at row 7 \(0.119871 after 0.139882\)",
    ):
        read_tobii(tmp_path)


def test_glasses3_gaze_outside_the_image(tmp_path: Path) -> None:
    out = []
    for line in _lines():
        obj = json.loads(line)
        if obj["data"]:
            obj["data"]["gaze2d"] = [v * 1920 for v in obj["data"]["gaze2d"]]  # pixels
        out.append(json.dumps(obj))
    with gzip.open(tmp_path / "gazedata.gz", "wt") as fh:
        fh.write("\n".join(out) + "\n")
    with pytest.raises(
        InputFileError, match=r"148 of 148 gaze2d values lie outside the scene image"
    ):
        read_tobii(tmp_path)


def test_wrong_kind_of_folder() -> None:
    with pytest.raises(
        InputFileError,
        match=r"expected a Tobii Pro Glasses 3 recording .* found a Neon native recording",
    ):
        read_tobii(REC / "neon-native")


def test_glasses2_several_segments(tmp_path: Path) -> None:
    d = tmp_path / "rec"
    shutil.copytree(G2, d)
    shutil.copytree(d / "segments" / "1", d / "segments" / "2")
    with pytest.raises(InputFileError, match=r"2 segments \(1, 2\): give one segment folder"):
        read_glasses2(d)


def test_glasses2_file_without_gaze(tmp_path: Path) -> None:
    with gzip.open(tmp_path / "livedata.json.gz", "wt") as fh:
        fh.write('{"ts": 1, "s": 0, "ac": [0, 0, 0]}\n')
    with pytest.raises(
        InputFileError, match=r"livedata.json.gz: no gaze samples .*not a Glasses 2 livedata file"
    ):
        read_tobii(tmp_path)


def test_glasses2_line_that_is_not_json(tmp_path: Path) -> None:
    with gzip.open(tmp_path / "livedata.json.gz", "wt") as fh:
        fh.write('{"ts": 1, "s": 0, "gidx": 1, "gp": [0.5, 0.5]}\n{"ts": 2,\n')
    with pytest.raises(InputFileError, match=r"livedata.json.gz: line 2 is not JSON"):
        read_tobii(tmp_path)
