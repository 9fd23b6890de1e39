"""Names from appearance, the two-pass flow: ground, learn, ground again with --appearance.

On the bundled sort-6 example (rendered by pybullet's camera) gaze alone ties 16
plans, 4 up to renaming the interchangeable cubes; with the learnt colours 4 plans tie,
one orbit: the plan is unique up to names the task itself cannot tell apart.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import pytest
from support.cli import CliRun, run_glide
from support.paths import DOMAINS, ROOT
from support.scene_render import Box, oblique_camera, render_boxes

import glide_plan as glide
from glide_plan.execution.backends.pybullet_world import COLOURS
from glide_plan.task.interchangeable import task_symmetry
from grounding.demos.demo_folder import read_scene
from perception.appearance.static_camera import camera_file_text


def cli(*args: object) -> CliRun:
    """``glide ARGS`` in this process, paths and numbers given as they are."""
    return run_glide(*(str(a) for a in args))


EXAMPLE = ROOT / "examples" / "sort-6"
PROBLEM = DOMAINS / "sort" / "problems" / "sort-6.pddl"


@pytest.fixture(scope="module")
def learnt(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("two-pass")
    first = folder / "gaze.json"
    result = cli(
        "ground", EXAMPLE / "fixations.csv", "-p", PROBLEM, "--table-radius", "0.6", "--out", first
    )
    assert result.returncode == 0, result.stderr
    scene = read_scene(EXAMPLE / "scene.json")
    boxes = [
        Box(n, o.xy_m, o.size_m, COLOURS[o.colour or "blue"][:3]) for n, o in scene.objects.items()
    ]
    cam = oblique_camera(1.6, 65, -90, 480, 360, 50)
    cv2.imwrite(str(folder / "scene.png"), render_boxes(boxes, cam).image_bgr)
    (folder / "camera.toml").write_text(camera_file_text(cam))
    out = folder / "learnt"
    result = cli(
        "learn",
        first,
        "--image",
        folder / "scene.png",
        "--camera",
        folder / "camera.toml",
        "--out",
        out,
    )
    assert result.returncode == 0, result.stderr
    return {"gaze": first, "learnt": out, "folder": folder}


def ground_again(learnt: dict[str, Path], out: Path, *extra: object) -> tuple[int, str]:
    result = cli(
        "ground",
        EXAMPLE / "fixations.csv",
        "-p",
        PROBLEM,
        "--table-radius",
        "0.6",
        "--out",
        out,
        "--appearance",
        learnt["learnt"],
        *extra,
    )
    return result.returncode, result.stderr


def test_sort6_symmetry_groups() -> None:
    task = glide.load_task(DOMAINS / "sort" / "domain.pddl", PROBLEM)
    assert task_symmetry(task).groups == (("blue-1", "blue-2"), ("red-1", "red-2"))
    # a declared colour of its own tells blue-2 apart
    assert task_symmetry(task, {"blue-1": "blue", "blue-2": "cyan"}).groups == (("red-1", "red-2"),)


def test_gaze_alone_ties_16_plans_in_4_orbits(learnt: dict[str, Path]) -> None:
    post = json.loads(learnt["gaze"].read_text())["posterior"]
    assert post["map_class_size"] == 16 and post["map_ties"] == 16
    assert post["map_orbits"] == 4 and post["map_ties_complete"] is True
    assert post["interchangeable"] == [["blue-1", "blue-2"], ["red-1", "red-2"]]


def test_learnt_colours_leave_one_orbit(learnt: dict[str, Path], tmp_path: Path) -> None:
    code, err = ground_again(learnt, tmp_path / "seen.json")
    assert code == 0, err
    assert "4 plans tie with the MAP plan (gaze and appearance cannot tell them apart): 1 up" in err
    model = json.loads((tmp_path / "seen.json").read_text())
    post = model["posterior"]
    assert post["map_ties"] == 4 and post["map_orbits"] == 1
    assert model["parameters"]["appearance"] == str(learnt["learnt"])
    # every pick names a cube of the colour standing where the person looked
    scene = read_scene(EXAMPLE / "scene.json")
    for step in model["plan"]["steps"]:
        if step["kind"] == "pick":
            x, y = model["instances"][step["instance"]]["mean"]
            near = min(
                scene.objects.values(), key=lambda o: (o.xy_m[0] - x) ** 2 + (o.xy_m[1] - y) ** 2
            )
            assert step["object"].split("-")[0] == near.colour


def test_the_public_api_takes_the_appearance(learnt: dict[str, Path]) -> None:
    task = glide.load_task(DOMAINS / "sort" / "domain.pddl", PROBLEM)
    result = glide.ground(
        task, EXAMPLE / "fixations.csv", glide.CircleTable(0.6), appearance=learnt["learnt"]
    )
    assert result.model.posterior.map_ties == 4 and result.model.posterior.map_orbits == 1


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ("--attributes", "purple.toml"),
            r"^glide: .*learnt: '.*red-1' is declared 'purple' but no instance looks purple",
        ),
        (("--method", "is"), r"^glide: --appearance and --attributes apply to --method exact$"),
        (
            ("--attributes", "typo.toml"),
            r"^glide: .*typo.toml: 'red-9' is not an object of sort-6$",
        ),
    ],
)
def test_bad_appearance_inputs_are_one_line(
    learnt: dict[str, Path], tmp_path: Path, extra: tuple[str, ...], message: str
) -> None:
    (tmp_path / "purple.toml").write_text('[colour]\nred-1 = "purple"\n')
    (tmp_path / "typo.toml").write_text('[colour]\nred-9 = "red"\n')
    args = [tmp_path / a if a.endswith(".toml") else a for a in extra]
    code, err = ground_again(learnt, tmp_path / "out.json", *args)
    assert code == 1
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err.strip()), err
    assert not (tmp_path / "out.json").exists()


def test_appearance_file_missing_or_not_learnt(learnt: dict[str, Path], tmp_path: Path) -> None:
    code, err = ground_again({"learnt": tmp_path / "nowhere"}, tmp_path / "out.json")
    assert code == 1 and "nowhere" in err and len(err.strip().splitlines()) == 1
    code, err = ground_again({"learnt": learnt["gaze"]}, tmp_path / "out.json")
    assert code == 1 and "not a learnt appearances file" in err
    result = cli(
        "ground",
        EXAMPLE / "fixations.csv",
        "-p",
        PROBLEM,
        "--table-radius",
        "0.6",
        "--out",
        tmp_path / "out.json",
        "--attributes",
        tmp_path / "a.toml",
    )
    assert result.returncode == 1
    assert "--attributes needs --appearance" in result.stderr
    assert not (tmp_path / "out.json").exists()
