"""``glide ground`` refuses a too-large exact posterior early, with the exact pass's words."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.cli.flags import message_for
from glide_plan.task.loading import load_task
from grounding.methods import exact
from grounding.posterior.state_lattice import forget_lattices
from perception.fixations.program import read_fixations
from perception.geometry.table import CircleTable

SORT10 = DOMAINS / "sort" / "problems" / "sort-10.pddl"


@pytest.fixture(scope="module")
def demo10(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sort10")
    done = run_glide("simulate", "-p", str(SORT10), "--out", str(out), "--seed", "3")
    assert done.returncode == 0, done.stderr
    return out / "fixations.csv"


def test_refusal_names_beam_and_the_count_and_writes_nothing(demo10: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.json"
    args = ["ground", str(demo10), "-p", str(SORT10), "--table-radius", "0.6", "--out", str(out)]
    done = run_glide(*args)
    assert done.returncode == 1
    line = done.stderr.strip()
    assert "\n" not in line and line.startswith(f"glide: {demo10}: the posterior over 3,628,800")
    assert "needs more than 300,000 partial-plan states (counted on the plan graph" in line
    assert "by step" in line and "ground with --beam N" in line
    assert not out.exists()
    # word for word what the exact pass itself says, its parameter shown as the option
    task = load_task(None, SORT10)
    forget_lattices()
    with pytest.raises(exact.GroundingError) as err:
        exact.ground_exact(read_fixations(demo10, CircleTable(0.6)), task.plan_set)
    assert line == f"glide: {message_for(err.value)}"


def test_refusal_comes_before_the_grounding_stack_is_loaded(demo10: Path, tmp_path: Path) -> None:
    probe = (
        "import json, runpy, sys\n"
        "sys.argv = ['glide', *sys.argv[1:]]\n"
        "try:\n"
        "    runpy.run_module('glide_plan', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(json.dumps(sorted(m for m in ('glide_plan.jobs.ground_demo', 'grounding.methods.exact', "
        "'grounding.segmentation.segment_chain') if m in sys.modules)), file=sys.stderr)\n"
    )
    # (pydantic is not in the list: typer's own option conversion imports it)
    args = ["ground", str(demo10), "-p", str(SORT10), "--table-radius", "0.6"]
    args += ["--out", str(tmp_path / "g.json")]
    done = subprocess.run(
        [sys.executable, "-c", probe, *args], capture_output=True, text=True, cwd=ROOT
    )
    lines = done.stderr.strip().splitlines()
    assert "--beam N" in lines[0]
    assert json.loads(lines[-1]) == []


def test_a_bad_fixation_file_is_still_named_first(tmp_path: Path) -> None:
    bad = tmp_path / "fixations.csv"
    bad.write_text("t,x,y\n0.0,0.1,0.1\n0.0,0.2,0.2\n")
    done = run_glide("ground", str(bad), "-p", str(SORT10), "--table-radius", "0.6", "--out", "-")
    assert done.returncode == 1
    assert done.stderr.startswith(f"glide: {bad}") and "--beam" not in done.stderr


def test_a_program_too_short_is_named_before_the_refusal(tmp_path: Path) -> None:
    short = tmp_path / "fixations.csv"
    short.write_text("t,x,y\n0.0,0.1,0.1\n0.1,0.2,0.2\n")
    done = run_glide("ground", str(short), "-p", str(SORT10), "--table-radius", "0.6", "--out", "-")
    assert done.returncode == 1
    assert done.stderr.strip() == (
        f"glide: {short}: only 2 usable fixations for 39 segments (20 plan steps); "
        "each segment needs at least one"
    )


def test_contradicting_place_options_are_named_before_the_refusal(
    demo10: Path, tmp_path: Path
) -> None:
    args = ["ground", str(demo10), "-p", str(SORT10), "--table-radius", "0.6", "--out", "-"]
    done = run_glide(*args, "--places", str(tmp_path / "places.toml"), "--no-places")
    assert done.returncode == 1
    assert done.stderr.strip() == "glide: --places and --no-places contradict each other"
