"""The executor acts on instances; glide simulate's sizes and colours; the gripper's opening."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from support.cli import CliRun, run_glide
from support.paths import DATA, DOMAINS, ROOT

from glide_plan.execution.palette import PALETTE, assign_colours
from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_scene
from grounding.demos.simulator import SimConfig


def glide(*args: object) -> CliRun:
    return run_glide(*(str(a) for a in args))


def test_palette_colours_names_without_one() -> None:
    got = assign_colours(["red-1", "plate-1", "plate-2", "blue-1"])
    assert got == {"red-1": "red", "blue-1": "blue", "plate-1": "green", "plate-2": "yellow"}
    assert set(assign_colours(f"x{i}" for i in range(12)).values()) == set(PALETTE)


def test_simulate_reads_geometry_and_colours_plain_names(tmp_path: Path) -> None:
    domain = tmp_path / "shelves"
    shutil.copytree(DATA / "pddl" / "shelves", domain)
    (domain / "geometry.toml").write_text("default-size-m = 0.05\n[sizes]\na = 0.07\n")
    task = load_task(domain / "domain.pddl", domain / "two-cubes.pddl")
    simulate_demo(task, tmp_path / "demo", SimConfig(), seed=1)
    scene = read_scene(tmp_path / "demo" / "scene.json")
    assert {n: o.size_m for n, o in scene.objects.items()} == {"a": 0.07, "b": 0.05}
    colours = [o.colour for o in scene.objects.values()]
    assert None not in colours and len(set(colours)) == 2


def test_an_object_wider_than_the_gripper_is_refused(tmp_path: Path) -> None:
    example = ROOT / "examples" / "tower-5"
    grounded = tmp_path / "grounded.json"
    r = glide(
        "ground",
        example / "fixations.csv",
        "--domain",
        DOMAINS / "tower" / "domain.pddl",
        "--problem",
        DOMAINS / "tower" / "problems" / "tower-5.pddl",
        "--table-radius",
        "0.6",
        "--out",
        grounded,
    )
    assert r.returncode == 0, r.stderr
    r = glide(
        "execute",
        grounded,
        "--backend",
        "pybullet",
        "--scene",
        example / "scene.json",
        "--object-size",
        "0.09",
    )
    assert r.returncode == 1
    assert r.stderr.strip() == (
        "glide: step 0 (pick blue-1 table): 'blue-1' (box 9.0 x 9.0 x 9.0 cm) is 9.0 cm "
        "wide where the fingers close, wider than the gripper's 8 cm opening"
    )


@pytest.mark.slow
@pytest.mark.parametrize("example", ["sort-6", "tower-5"])
def test_every_bundled_example_executes_in_pybullet(example: str, tmp_path: Path) -> None:
    folder = ROOT / "examples" / example
    truth = json.loads((folder / "truth.json").read_text())
    grounded = tmp_path / "grounded.json"
    r = glide(
        "ground",
        folder / "fixations.csv",
        "--domain",
        (folder / truth["domain"]).resolve(),
        "--problem",
        (folder / truth["problem"]).resolve(),
        "--table-radius",
        "0.6",
        "--out",
        grounded,
    )
    assert r.returncode == 0, r.stderr
    r = glide("execute", grounded, "--backend", "pybullet", "--scene", folder / "scene.json")
    assert r.returncode == 0, r.stdout + r.stderr
    steps = [line for line in r.stdout.splitlines() if line.startswith("step")]
    assert steps and all(" ok " in line for line in steps), steps
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["success"] is True
    # sort-6: 16 plans gaze cannot tell apart; the robot acted on the grounded instances
    assert summary["names_ambiguous"] is (example == "sort-6")
    if example == "sort-6":
        assert "note: names ambiguous: gaze cannot tell this plan from 15 other(s)" in r.stderr
