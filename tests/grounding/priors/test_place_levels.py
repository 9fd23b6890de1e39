"""Known places at stack levels (gaze drift per level) and the gaze offset removed by default."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from grounding.demos.simulator import SimConfig
from grounding.methods.exact import ground_exact
from grounding.model.params import ROBUST, with_values
from grounding.priors.calibration import calibrated, shifted
from grounding.priors.known_places import (
    KnownPlace,
    KnownPlaces,
    as_seen,
    fit_level_drift,
    read_places,
)
from perception.errors import GlideError
from perception.fixations.program import read_fixations

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"


def test_level_round_trip_and_drift(tmp_path: Path) -> None:
    places = KnownPlaces(
        places={
            "d1": KnownPlace(xy_m=(0.3, 0.2), sigma_m=0.03, level=0),
            "d2": KnownPlace(xy_m=(0.3, 0.2), sigma_m=0.03, level=2),
            "bin": KnownPlace(xy_m=(0.1, 0.1), sigma_m=0.02),
        }
    )
    f = tmp_path / "places.toml"
    f.write_text(places.to_toml(), encoding="utf-8")
    assert read_places(f) == places
    seen = as_seen(places, (0.001, -0.012))
    assert seen.places["d1"].xy_m == (0.3, 0.2)
    assert seen.places["d2"].xy_m == pytest.approx((0.302, 0.176))
    assert seen.places["bin"].xy_m == (0.1, 0.1)
    assert as_seen(places, None) == places


def test_fit_level_drift_removes_each_demo_offset() -> None:
    """Two demos with their own offsets, the same 1.2 cm per level towards -y."""
    rng = np.random.default_rng(0)
    levels = np.array([0, 0, 1, 2, 3] * 2)
    demo = np.array(["a"] * 5 + ["b"] * 5)
    own = np.where(demo[:, None] == "a", [[0.02, 0.01]], [[-0.03, 0.0]])
    offsets = own + levels[:, None] * np.array([0.0, -0.012]) + rng.normal(0, 1e-4, (10, 2))
    dx, dy = fit_level_drift(offsets, levels, demo)
    assert dx == pytest.approx(0.0, abs=5e-4)
    assert dy == pytest.approx(-0.012, abs=5e-4)
    with pytest.raises(GlideError, match="no labelled look at a known place above level 0"):
        fit_level_drift(offsets[levels == 0], levels[levels == 0], demo[levels == 0])


def test_place_offset_removes_a_shifted_calibration(tmp_path: Path) -> None:
    """sort-3 with its bins known: gaze shifted 4 cm is shifted back before grounding."""
    d = tmp_path / "demo"
    task = load_task(SORT, SORT3)
    # without a grasp offset per look and with a small jitter (so a small drift), the
    # looks at the bins measure the shift to within 1 cm (with the default demonstrator,
    # three looks measure it to about +-2 cm: seeds 0-11 of the rate-true simulator)
    clean = SimConfig(bias_m=0.0, jitter_m=0.002)
    truth = simulate_demo(task, d, clean, seed=6)
    program = read_fixations(d / "fixations.csv", read_truth(d / "truth.json").table.outline())
    places = KnownPlaces(
        places={
            s: KnownPlace(xy_m=xy, sigma_m=0.02)
            for s, xy in truth.positions_m.items()
            if s.endswith("-bin")
        }
    )
    offset = np.array([0.04, -0.03])
    moved = shifted(program, -offset)  # the recording's gaze is off by +offset
    params = with_values(ROBUST, {"instances.place_offset": True})
    g = ground_exact(moved, task.plan_set, params, places=places)
    np.testing.assert_allclose(g.details["gaze_offset_m"], offset, atol=0.01)
    plain = ground_exact(moved, task.plan_set, ROBUST, places=places)
    assert "gaze_offset_m" not in plain.details
    by_hand = calibrated(
        moved, places, lambda p, k, _kept: ground_exact(p, task.plan_set, ROBUST, places=k)
    )
    original = ground_exact(program, task.plan_set, ROBUST, places=places)
    for key, belief in g.instances.items():
        np.testing.assert_allclose(belief.mean_m, by_hand.instances[key].mean_m)
        # corrected: where the unshifted recording puts it, up to the error of the
        # measured shift (1 cm per axis, above); uncorrected: 5 cm off
        assert np.linalg.norm(belief.mean_m - original.instances[key].mean_m) < 0.015
        assert np.linalg.norm(plain.instances[key].mean_m - original.instances[key].mean_m) > 0.04


def test_too_few_looks_for_an_offset_keep_the_evidence(tmp_path: Path) -> None:
    """The offset-measuring pass may skip the step-duration prior's evidence; when too
    few looks measure an offset its grounding is returned, grounded with its evidence."""
    from grounding.model.params import Durations, FreeEnds, ModelParams, SegmentationParams

    task = load_task(SORT, SORT3)
    truth = simulate_demo(task, tmp_path, SimConfig(), seed=1)
    program = read_fixations(
        tmp_path / "fixations.csv", read_truth(tmp_path / "truth.json").table.outline()
    )
    one_bin = sorted(s for s in truth.positions_m if s.endswith("-bin"))[0]
    places = KnownPlaces(
        places={one_bin: KnownPlace(xy_m=truth.positions_m[one_bin], sigma_m=0.02)}
    )
    timed = ModelParams(
        segmentation=SegmentationParams(
            min_item_s=0.3, free_ends=FreeEnds(), durations=Durations(weight=2.0)
        )
    )
    offset = with_values(timed, {"instances.place_offset": True})
    g = ground_exact(program, task.plan_set, offset, places=places)
    assert "gaze_offset_m" not in g.details
    plain = ground_exact(program, task.plan_set, timed, places=places)
    assert g.log_evidence == pytest.approx(plain.log_evidence, abs=1e-9)
    assert g.plan == plain.plan
