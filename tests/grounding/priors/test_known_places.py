"""Known places: the file, the closed-form evidence, and plans that stop tying."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from grounding.demos.simulator import SimConfig
from grounding.model.instances import summarise
from grounding.posterior.plan_posterior import GroupEvidence
from grounding.priors.known_places import (
    KnownPlace,
    KnownPlaceEvidence,
    KnownPlaces,
    check_places,
    places_path,
    read_places,
)
from perception.errors import InputFileError

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_read_places_with_sigma_and_covariance(tmp_path: Path) -> None:
    f = write(
        tmp_path / "places.toml",
        "[red-bin]\nxy_m = [0.1, -0.2]\nsigma_m = 0.02\n\n"
        "[blue-bin]\nxy_m = [0.3, 0.25]\ncov_m2 = [[4e-4, 1e-4], [1e-4, 9e-4]]\n",
    )
    places = read_places(f)
    assert len(places) == 2
    red, blue = places.get("red-bin"), places.get("blue-bin")
    assert red is not None and blue is not None
    assert red.xy_m == (0.1, -0.2)
    np.testing.assert_allclose(red.covariance_m2(), np.eye(2) * 0.02**2)
    np.testing.assert_allclose(blue.covariance_m2(), [[4e-4, 1e-4], [1e-4, 9e-4]])
    assert read_places(write(tmp_path / "again.toml", places.to_toml("again"))) == places


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[a]\nxy_m = [0.1, 0.2\n", r"places\.toml: TOML syntax error"),
        ("", r"places\.toml: no known places in the file"),
        ("a = 3\n", r"places\.toml: 'a': expected a table \[a\]"),
        ("[a]\nsigma_m = 0.1\n", r"places\.toml: \[a\] xy_m: Field required"),
        ("[a]\nxy_m = [0.1, 0.2]\n", r"places\.toml: \[a\]: give exactly one of sigma_m"),
        (
            "[a]\nxy_m = [0.1, 0.2]\nsigma_m = 0.1\ncov_m2 = [[1, 0], [0, 1]]\n",
            r"\[a\]: give exactly one of sigma_m",
        ),
        ("[a]\nxy_m = [0.1, 0.2]\nsigma_m = -0.1\n", r"\[a\] sigma_m: Input should be greater"),
        ("[a]\nxy_m = [0.1, nan]\nsigma_m = 0.1\n", r"known-places file: the number nan is out"),
        ("[a]\nxy_m = [1e300, 0]\nsigma_m = 0.1\n", r"\[a\] xy_m.0: Input should be less than"),
        ("[a]\nxy_m = [0, 0]\ncov_m2 = [[1e300, 0], [0, 1]]\n", r"\[a\]: cov_m2 entries must be"),
        (
            "[a]\nxy_m = [0.1, 0.2]\ncov_m2 = [[1e-4, 2e-4], [2e-4, 1e-4]]\n",
            r"\[a\]: cov_m2 must be positive definite",
        ),
        (
            "[a]\nxy_m = [0.1, 0.2]\ncov_m2 = [[1e-4, 0], [1e-5, 1e-4]]\n",
            r"\[a\]: cov_m2 must be a finite symmetric",
        ),
        ("[a]\nxy_m = [0.1, 0.2]\nsigma_m = 0.1\nsd = 2\n", r"\[a\] sd: Extra inputs"),
    ],
)
def test_bad_places_file_is_one_line_naming_it(tmp_path: Path, text: str, message: str) -> None:
    f = write(tmp_path / "places.toml", text)
    with pytest.raises(InputFileError, match=message) as err:
        read_places(f)
    assert "\n" not in str(err.value)


def test_missing_and_binary_places_files(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"nowhere\.toml: known-places file not found"):
        read_places(tmp_path / "nowhere.toml")
    f = tmp_path / "places.toml"
    f.write_bytes(b"\xff\xfe[a]\n")
    with pytest.raises(InputFileError, match=r"places\.toml: known-places file is not UTF-8"):
        read_places(f)


def test_places_file_beside_the_problem(tmp_path: Path) -> None:
    problem = write(tmp_path / "p.pddl", "")
    assert places_path(problem) is None
    shared = write(tmp_path / "places.toml", "")
    assert places_path(problem) == shared
    own = write(tmp_path / "p.places.toml", "")
    assert places_path(problem) == own


def test_places_the_plans_cannot_use_are_refused(tmp_path: Path) -> None:
    plan_set = load_task(SORT, SORT3).plan_set
    ok = KnownPlaces(places={"red-bin": KnownPlace(xy_m=(0.1, 0.1), sigma_m=0.02)})
    check_places(ok, plan_set, tmp_path / "places.toml")
    moved = KnownPlaces(places={"red-1": KnownPlace(xy_m=(0.1, 0.1), sigma_m=0.02)})
    with pytest.raises(InputFileError, match=r"places\.toml: \[red-1\]: the plans move 'red-1'"):
        check_places(moved, plan_set, tmp_path / "places.toml")
    unknown = KnownPlaces(places={"shelf": KnownPlace(xy_m=(0.1, 0.1), sigma_m=0.02)})
    with pytest.raises(InputFileError, match=r"\[shelf\]: no plan step looks at 'shelf'"):
        check_places(unknown, plan_set, tmp_path / "places.toml")


def _looks(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Three looks of 5-12 fixations near (0.2, 0.1), one per step: weights and fixations."""
    sizes = [5, 9, 12]
    xy = np.concatenate(
        [np.array([0.2, 0.1]) + rng.normal(0, 0.01, (n, 2)) + rng.normal(0, 0.02, 2) for n in sizes]
    )
    weights = np.zeros((3, xy.shape[0]))
    start = 0
    for j, n in enumerate(sizes):
        weights[j, start : start + n] = 1.0
        start += n
    return weights, xy


@pytest.mark.parametrize("group", [(0,), (1, 2), (0, 1, 2)])
def test_gaussian_prior_evidence_equals_numeric_integration(group: tuple[int, ...]) -> None:
    rng = np.random.default_rng(3)
    weights, xy = _looks(rng)
    summary = summarise(weights, xy)
    sigma, area = 0.02, 0.5
    cov = np.array([[0.03**2, 0.0002], [0.0002, 0.02**2]])
    place = KnownPlace(xy_m=(0.21, 0.08), cov_m2=((cov[0, 0], cov[0, 1]), (cov[1, 0], cov[1, 1])))
    closed = KnownPlaceEvidence(summary, sigma, area, KnownPlaces(places={"bin": place}))
    # numeric: integrate N(mu; p, S) * prod_j N(m_j; mu, v_j I) over a fine grid of mu
    v = sigma**2 + summary.var_m2 / summary.n_eff
    step = 0.0005
    gx, gy = np.meshgrid(np.arange(0.0, 0.45, step), np.arange(-0.15, 0.3, step))
    mu = np.stack([gx.ravel(), gy.ravel()], axis=1)
    d = mu - np.array(place.xy_m)
    inv = np.linalg.inv(cov)
    log_f = -0.5 * np.einsum("ni,ij,nj->n", d, inv, d) - math.log(
        2 * math.pi * math.sqrt(np.linalg.det(cov))
    )
    for j in group:
        r2 = ((mu - summary.mean_m[j]) ** 2).sum(axis=1)
        log_f += -0.5 * r2 / v[j] - math.log(2 * math.pi * v[j])
    top = log_f.max()
    numeric = top + math.log(np.exp(log_f - top).sum() * step * step)
    assert closed("bin", group) == pytest.approx(numeric, abs=1e-3)
    # a symbol without a known place keeps the uniform prior on the table
    assert closed("other", group) == GroupEvidence(summary, sigma, area)("other", group)


def test_known_bins_make_the_sorted_cubes_identifiable(tmp_path: Path) -> None:
    """sort-3: each cube into its own bin, 6 orders. By gaze alone every order ties
    (each look is at a different place, whatever the names); with the bins' places
    known, the order the demonstrator used wins, so each cube's name is right."""
    task = load_task(SORT, SORT3)
    demo = tmp_path / "demo"
    truth = simulate_demo(task, demo, SimConfig(), seed=5)
    table = read_truth(demo / "truth.json").table.outline()
    alone = ground(task, demo / "fixations.csv", table)
    assert alone.grounding.details["map_class_size"] == 6
    bins = {s: xy for s, xy in truth.positions_m.items() if s.endswith("-bin")}
    places = KnownPlaces(places={s: KnownPlace(xy_m=xy, sigma_m=0.03) for s, xy in bins.items()})
    write(tmp_path / "places.toml", places.to_toml())
    known = ground(task, demo / "fixations.csv", table, places=tmp_path / "places.toml")
    g = known.grounding
    assert [s.pddl for s in g.plan] == truth.plan
    assert math.exp(g.top[0].log_prob) > 0.9
    for j, step in enumerate(g.plan):
        if step.looks_at == "object":
            true = np.asarray(truth.positions_m[step.object])
            assert np.linalg.norm(g.instances[g.step_keys[j]].mean_m - true) < 0.1
    assert known.model.parameters["known_places"]["red-bin"]["sigma_m"] == 0.03
