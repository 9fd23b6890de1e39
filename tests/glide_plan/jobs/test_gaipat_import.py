from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from support.cli import CliRun, run_glide
from support.paths import DATA, DOMAINS
from typer.testing import CliRunner, Result

from glide_plan.cli.app import app
from glide_plan.jobs.gaipat_trials import import_many, import_trial, supports
from glide_plan.pddl.validators import validate_up
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from perception.errors import InputFileError
from perception.fixations.program import read_labelled_fixations
from perception.geometry.table import parse_table
from perception.recordings.gaipat import read_instructions, read_trial

GAIPAT = DATA / "gaipat"
SETUP = GAIPAT / "setup"
TRIAL = GAIPAT / "participants" / "245213" / "tb" / "table"
DUPLO = DOMAINS / "duplo" / "domain.pddl"
runner = CliRunner()


def ground_demo(demo: Path, grounded: Path) -> Result:
    """``glide ground`` on an imported trial, on GAIPAT's plate, with the task's defaults."""
    args = ["ground", str(demo / "fixations.csv"), "--domain", str(DUPLO)]
    args += ["--problem", str(demo / "problem.pddl"), "--table-rect", "0,0,0.76,0.38"]
    return runner.invoke(app, [*args, "--out", str(grounded)])


def test_read_trial_in_seconds_and_metres() -> None:
    trial = read_trial(TRIAL)
    assert trial.participant == "245213" and trial.figure == "tb"
    ok = np.isfinite(trial.table_xy_m).all(axis=1)
    assert 0.2 < ok.mean() < 0.6  # more than half the samples are missing
    assert (trial.table_xy_m[ok] >= -0.05).all() and (trial.table_xy_m[ok, 0] <= 0.8).all()
    dt = np.median(np.diff(trial.t_s))
    assert 0.03 < dt < 0.07  # about 20 Hz
    assert trial.events[0][1] == "start" and trial.events[0][0] == 0.0


def test_supports_follow_levels() -> None:
    steps = read_instructions(SETUP, "tb")
    held = supports(steps)
    assert held[1] == [0] and held[2] == [1]  # a tower of cubes on the experimenter's block
    assert held[0] == [] and held[3] == []


def test_import_writes_a_demo_that_grounds(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    imported = import_trial(TRIAL, SETUP, out, DUPLO)
    assert imported.steps == 7
    truth = read_truth(out / "truth.json")
    assert len(truth.plan) == 14 and truth.instructed_plan is not None
    assert sorted(truth.plan) == sorted(truth.instructed_plan)
    loaded = load_task(DUPLO, out / "problem.pddl")
    assert validate_up(loaded.pddl, truth.plan)
    assert validate_up(loaded.pddl, truth.instructed_plan)
    # cubes stack in order, so P_T holds only the orders the supports allow
    assert 1 < loaded.graph.count() < 5040
    _, labels = read_labelled_fixations(out / "fixations.csv", parse_table(None, "0,0,0.76,0.38"))
    assert labels is not None and set(np.unique(labels)) >= {-1, 0, 1}
    result = ground_demo(out, tmp_path / "g.json")
    assert result.exit_code == 0, result.output
    grounded = json.loads((tmp_path / "g.json").read_text())
    assert len(grounded["plan"]["steps"]) == 14
    assert grounded["posterior"]["num_plans"] == loaded.graph.count()
    result = runner.invoke(app, ["evaluate", str(out), "--json"])
    assert result.exit_code == 0 and json.loads(result.stdout)["n_objects"] == 7


def test_bad_trials(tmp_path: Path) -> None:
    broken = tmp_path / "p" / "1" / "tb" / "table"
    shutil.copytree(TRIAL, broken)
    (broken / "events.csv").unlink()
    with pytest.raises(InputFileError, match=r"table: trial folder lacks events\.csv"):
        import_trial(broken, SETUP, tmp_path / "o1", DUPLO)
    nofig = tmp_path / "p" / "2" / "zoo" / "table"
    shutil.copytree(TRIAL, nofig)
    with pytest.raises(
        InputFileError, match=r"setup: no instructions for figure 'zoo' \(instructions_zoo\.csv\)"
    ):
        import_trial(nofig, SETUP, tmp_path / "o2", DUPLO)
    impossible = tmp_path / "p" / "62449968" / "tb" / "table"
    shutil.copytree(TRIAL, impossible)
    with pytest.raises(InputFileError, match=r"participant 62449968 is marked 'impossible'"):
        import_trial(impossible, SETUP, tmp_path / "o3", DUPLO)
    blind = tmp_path / "p" / "3" / "tb" / "table"
    shutil.copytree(TRIAL, blind)
    lines = (blind / "gazepoints.csv").read_text().splitlines()
    (blind / "gazepoints.csv").write_text(
        "\n".join([lines[0]] + [ln.split(",")[0] + ",nan,nan" for ln in lines[1:]]) + "\n"
    )
    with pytest.raises(InputFileError, match=r"no gaze sample with confidence >= 0\.6"):
        import_trial(blind, SETUP, tmp_path / "o4", DUPLO)
    assert not (tmp_path / "o4" / "truth.json").exists()
    done, skipped = import_many(tmp_path / "p", SETUP, tmp_path / "many", DUPLO)
    assert done == [] and len(skipped) == 4
    assert any("marked 'impossible'" in why for _, why in skipped)


def test_cli_import_reports_skips(tmp_path: Path) -> None:
    root = tmp_path / "participants"
    shutil.copytree(TRIAL, root / "245213" / "tb" / "table")
    shutil.copytree(TRIAL, root / "62449968" / "tb" / "table")
    done = run_glide(
        "import", "gaipat", str(root), "--setup", str(SETUP), "--out", str(tmp_path / "out")
    )
    assert done.returncode == 0, done.stderr
    assert "skipped" in done.stderr and "marked 'impossible'" in done.stderr
    assert "imported 1 trial, skipped 1" in done.stderr
    assert (tmp_path / "out" / "245213" / "tb" / "truth.json").exists()


def _import_cli(trials: Path, setup: Path, out: Path) -> CliRun:
    args = ["import", "gaipat", str(trials), "--setup", str(setup), "--out", str(out)]
    return run_glide(*args)


def test_damaged_setup_and_trial_files_are_one_line(tmp_path: Path) -> None:
    setup = tmp_path / "setup"
    shutil.copytree(SETUP, setup)
    instructions = setup / "instructions_tb.csv"
    lines = instructions.read_text().splitlines()
    instructions.write_text("\n".join([*lines[:2], lines[2][: len(lines[2]) // 2], *lines[3:]]))
    done = _import_cli(TRIAL, setup, tmp_path / "o1")
    assert done.returncode == 1
    assert done.stderr.strip() == (
        f"glide: {instructions}: line 3: {lines[2][: len(lines[2]) // 2].count(',') + 1} fields, "
        f"the header has {lines[0].count(',') + 1}"
    )
    assert not (tmp_path / "o1").exists()
    instructions.write_text("\n".join([*lines[:2], lines[2].replace(",", ",x", 1), *lines[3:]]))
    done = _import_cli(TRIAL, setup, tmp_path / "o2")
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"glide: {instructions}: a value is not a number (")
    trial = tmp_path / "trial" / "245213" / "tb" / "table"
    shutil.copytree(TRIAL, trial)
    events = trial / "events.csv"
    rows = events.read_text().splitlines()
    events.write_text("\n".join([rows[0], rows[1].rsplit(",", 1)[0] + ",b7", *rows[2:]]))
    done = _import_cli(trial, SETUP, tmp_path / "o3")
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"glide: {trial}: a value is not a number (")


def test_role_prior_is_learnt_and_used(tmp_path: Path) -> None:
    from glide_plan.jobs.demo_jobs import fit as fit_dir
    from glide_plan.jobs.ground_demo import ground
    from grounding.model.params import ROBUST

    out = tmp_path / "demo"
    import_trial(TRIAL, SETUP, out, DUPLO)
    prior = fit_dir(out, ROBUST, role_prior=True).params.role_prior
    assert prior is not None
    grid = np.asarray(prior.object)
    assert grid.shape == (12, 24)
    # picks happen at the plate's sides (storage), places in its middle (assembly)
    obj, loc = np.exp(np.asarray(prior.object)), np.exp(np.asarray(prior.location))
    cols = np.arange(24)
    middle = (cols >= 8) & (cols < 16)
    assert obj[:, middle].sum() / obj.sum() < loc[:, middle].sum() / loc.sum()
    table = parse_table(None, "0,0,0.76,0.38")
    task = load_task(DUPLO, out / "problem.pddl")
    plain = ground(task, out / "fixations.csv", table, params=ROBUST)
    with_prior = ground(
        task, out / "fixations.csv", table, params=ROBUST.model_copy(update={"role_prior": prior})
    )
    assert not np.array_equal(plain.grounding.step_bounds, with_prior.grounding.step_bounds)
    result = runner.invoke(
        app,
        [
            "fit",
            str(out),
            "--out",
            str(tmp_path / "p.json"),
            "--role-prior",
            "--only",
            "role_prior",
        ],
    )
    assert result.exit_code == 0, result.output
    saved = json.loads((tmp_path / "p.json").read_text())
    assert (
        saved["role_prior"] is not None
        and saved["likelihood"]["lambda_m_m"] == ROBUST.likelihood.lambda_m_m
    )


def test_the_look_around_before_the_first_pick_is_fitted(tmp_path: Path) -> None:
    from glide_plan.jobs.demo_jobs import fit as fit_dir
    from grounding.model.params import ROBUST, value_at, with_values

    out = tmp_path / "demo"
    import_trial(TRIAL, SETUP, out, DUPLO)
    off = fit_dir(out, ROBUST).params
    assert off.segmentation.free_ends is not None
    assert off.segmentation.free_ends.min_head_s == 0.0  # fitted only where the model uses it
    fitted = fit_dir(out, with_values(ROBUST, {"segmentation.free_ends.min_head_s": 1.0})).params
    program, labels = read_labelled_fixations(
        out / "fixations.csv", parse_table(None, "0,0,0.76,0.38")
    )
    assert labels is not None
    # half the time from the recording's start (its first row) to the first labelled look
    assert program.start_s == 0.0 < program.t_s[0]  # the importer writes t from the start
    to_first_look_s = program.t_s[np.argmax(labels >= 0)] - program.t0_s
    assert 1.0 < to_first_look_s < 10.0
    assert value_at(fitted, "segmentation.free_ends.min_head_s") == pytest.approx(
        0.5 * to_first_look_s, rel=1e-9
    )


def test_the_duplo_task_ships_its_model(tmp_path: Path) -> None:
    from grounding.model.params import ROBUST

    out = tmp_path / "demo"
    import_trial(TRIAL, SETUP, out, DUPLO)
    task = load_task(DUPLO, out / "problem.pddl")
    shipped = task.params_for("exact")
    assert shipped.role_prior is not None and shipped.segmentation.min_item_s == 0.1
    assert shipped.segmentation.free_ends is not None
    assert 0.5 < shipped.segmentation.free_ends.min_head_s < 2.0
    assert task.params_for("is").role_prior is None
    tower = load_task(
        DOMAINS / "tower" / "domain.pddl", DOMAINS / "tower" / "problems" / "tower-3.pddl"
    )
    assert tower.params_for("exact") == ROBUST
    result = ground_demo(out, tmp_path / "g.json")
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "g.json").read_text())["parameters"]["role_prior"] is not None


def test_step_durations_and_slot_levels_are_fitted_and_shipped(tmp_path: Path) -> None:
    """The importer writes each slot's stack level; glide fit learns the step-duration
    prior and the level drift from the real trial's labels; glide ground uses both."""
    from glide_plan.jobs.demo_jobs import fit as fit_dir
    from grounding.model.params import with_values
    from grounding.priors.known_places import read_places

    out = tmp_path / "demo"
    import_trial(TRIAL, SETUP, out, DUPLO)
    places = read_places(out / "places.toml")
    levels = {f"d{s.index}": s.destination.level for s in read_instructions(SETUP, "tb")}
    assert {k: p.level for k, p in places.places.items()} == {
        k: v for k, v in levels.items() if k != "d0"
    }
    assert max(levels.values()) > 0
    task = load_task(DUPLO, out / "problem.pddl")
    shipped = task.params_for("exact")
    assert shipped.segmentation.durations is not None and shipped.instances.place_offset
    base = with_values(
        shipped, {"segmentation.durations.weight": 1.0, "instances.level_drift_m": (0.0, 0.0)}
    )
    fitted = fit_dir(out, base).params
    durations = fitted.segmentation.durations
    assert durations is not None and durations.weight == 1.0
    assert durations != base.segmentation.durations  # means and spreads from the labels
    assert 0.05 <= durations.object_log_sd < 1.5 and 0.05 <= durations.location_log_sd < 1.5
    drift = fitted.instances.level_drift_m
    assert drift is not None and drift != (0.0, 0.0) and max(abs(v) for v in drift) < 0.05
    result = ground_demo(out, tmp_path / "g.json")
    assert result.exit_code == 0, result.output
    grounded = json.loads((tmp_path / "g.json").read_text())
    assert grounded["parameters"]["segmentation"]["durations"]["weight"] == 2.0
    assert grounded["parameters"]["instances"]["place_offset"] is True
