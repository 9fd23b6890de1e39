from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.cli import CliRun, run_glide
from support.paths import DOMAINS, ROOT
from typer.testing import CliRunner

from glide_plan.cli.app import app
from grounding.model.params import ROBUST, with_values
from grounding.report.grounded_plan import GroundedPlan

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
runner = CliRunner()


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "d"
    result = runner.invoke(
        app, ["simulate", "-d", str(TOWER), "-p", str(TOWER5), "--out", str(out), "--seed", "11"]
    )
    assert result.exit_code == 0, result.output
    return out


def test_simulate_writes_demo_files(demo: Path) -> None:
    header = (demo / "fixations.csv").read_text().splitlines()[0]
    assert header == "t,x,y,label"
    truth = json.loads((demo / "truth.json").read_text())
    assert len(truth["plan"]) == 10 and len(truth["segments"]) == 10
    scene = json.loads((demo / "scene.json").read_text())
    assert set(scene["objects"]) == {"blue-1", "red-1", "green-1", "yellow-1", "blue-2"}
    assert "building-area" in scene["locations"]


@pytest.mark.parametrize("method", ["exact", "is"])
def test_ground_writes_a_valid_grounded_plan_and_figure(
    demo: Path, tmp_path: Path, method: str
) -> None:
    out, fig = tmp_path / "g.json", tmp_path / "g.png"
    args = ["ground", str(demo / "fixations.csv"), "--domain", str(TOWER), "--problem", str(TOWER5)]
    args += ["--table-radius", "0.6", "--out", str(out), "--figure", str(fig), "--method", method]
    if method == "is":
        args += ["--samples", "500"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    model = GroundedPlan.model_validate_json(out.read_text())
    assert model.method == method
    assert [s.pddl for s in model.plan.steps] == json.loads((demo / "truth.json").read_text())[
        "plan"
    ]
    assert (
        model.plan.steps[0].t_start_s <= model.plan.steps[0].t_end_s < model.plan.steps[1].t_start_s
    )
    assert set(model.instances) == {
        "blue-1",
        "red-1",
        "green-1",
        "yellow-1",
        "blue-2",
        "building-area",
    }
    cov = model.instances["blue-1"].cov
    assert cov[0][1] == 0.0 and cov[0][0] > 0
    assert model.posterior.num_plans == 1
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ground_summary_names_the_plans_gaze_cannot_tell_apart(tmp_path: Path) -> None:
    example = ROOT / "examples" / "sort-6"
    sort = DOMAINS / "sort"
    args = ["ground", str(example / "fixations.csv"), "--domain", str(sort / "domain.pddl")]
    args += ["--problem", str(sort / "problems" / "sort-6.pddl"), "--table-radius", "0.6"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "g.json")])
    assert result.exit_code == 0, result.output
    model = GroundedPlan.model_validate_json((tmp_path / "g.json").read_text())
    p = model.posterior
    assert p.num_plans == 720 and p.map_class_size == 16
    assert (
        f"the MAP plan (of 720) has probability {p.top[0].probability:.3g}, or "
        f"{p.map_class_probability:.3g} together with the 15 other plans gaze cannot tell from it"
    ) in result.output


def test_beam_grounds_a_task_too_large_for_the_exact_posterior(tmp_path: Path) -> None:
    sort = DOMAINS / "sort"
    sort10 = sort / "problems" / "sort-10.pddl"
    made = runner.invoke(
        app,
        [
            "simulate",
            "-d",
            str(sort / "domain.pddl"),
            "-p",
            str(sort10),
            "--out",
            str(tmp_path),
            "--seed",
            "1",
        ],
    )
    assert made.exit_code == 0, made.output
    args = ["ground", str(tmp_path / "fixations.csv"), "--domain", str(sort / "domain.pddl")]
    args += ["--problem", str(sort10), "--table-radius", "0.6", "--out", str(tmp_path / "g.json")]
    result = runner.invoke(app, [*args, "--beam", "10"])
    assert result.exit_code == 0, result.output
    assert "(approximate: beam of 10)" in result.output
    model = GroundedPlan.model_validate_json((tmp_path / "g.json").read_text())
    assert model.posterior.approximate and model.posterior.beam == 10
    assert model.posterior.num_plans == 3_628_800
    # the k-th pick's instance is where the k-th picked cube lay (targets_m: per step)
    truth = json.loads((tmp_path / "truth.json").read_text())
    picks = [s for s in model.plan.steps if s.action == "pick"]
    for k, step in enumerate(picks):
        mean = np.asarray(model.instances[step.instance].mean)
        assert np.linalg.norm(mean - truth["targets_m"][2 * k]) < 0.10, step.pddl
    refused = runner.invoke(
        app, [*args[:-1], str(tmp_path / "g2.json"), "--beam", "10", "--method", "is"]
    )
    assert refused.exit_code == 1
    assert refused.output.strip().endswith("--beam applies to --method exact")
    assert not (tmp_path / "g2.json").exists()


@pytest.mark.parametrize(
    ("command", "shown"),
    [
        (["ground"], "(default: roles.toml beside the domain)"),
        (["execute"], "(default: half the object size)"),
        (["import", "gaipat"], "(default: the bundled duplo domain)"),
    ],
)
def test_help_shows_defaults_in_brackets_rich_would_eat(command: list[str], shown: str) -> None:
    # rich reads "[...]" in help text as markup and drops it
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    assert shown in " ".join(result.output.split())


def test_simulate_a_table_too_small_for_the_layout(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    args = [
        "simulate",
        "-d",
        str(TOWER),
        "-p",
        str(TOWER5),
        "--out",
        str(out),
        "--table-radius",
        "0.2",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 1
    assert result.output.strip() == (
        "glide: cannot place the objects on the table: 6 symbols do not fit on a table of "
        "radius 0.2 m within the robot's reach (0.25 to 0.65 m from its base axis, robot base "
        "at (0.00, -0.20) m facing 90 deg; use a larger table radius or a smaller --keep-out)"
    )
    assert not out.exists()
    negative = runner.invoke(app, [*args[:-2], "--seed", "-1"])
    # an option out of range is one line and exit 1, like every other bad input
    assert negative.exit_code == 1
    assert negative.output.strip().startswith("glide: Invalid value for '--seed'")
    assert len(negative.output.strip().splitlines()) == 1


def test_schema_is_published() -> None:
    result = runner.invoke(app, ["schema"])
    schema = json.loads(result.stdout)
    assert schema["title"] == "GroundedPlan"
    assert {"plan", "instances", "posterior", "method", "parameters"} <= set(schema["properties"])


def test_evaluate_and_fit(tmp_path: Path) -> None:
    demos = tmp_path / "demos"
    result = runner.invoke(
        app,
        [
            "simulate",
            "-d",
            str(TOWER),
            "-p",
            str(TOWER5),
            "--out",
            str(demos),
            "--count",
            "3",
            "--seed",
            "5",
        ],
    )
    assert result.exit_code == 0, result.output
    result = runner.invoke(
        app, ["evaluate", str(demos), "--json", "--figure", str(tmp_path / "h.png")]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["n_demos"] == 3 and summary["n_objects"] == 15
    assert summary["within_10cm"] >= 0.9
    assert (tmp_path / "h.png").exists()
    params = tmp_path / "params.json"
    result = runner.invoke(app, ["fit", str(demos), "--out", str(params)])
    assert result.exit_code == 0, result.output
    fitted = json.loads(params.read_text())
    # the simulator's dwell jitter (4.5 mm per axis) gives a mean step near 8 mm
    lik = fitted["likelihood"]
    assert 0.006 < lik["lambda_m_m"] < 0.011
    assert lik["lambda_s_m"] > 5 * lik["lambda_m_m"]
    again = runner.invoke(app, ["evaluate", str(demos), "--params", str(params), "--json"])
    assert again.exit_code == 0 and json.loads(again.stdout)["n_objects"] == 15


def test_evaluate_a_demo_moved_away_from_its_task(tmp_path: Path, demo: Path) -> None:
    import shutil

    moved = tmp_path / "elsewhere" / "deeper" / "d"
    shutil.copytree(demo, moved)
    result = runner.invoke(app, ["evaluate", str(moved)])
    assert result.exit_code == 1
    stored = json.loads((moved / "truth.json").read_text())["domain"]
    assert result.output.strip() == (
        f"glide: {moved / 'truth.json'}: domain file '{stored}' not found (paths here are "
        "relative to this folder: was the demo moved without its task?)"
    )
    refused = runner.invoke(app, ["evaluate", str(demo), "--method", "is", "--beam", "5"])
    assert refused.exit_code == 1 and "--beam applies to --method exact" in refused.output


def _ground(tmp_path: Path, fixations: Path, *extra: str) -> tuple[CliRun, Path]:
    out = tmp_path / "out.json"
    done = run_glide(
        "ground",
        str(fixations),
        "--domain",
        str(TOWER),
        "--problem",
        str(TOWER5),
        "--out",
        str(out),
        *extra,
    )
    return done, out


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        ("", ["--table-radius", "0.6"], "fixation file is empty"),
        ("t,x\n0,0\n", ["--table-radius", "0.6"], "missing column y"),
        ("t,x,y\n0,nan,nan\n", ["--table-radius", "0.6"], "all 1 samples are missing (NaN)"),
        ("t,x,y\n1,0,0\n0,0,0\n", ["--table-radius", "0.6"], "timestamps not increasing at row 3"),
        (
            "t,x,y\n" + "".join(f"{i / 60},0.1,0.1\n" for i in range(8)),
            ["--table-radius", "0.6"],
            "only 8 usable fixations for 19 segments (10 plan steps)",
        ),
        (
            "t,x,y\n0,20,30\n0.1,21,30\n",
            ["--table-radius", "0.6"],
            "the table (--table-radius 0.6) spans 1.2 m; x,y must be metres",
        ),
        ("t,x,y\n0,0,0\n", [], "no table outline: give --table-radius R"),
        (
            "t,x,y\n0,0,0\n",
            ["--table-radius", "0.6", "--table-rect", "0,0,1,1"],
            "two table outlines: give only one, --table-radius R (metres) or --table-rect "
            "XMIN,YMIN,XMAX,YMAX",
        ),
        ("t,x,y\n0,0,0\n", ["--table-rect", "0,0,1"], "--table-rect must be four numbers"),
    ],
    ids=[
        "empty",
        "missing-column",
        "all-nan",
        "unsorted",
        "too-few",
        "wrong-unit",
        "no-table",
        "two-tables",
        "bad-rect",
    ],
)
def test_bad_input_one_line_exit_1_nothing_written(
    tmp_path: Path, content: str, extra: list[str], message: str
) -> None:
    fixations = tmp_path / "fix.csv"
    fixations.write_text(content)
    done, out = _ground(tmp_path, fixations, *extra)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [fixations]


def test_bad_parameter_file(demo: Path, tmp_path: Path) -> None:
    params = tmp_path / "p.json"
    params.write_text('{"likelihood": {"lambda_m_m": -1}}')
    args = ["ground", str(demo / "fixations.csv"), "--domain", str(TOWER), "--problem", str(TOWER5)]
    args += ["--table-radius", "0.6", "--out", str(tmp_path / "g.json"), "--params", str(params)]
    result = runner.invoke(app, args)
    assert result.exit_code == 1
    assert (
        "p.json: not a parameter file: likelihood.lambda_m_m: Input should be greater than or equal to 0.000001"
        in result.stderr
    )
    params.write_text("{")
    result = runner.invoke(app, args)
    assert result.exit_code == 1 and "p.json: parameter file is not valid JSON" in result.stderr
    shipped = json.loads((DOMAINS / "duplo" / "params.json").read_text())
    for broken, message in [
        (lambda g: g["object"][3].pop(), "the object grid must be a non-empty table of equal rows"),
        (
            lambda g: g["location"].pop(),
            "the object, location and transition grids differ in shape",
        ),
        (lambda g: g.update(extent_m=[0, 0, 0, 0.38]), "extent_m must be xmin, ymin, xmax, ymax"),
    ]:
        prior = json.loads(json.dumps(shipped["role_prior"]))
        broken(prior)
        params.write_text(json.dumps({**shipped, "role_prior": prior}))
        result = runner.invoke(app, args)
        assert result.exit_code == 1
        assert f"p.json: not a parameter file: role_prior: {message}" in result.stderr
    assert not (tmp_path / "g.json").exists()


def test_look_around_longer_than_the_program_is_one_line(demo: Path, tmp_path: Path) -> None:
    params = tmp_path / "p.json"
    params.write_text(
        with_values(ROBUST, {"segmentation.free_ends.min_head_s": 100.0}).model_dump_json()
    )
    done, out = _ground(
        tmp_path, demo / "fixations.csv", "--table-radius", "0.6", "--params", str(params)
    )
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert (
        "fixations.csv: cannot segment 10 plan steps: no 19 segments fit after the first 100 s "
        "(min_head_s)" in lines[0]
    )
    assert not out.exists()
