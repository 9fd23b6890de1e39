"""Every numeric leaf of the parameter file at its edges: one line naming it, or a grounding.

Each leaf of two full models (every optional group on: the shipped Duplo model with the
step durations, and one with searching glances instead) is set to 0, 1e-300, 1e300, -1,
nan and inf, as a number and as a string. The file is either refused in one line that
names the file and the leaf, or it is a model that grounds a demonstration (exit 0, every
number written finite), never a traceback.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DOMAINS

from glide_plan.cli.support import params_model
from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, random_layout, simulate
from grounding.demos.simulator import symbols_needing_places as symbols
from grounding.priors.known_places import KnownPlace, KnownPlaces
from perception.errors import InputFileError
from perception.fixations.program import write_fixations_csv

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"
EDGES: tuple[Any, ...] = (0, 1e-300, 1e300, -1.0, "nan", "inf")
#: a number written as a string is read as the number (pydantic's lax mode)
AS_TEXT = ("0.01", "1e-300", "1e300", "nan", "inf", "-inf")


def _full_models() -> dict[str, dict[str, Any]]:
    """Two models with every optional group on (durations and glances exclude each other)."""
    shipped = json.loads((DOMAINS / "duplo" / "params.json").read_text(encoding="utf-8"))
    shipped["resample_hz"] = 60.0
    shipped["pair_weight_hz"] = 60.0
    shipped["likelihood"]["jump_weight"] = 0.1
    shipped["segmentation"]["item_rise"] = {"stage_s": 0.05, "stages": 3}
    for role in ("object", "location", "transition"):  # a small grid: the walk stays fast
        shipped["role_prior"][role] = [[0.5, 1.0, -0.5], [1.5, 0.0, -1.0]]
    glances = copy.deepcopy(shipped)
    glances["segmentation"]["durations"] = None
    glances["segmentation"]["glances"] = {
        "max_per_transition": 2,
        "prob": 0.2,
        "mean_s": 0.15,
        "min_s": 0.05,
        "prob_before_place": 0.02,
        "lag_s": 0.1,
        "same_m": 0.015,
        "apart_m": 0.1,
    }
    return {"durations": shipped, "glances": glances}


MODELS = _full_models()


def _leaves(node: dict[str, Any], prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Paths to every numeric leaf (a grid: its first cell)."""
    for key, value in node.items():
        path = (*prefix, key)
        if isinstance(value, dict):
            yield from _leaves(value, path)
        elif isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        elif isinstance(value, int | float):
            yield path
        elif value and isinstance(value[0], list):
            yield (*path, 0, 0)
        else:
            yield from ((*path, i) for i in range(len(value)))


def _with(model: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    out = copy.deepcopy(model)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def _dotted(path: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in path)


def _names(message: str, path: tuple[Any, ...]) -> bool:
    """Whether a refusal names the leaf (a check across fields: its group and its name)."""
    return _dotted(path) in message or all(str(p) in message for p in path if isinstance(p, str))


def _text(model: dict[str, Any]) -> str:
    # nan and inf as JSON's extension tokens (NaN, Infinity), which the reader must refuse
    return json.dumps(model).replace('"nan"', "NaN").replace('"inf"', "Infinity")


CASES = [
    (name, path, value)
    for name, model in MODELS.items()
    for path in _leaves(model)
    for value in EDGES
]


def _accepted(path: Path) -> bool:
    """Whether the file is a model; a refusal must be one line naming the file."""
    try:
        params_model(path)
    except InputFileError as err:
        message = str(err)
        assert "\n" not in message and str(path) in message, message
        return False
    return True


def test_the_walk_covers_every_group() -> None:
    dotted = {_dotted(p) for _, p, _ in CASES}
    assert len(dotted) > 40
    for leaf in (
        "instances.self_refine.look_sigma_m",
        "segmentation.glances.same_m",
        "segmentation.durations.object_log_sd",
        "instances.level_drift_m.1",
        "role_prior.object.0.0",
        "pair_weight_hz",
    ):
        assert leaf in dotted


@pytest.mark.parametrize(("name", "path"), sorted({(n, p) for n, p, _ in CASES}))
def test_every_leaf_is_refused_naming_it_or_read(
    tmp_path: Path, name: str, path: tuple[Any, ...]
) -> None:
    file = tmp_path / "params.json"
    for value in EDGES:
        file.write_text(_text(_with(MODELS[name], path, value)), encoding="utf-8")
        try:
            params_model(file)
        except InputFileError as err:
            message = str(err)
            assert "\n" not in message and str(file) in message, message
            if value not in ("nan", "inf"):  # those are refused as JSON, before the schema
                assert _names(message, path), message
    for text in AS_TEXT:
        file.write_text(json.dumps(_with(MODELS[name], path, text)), encoding="utf-8")
        try:
            read = params_model(file)
        except InputFileError as err:
            assert "\n" not in str(err) and _names(str(err), path), str(err)
            continue
        assert read is not None
        number = float(text)
        assert math.isfinite(number), f"{_dotted(path)} = {text!r} was read"


@pytest.fixture(scope="module")
def sort_demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A simulated sort-3 demonstration (outliers, missing samples) and its bins' places."""
    root = tmp_path_factory.mktemp("edges")
    graph = load_task(SORT, SORT3).graph
    config = SimConfig()
    layout = random_layout(symbols(graph.plan_at(0)), config, np.random.default_rng(8))
    demo = simulate(graph.plan_at(1), config, np.random.default_rng(20), layout)
    write_fixations_csv(root / "fixations.csv", demo.t_s, demo.table_xy_m, demo.labels)
    places = KnownPlaces(
        places={
            s: KnownPlace(xy_m=(float(p[0]), float(p[1])), sigma_m=0.03)
            for s, p in layout.items()
            if s.endswith("-bin")
        }
    )
    (root / "places.toml").write_text(places.to_toml(), encoding="utf-8")
    return root / "fixations.csv", root / "places.toml"


def _finite(value: Any, where: str = "") -> None:
    if isinstance(value, float):
        assert math.isfinite(value), where
    elif isinstance(value, dict):
        for k, v in value.items():
            _finite(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite(v, f"{where}[{i}]")


def _refuse_constant(name: str) -> object:
    raise AssertionError(f"bare {name} written")


@pytest.mark.slow
@pytest.mark.parametrize(("name", "path", "value"), CASES)
def test_an_accepted_edge_grounds_a_demo(
    sort_demo: tuple[Path, Path], tmp_path: Path, name: str, path: tuple[Any, ...], value: Any
) -> None:
    file = tmp_path / "params.json"
    file.write_text(_text(_with(MODELS[name], path, value)), encoding="utf-8")
    if not _accepted(file):
        return
    fixations, places = sort_demo
    out = tmp_path / "grounded.json"
    args: list[str | Path] = ["ground", fixations, "-d", SORT, "-p", SORT3, "--table-radius", "0.6"]
    done = run_glide(*args, "--places", places, "--params", file, "--out", out)
    assert done.returncode == 0, done.stderr
    _finite(json.loads(out.read_text(encoding="utf-8"), parse_constant=_refuse_constant))


def test_the_smallest_look_spread_grounds_and_a_smaller_one_is_refused(
    sort_demo: tuple[Path, Path], tmp_path: Path
) -> None:
    # 1e-300 m ended in numpy's LinAlgError (a singular covariance) before
    fixations, places = sort_demo
    file = tmp_path / "params.json"
    leaf = ("instances", "self_refine", "look_sigma_m")
    file.write_text(json.dumps(_with(MODELS["durations"], leaf, 1e-300)), encoding="utf-8")
    args: list[str | Path] = ["ground", fixations, "-d", SORT, "-p", SORT3, "--table-radius", "0.6"]
    done = run_glide(*args, "--places", places, "--params", file, "--out", tmp_path / "g.json")
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        f"glide: {file}: not a parameter file: instances.self_refine.look_sigma_m: "
        "Input should be greater than or equal to 0.0001"
    ]
    assert not (tmp_path / "g.json").exists()
    file.write_text(json.dumps(_with(MODELS["durations"], leaf, 1e-4)), encoding="utf-8")
    done = run_glide(*args, "--places", places, "--params", file, "--out", tmp_path / "g.json")
    assert done.returncode == 0, done.stderr
