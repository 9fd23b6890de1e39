"""The recording's fit to the task: dwells per step, gaze near the instances, tower lines."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DATA, DOMAINS, ROOT

from glide_plan.jobs.gaipat_trials import import_trial
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.report.grounded_plan import read_grounded
from grounding.report.recording_fit import count_dwells, largest_off_line, near_share
from perception.geometry.table import CircleTable, RectTable

TOWER3 = DOMAINS / "tower" / "problems" / "tower-3.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
SORT6 = DOMAINS / "sort" / "problems" / "sort-6.pddl"
DUPLO = DOMAINS / "duplo" / "domain.pddl"
TABLE = CircleTable(radius_m=0.6)
PLATE = RectTable((0.0, 0.0, 0.76, 0.38))


def _simulate(tmp_path_factory: pytest.TempPathFactory, problem: Path, seed: int) -> Path:
    out = tmp_path_factory.mktemp("fit") / "d"
    run = run_glide("simulate", "-p", problem, "--out", out, "--seed", str(seed), "--glances", "2")
    assert run.returncode == 0, run.stderr
    return out / "fixations.csv"


@pytest.fixture(scope="module")
def tower5_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _simulate(tmp_path_factory, TOWER5, 3)


@pytest.fixture(scope="module")
def gaipat_trial(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real GAIPAT trial (participant 26300024, figure tb) as a demo folder."""
    out = tmp_path_factory.mktemp("gaipat") / "tb"
    trial = DATA / "gaipat" / "participants" / "26300024" / "tb" / "table"
    import_trial(trial, DATA / "gaipat" / "setup", out, DUPLO)
    return out


def test_count_dwells_counts_looks_not_glances_or_jitter() -> None:
    rate_hz = 60.0
    looks = [((0.1, 0.1), 0.6), ((0.3, -0.1), 0.1), ((-0.2, 0.0), 0.5), ((0.1, 0.1), 0.4)]
    xy = np.concatenate([np.tile(p, (round(s * rate_hz), 1)) for p, s in looks])
    xy[5] += 0.04  # a jitter inside the first look: two runs with one median, one dwell
    t_s = np.arange(xy.shape[0]) / rate_hz
    # the 0.1 s glance is too short; the return to the first place is a new look
    assert count_dwells(t_s, xy) == 3
    assert count_dwells(t_s[:0], xy[:0]) == 0


def test_near_share_counts_fixations_within_the_radius_of_any_instance() -> None:
    xy = np.array([[0.0, 0.0], [0.049, 0.0], [0.2, 0.2], [0.0, 0.3], [0.5, 0.5]])
    instances = np.array([[0.0, 0.0], [0.2, 0.23]])
    assert near_share(xy, instances) == pytest.approx(3 / 5)
    assert near_share(xy, instances[:0]) == 0.0


def test_a_fitting_demo_does_not_warn(tower5_demo: Path) -> None:
    result = ground(load_task(None, TOWER5), tower5_demo, TABLE)
    fit = result.fit
    assert fit is not None and fit.warning == ""
    assert fit.steps == 10 and 0.35 * 10 <= fit.dwells <= 2.8 * 10
    assert fit.near_share >= 0.43
    # the tower's five looks lie on one drifting line, within a few centimetres
    assert fit.off_line_instance == "building-area"
    assert fit.off_line_m is not None and 0.0 < fit.off_line_m < 0.08


def test_the_bundled_tower_example_does_not_warn(tmp_path: Path) -> None:
    """The README's first job: its looks at the tower lie 6.2 cm off their line."""
    out = tmp_path / "g.json"
    run = run_glide(
        "ground", ROOT / "examples" / "tower-5" / "fixations.csv", "-p", TOWER5,
        "--table-radius", "0.6",
        "--out", out,
    )  # fmt: skip
    assert run.returncode == 0 and "warning" not in run.stderr, run.stderr
    fit = json.loads(out.read_text())["fit"]
    assert fit["warning"] == "" and 0.055 < fit["off_line_m"] < 0.08


def test_a_demo_of_another_task_warns_with_its_numbers(tower5_demo: Path) -> None:
    result = ground(load_task(None, TOWER3), tower5_demo, TABLE)
    fit = result.fit
    assert fit is not None and fit.steps == 6
    assert fit.near_share < 0.43 and fit.off_line_m is not None and fit.off_line_m > 0.08
    assert fit.warning == (
        f"{fit.near_share:.0%} of the fixations lie within 5 cm of an instance (under 43%); "
        f"a look at building-area lies {fit.off_line_m * 100:.1f} cm off the line its looks "
        "drift along (over 8 cm): the recording may not show this task"
    )
    # the distance, fitted independently: the building area's three looks on a line in
    # the level, weighted by their fixations
    g = result.grounding
    steps = [j for j, k in enumerate(g.step_keys) if k == ("building-area", 0)]
    looks, w = g.summary.mean_m[steps], np.sqrt(g.summary.n_eff[steps])
    level = np.arange(len(steps))
    line = np.stack([np.polyval(np.polyfit(level, looks[:, a], 1, w=w), level) for a in (0, 1)])
    assert np.max(np.hypot(*(looks - line.T).T)) == pytest.approx(fit.off_line_m, abs=1e-9)
    assert largest_off_line(g) == ("building-area", fit.off_line_m)


def test_a_shorter_demo_against_a_longer_task_warns(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """A tower-3 demonstration has too few looks at the building area for tower-5."""
    demo = _simulate(tmp_path_factory, TOWER3, 2)
    fit = ground(load_task(None, TOWER5), demo, TABLE).fit
    assert fit is not None and fit.off_line_m is not None and fit.off_line_m > 0.08
    assert fit.warning.startswith(f"a look at building-area lies {fit.off_line_m * 100:.1f} cm")
    assert ground(load_task(None, TOWER3), demo, TABLE).fit.warning == ""  # type: ignore[union-attr]


def test_a_real_gaipat_trial_does_not_fit_a_tower(gaipat_trial: Path) -> None:
    fit = ground(load_task(None, TOWER3), gaipat_trial / "fixations.csv", PLATE).fit
    assert fit is not None and fit.steps == 6
    per_step = fit.dwells / 6
    assert per_step > 2.8
    assert fit.warning.startswith(
        f"{fit.dwells} dwells for a plan of 6 steps ({per_step:.2f} per step, over 2.8)"
    )


@pytest.mark.slow  # the Duplo figure's plan set and grounding take about 1 s
def test_a_real_gaipat_trial_fits_its_own_figure(gaipat_trial: Path) -> None:
    task = load_task(DUPLO, gaipat_trial / "problem.pddl")
    fit = ground(task, gaipat_trial / "fixations.csv", PLATE).fit
    assert fit is not None and fit.warning == "" and fit.steps == 14
    assert 0.35 <= fit.dwells / 14 <= 2.8 and fit.near_share >= 0.43 and fit.off_line_m is None


def test_glide_ground_warns_on_stderr_and_in_the_file(tower5_demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.json"
    run = run_glide("ground", tower5_demo, "-p", TOWER3, "--table-radius", "0.6", "--out", out)
    assert run.returncode == 0, run.stderr
    fit = json.loads(out.read_text())["fit"]
    warnings = [line for line in run.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == [f"warning: {fit['warning']}"]
    assert f"{fit['near_share']:.0%} of the fixations" in warnings[0]
    fits = run_glide("ground", tower5_demo, "-p", TOWER5, "--table-radius", "0.6", "--out", out)
    assert fits.returncode == 0 and "warning" not in fits.stderr, fits.stderr
    written = read_grounded(out)
    assert written.schema_version == "3" and written.fit is not None
    assert written.fit.warning == "" and written.fit.off_line_instance == "building-area"


def test_several_demonstrations_warn_one_line_each(
    tower5_demo: Path, tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    other = _simulate(tmp_path_factory, TOWER5, 2)
    out = tmp_path / "fused"
    run = run_glide(
        "ground", tower5_demo, other, "-p", TOWER3, "--table-radius", "0.6", "--out", out
    )
    assert run.returncode == 0, run.stderr
    warnings = [line for line in run.stderr.splitlines() if line.startswith("warning:")]
    expected = [
        f"warning: demo-{i} ({path}): {json.loads((out / f'demo-{i}.json').read_text())['fit']['warning']}"
        for i, path in enumerate((tower5_demo, other))
    ]
    assert warnings == expected and all(": the recording may not show" in w for w in warnings)


def test_a_grounded_file_of_schema_2_still_reads(tower5_demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.json"
    run = run_glide("ground", tower5_demo, "-p", TOWER5, "--table-radius", "0.6", "--out", out)
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    del doc["fit"]
    doc["schema_version"] = "2"
    out.write_text(json.dumps(doc))
    old = read_grounded(out)
    assert old.fit is None and old.schema_version == "2" and len(old.plan.steps) == 10


@pytest.mark.slow  # the import takes about 2 s
def test_the_marker_mapper_recording_looks_like_a_tower_demo(tmp_path: Path) -> None:
    """The Marker Mapper test recording (another scene) grounded against tower-3: its
    figures are those of the bundled tower-5 demonstration (about one dwell a step, 65%
    of the fixations near an instance, looks 6.2 cm off the tower's line), so the
    checks do not warn: a documented limit, not a fit."""
    source = DATA / "recordings" / "neon-surface"
    imported = run_glide(
        "import", "neon-surface", source, "--out", tmp_path / "d", "--surface-size", "0.6,0.4"
    )
    assert imported.returncode == 0, imported.stderr
    out = tmp_path / "g.json"
    run = run_glide(
        "ground", tmp_path / "d" / "fixations.csv", "-p", TOWER3, "--table-rect", "0,0,0.6,0.4",
        "--out", out,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    fit = json.loads(out.read_text())["fit"]
    assert fit["off_line_instance"] == "building-area" and 0.055 < fit["off_line_m"] < 0.08
    assert fit["warning"] == "" and "warning" not in run.stderr
