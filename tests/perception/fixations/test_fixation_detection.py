from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.fixations.agreement import agreement, cohen_kappa, interval_iou
from perception.fixations.detection import (
    angle_deg,
    detect_idt,
    detect_ivt,
    events_from_intervals,
    rays_from_plane,
)
from perception.recordings.pupil_core import read_player_export

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"


def _rays(azimuth_deg: np.ndarray) -> np.ndarray:
    a = np.radians(azimuth_deg)
    return np.column_stack([np.sin(a), np.zeros_like(a), np.cos(a)])


def _scanpath(rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Fixations at 0, 10 and 20 deg (0.3 s each) joined by 40 ms saccades, 0.05 deg noise."""
    rng = np.random.default_rng(0)
    t = np.arange(0, 1.0, 1 / rate_hz)
    az = np.interp(t, [0, 0.3, 0.34, 0.64, 0.68, 1.0], [0, 0, 10, 10, 20, 20])
    return t, _rays(az + rng.normal(0, 0.05, t.size))


@pytest.mark.parametrize("rate_hz", [60.0, 200.0])
def test_ivt_finds_the_three_fixations(rate_hz: float) -> None:
    t, rays = _scanpath(rate_hz)
    ev = detect_ivt(t, rays)
    assert len(ev) == 3
    np.testing.assert_allclose(ev.start_t_s, [0.0, 0.34, 0.68], atol=2.5 / rate_hz + 0.01)
    np.testing.assert_allclose(ev.end_t_s, [0.3, 0.64, 1.0], atol=2.5 / rate_hz + 0.01)
    az = np.degrees(np.arctan2(ev.mean_ray[:, 0], ev.mean_ray[:, 2]))
    np.testing.assert_allclose(az, [0, 10, 20], atol=0.1)


def test_ivt_fills_short_gaps_and_discards_short_fixations() -> None:
    t, rays = _scanpath(200.0)
    gap = (t > 0.1) & (t < 0.15)  # 50 ms of missing gaze inside the first fixation
    rays[gap] = np.nan
    ev = detect_ivt(t, rays)
    assert len(ev) == 3 and ev.start_t_s[0] == 0.0
    # without gap filling the first fixation is split in two
    assert len(detect_ivt(t, rays, max_gap_fill_s=0.0, merge_max_gap_s=0.0)) == 4
    # samples missing from the arrays: a 50 ms hole is filled, a 100 ms hole is not
    for hole_s, n_fix in ((0.05, 3), (0.10, 4)):
        t0, r0 = _scanpath(200.0)
        keep = ~((t0 > 0.1) & (t0 < 0.1 + hole_s))
        assert len(detect_ivt(t0[keep], r0[keep])) == n_fix
    # a 50 ms fixation is discarded by min_duration_s (60 ms)
    short = (t >= 0.4) & (t <= 0.45)
    t2, r2 = t[short], rays[short]
    assert len(detect_ivt(t2, r2)) == 0


def test_idt_splits_at_max_duration_as_pupil_player() -> None:
    t, rays = _scanpath(200.0)
    ev = detect_idt(t, rays)
    assert (ev.duration_s <= 0.220 + 1e-9).all() and (ev.duration_s >= 0.080 - 1e-9).all()
    # each 0.3 s fixation gives one 220 ms fixation and what remains of it, if >= 80 ms
    assert len(ev) == 6 and ev.start_t_s.tolist()[::2] == pytest.approx(
        [0.0, 0.335, 0.675], abs=0.011
    )
    # confidence at or below 0.6 is ignored (Pupil Player: confidence > 0.6)
    assert len(detect_idt(t, rays, np.full(t.size, 0.6))) == 0


def test_idt_agrees_with_pupil_player_on_its_own_export() -> None:
    rec = read_player_export(REC / "pupil-player")
    ev = detect_idt(rec.t_s, rec.gaze_rays(), rec.confidence)
    v = rec.vendor_fixations
    assert v is not None
    a = agreement(rec.t_s, ev.start_t_s, ev.end_t_s, v.start_t_s, v.end_t_s)
    assert a.n_matched == a.n_reference == 10 and a.f1 == 1.0
    assert a.kappa > 0.85


def test_rays_from_plane_turn_centimetres_into_degrees() -> None:
    rays = rays_from_plane(np.array([[0.0, 0.0], [0.01, 0.0], [-0.01, 0.0]]), 0.6)
    assert float(angle_deg(rays[:1], rays[1:2])[0]) == pytest.approx(
        np.degrees(np.arctan(0.01 / 0.6)), rel=1e-6
    )


def test_events_from_intervals() -> None:
    t = np.arange(10) * 0.1
    ev = events_from_intervals(
        t, _rays(np.zeros(10)), np.array([0.15, 0.9, 5.0]), np.array([0.45, 2.0, 6.0])
    )
    assert ev.start_index.tolist() == [2, 9] and ev.end_index.tolist() == [4, 9]


def test_agreement_measures() -> None:
    assert interval_iou((0, 2), (1, 3)) == pytest.approx(1 / 3)
    assert cohen_kappa(np.array([1, 0, 1, 0]), np.array([1, 0, 1, 0])) == 1.0
    assert cohen_kappa(np.array([1, 1, 0, 0]), np.array([1, 0, 1, 0])) == 0.0
    t = np.arange(100) * 0.01
    a = agreement(
        t, np.array([0.0, 0.5]), np.array([0.3, 0.9]), np.array([0.0, 0.55]), np.array([0.3, 0.6])
    )
    # second pair: IoU 0.05/0.4 < 0.5 -> one match of two each
    assert (a.n_matched, a.f1) == (1, 0.5)
