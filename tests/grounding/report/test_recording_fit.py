"""The recording's fit to the task: dwells against steps, the share its looks explain."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.report.recording_fit import (
    closest_steps,
    count_dwells,
    largest_revisit_m,
    recording_fit,
)
from perception.geometry.table import CircleTable

TOWER3 = DOMAINS / "tower" / "problems" / "tower-3.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
TABLE = CircleTable(radius_m=0.6)


@pytest.fixture(scope="module")
def tower5_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fit") / "d"
    run = run_glide("simulate", "-p", TOWER5, "--out", out, "--seed", "3", "--glances", "2")
    assert run.returncode == 0, run.stderr
    return out / "fixations.csv"


def test_count_dwells_counts_looks_not_glances_or_jitter() -> None:
    rate_hz = 60.0
    looks = [((0.1, 0.1), 0.6), ((0.3, -0.1), 0.1), ((-0.2, 0.0), 0.5), ((0.1, 0.1), 0.4)]
    xy = np.concatenate([np.tile(p, (round(s * rate_hz), 1)) for p, s in looks])
    xy[5] += 0.04  # a jitter inside the first look: two runs with one median, one dwell
    t_s = np.arange(xy.shape[0]) / rate_hz
    # the 0.1 s glance is too short; the return to the first place is a new look
    assert count_dwells(t_s, xy) == 3
    assert count_dwells(t_s[:0], xy[:0]) == 0


def test_a_fitting_demo_does_not_warn(tower5_demo: Path) -> None:
    fit = recording_fit(ground(load_task(None, TOWER5), tower5_demo, TABLE).grounding)
    assert fit.warning == ""
    assert fit.steps == 10 and 10 <= fit.dwells <= 18
    assert fit.explained_share > 0.7
    assert 0.0 < fit.revisit_m < 0.25  # the tower's levels: a few cm apart


def test_a_demo_of_another_task_warns_with_its_numbers(tower5_demo: Path) -> None:
    result = ground(load_task(None, TOWER3), tower5_demo, TABLE)
    fit = result.model.fit
    assert fit is not None and fit.steps == 6 and fit.dwells > 1.8 * 6
    assert fit.warning.startswith(f"{fit.dwells} dwells for a plan of 6 steps")
    assert fit.warning.endswith(": the recording may not show this task")
    # tower-3's building-area steps bound to looks at different places of tower-5's demo
    assert fit.revisit_m is not None and fit.revisit_m > 0.25
    assert f"{fit.revisit_m * 100:.0f} cm apart (over 25 cm)" in fit.warning


def test_largest_revisit_is_between_looks_at_one_instance(tower5_demo: Path) -> None:
    grounding = ground(load_task(None, TOWER5), tower5_demo, TABLE).grounding
    looks = grounding.summary.mean_m
    at_tower = [j for j, k in enumerate(grounding.step_keys) if k == grounding.step_keys[1]]
    gaps = [float(np.hypot(*(looks[b] - looks[a]))) for a, b in itertools.pairwise(at_tower)]
    assert len(at_tower) == 5 and largest_revisit_m(grounding) == pytest.approx(max(gaps))


def test_glide_ground_warns_on_stderr_and_in_the_file(tower5_demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.json"
    args = ("ground", tower5_demo, "-p", TOWER3, "--table-radius", "0.6", "--out", out)
    run = run_glide(*args)
    assert run.returncode == 0, run.stderr
    fit = json.loads(out.read_text())["fit"]
    warnings = [line for line in run.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == [f"warning: {fit['warning']}"]
    assert f"{fit['dwells']} dwells for a plan of 6 steps" in warnings[0]
    fits = run_glide("ground", tower5_demo, "-p", TOWER5, "--table-radius", "0.6", "--out", out)
    assert fits.returncode == 0 and "warning" not in fits.stderr, fits.stderr
    assert json.loads(out.read_text())["fit"]["warning"] == ""


@pytest.mark.slow  # the import takes about 2 s
def test_the_marker_mapper_recording_does_not_fit_tower_3(tmp_path: Path) -> None:
    """The Marker Mapper test recording (another scene) has one look per step, but the
    tower-3 plan must split one of its looks into a pick and a place."""
    source = ROOT / "tests" / "data" / "recordings" / "neon-surface"
    imported = run_glide(
        "import", "neon-surface", source, "--out", tmp_path / "d", "--surface-size", "0.6,0.4"
    )
    assert imported.returncode == 0, imported.stderr
    table = ("--table-rect", "0,0,0.6,0.4")
    out = tmp_path / "g.json"
    run = run_glide("ground", tmp_path / "d" / "fixations.csv", "-p", TOWER3, *table, "--out", out)
    assert run.returncode == 0, run.stderr
    fit = json.loads(out.read_text())["fit"]
    assert fit["closest_steps_m"] < 0.03
    line = f"steps 1 and 2 look at places {fit['closest_steps_m'] * 100:.1f} cm apart"
    assert f"warning: {line} (one look; under 3 cm)" in run.stderr


def test_closest_steps_skip_steps_at_one_instance(tower5_demo: Path) -> None:
    grounding = ground(load_task(None, TOWER5), tower5_demo, TABLE).grounding
    j, gap_m = closest_steps(grounding)
    keys, looks = grounding.step_keys, grounding.summary.mean_m
    assert keys[j] != keys[j + 1]
    assert gap_m == pytest.approx(float(np.hypot(*(looks[j + 1] - looks[j])))) and gap_m > 0.03
