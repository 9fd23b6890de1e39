"""One real subprocess per ``glide`` command: the installed entry point, as a user runs it.

The other CLI tests run the commands in-process (``conftest.run_glide``); these check
that each command starts, exits 0, writes what it says, and prints nothing unexpected.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from support.paths import DATA, DOMAINS, ROOT

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
EXAMPLE = ROOT / "examples" / "tower-5"


def glide(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``glide ARGS`` in a new interpreter; fails the test on a traceback."""
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", *(str(a) for a in args)],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
    )
    assert "Traceback" not in done.stderr, done.stderr
    return done


def test_version_and_help() -> None:
    done = glide("--version")
    assert done.returncode == 0 and re.fullmatch(r"glide \d+\.\d+\.\d+\n", done.stdout)
    done = glide("--help")
    assert done.returncode == 0
    for command in ("plans", "ground", "simulate", "evaluate", "fit", "execute", "schema"):
        assert command in done.stdout


def test_plans() -> None:
    done = glide("plans", "-p", TOWER5, "--count")  # the domain is found beside problems/
    assert done.returncode == 0 and done.stdout == "1\n"


def test_ground_then_execute_from_another_folder(tmp_path: Path) -> None:
    out = tmp_path / "run" / "grounded.json"
    done = glide(
        "ground",
        EXAMPLE / "fixations.csv",
        "-d",
        TOWER,
        "-p",
        TOWER5,
        "--table-radius",
        "0.6",
        "--out",
        out,
        "--figure",
        tmp_path / "run" / "grounded.png",
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and "grounded 10 steps" in done.stderr
    assert (tmp_path / "run" / "grounded.png").read_bytes()[:4] == b"\x89PNG"
    record = json.loads(out.read_text())["task"]
    assert not Path(record["domain"]).is_absolute()  # relative to the JSON file
    # the same targets whichever folder execute runs in
    here = glide("execute", out, "--out", "-", cwd=ROOT)
    elsewhere = glide("execute", out.resolve(), "--out", "-", cwd=Path("/"))
    assert here.returncode == elsewhere.returncode == 0, here.stderr + elsewhere.stderr
    assert here.stdout == elsewhere.stdout
    assert json.loads(here.stdout)["object_size_m"] == {"*": 0.065}


def test_schema_simulate_evaluate_fit(tmp_path: Path) -> None:
    done = glide("schema", "targets")
    assert done.returncode == 0 and json.loads(done.stdout)["title"] == "TargetPlan"
    demos = tmp_path / "demos"
    done = glide("simulate", "-p", TOWER5, "--out", demos, "--count", "2", "--seed", "3")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in demos.iterdir()) == ["demo-0003", "demo-0004"]
    done = glide("evaluate", demos, "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["n_demos"] == 2
    done = glide("fit", demos, "--out", "-")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["likelihood"]["kind"] == "step"


def test_domains_and_import(tmp_path: Path) -> None:
    done = glide("domains")
    assert done.returncode == 0 and re.search(r"^tower: .*\(\d+ problems", done.stdout, re.M)
    done = glide("domains", "--copy", tmp_path / "mine")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "mine" / "domains" / "duplo" / "params.json").is_file()
    assert (tmp_path / "mine" / "examples" / "tower-5" / "fixations.csv").is_file()
    trial = DATA / "gaipat" / "participants" / "245213" / "tb" / "table"
    setup = DATA / "gaipat" / "setup"
    done = glide("import", "gaipat", trial, "--setup", setup, "--out", tmp_path / "demo")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "demo" / "problem.pddl").is_file()


def test_duplo_grounding_keeps_its_object_size_from_any_folder(tmp_path: Path) -> None:
    trial = DATA / "gaipat" / "participants" / "245213" / "tb" / "table"
    demo = tmp_path / "demo"
    imported = glide("import", "gaipat", trial, "--setup", DATA / "gaipat" / "setup", "--out", demo)
    assert imported.returncode == 0, imported.stderr
    out = demo / "grounded.json"
    done = glide(
        "ground",
        demo / "fixations.csv",
        "-d",
        DOMAINS / "duplo" / "domain.pddl",
        "-p",
        demo / "problem.pddl",
        "--table-rect",
        "0,0,0.76,0.38",
        "--out",
        out,
    )
    assert done.returncode == 0, done.stderr
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    done = glide("execute", out, "--out", "-", cwd=moved)
    assert done.returncode == 0, done.stderr
    # the Duplo task's geometry.toml (3.2 cm blocks), not the 6.5 cm default
    assert json.loads(done.stdout)["object_size_m"] == {"*": 0.032}
