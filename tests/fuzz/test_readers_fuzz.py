"""Hypothesis on every reader of a user file: a valid value, or one GlideError line.

Each property writes a generated file of a real format (fixation CSV, params /
truth / scene / grounded JSON, roles / geometry TOML, PDDL) and reads it with the
reader the CLI uses. The reader must return a value whose numbers are finite, or
raise a :class:`~perception.errors.GlideError` whose message is one line naming the
file; any other exception is a bug.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.errors import GlideError

ROOT = Path(__file__).resolve().parents[2]
TOWER = ROOT / "domains" / "tower"
FIX = ROOT / "examples" / "tower-5" / "fixations.csv"
TRUTH = ROOT / "examples" / "tower-5" / "truth.json"
SCENE = ROOT / "examples" / "tower-5" / "scene.json"

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

#: Numbers as a person or a broken tool writes them.
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.sampled_from(["nan", "inf", "-inf", "1e308", "1e-320", "", "abc", "1,5", "0x1", "1e999"]),
)
JSON_LEAF = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**25), max_value=10**25),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
)
JSON_VALUE = st.recursive(
    JSON_LEAF,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=10), children, max_size=4)
    ),
    max_leaves=20,
)


@pytest.fixture
def work() -> Iterator[Path]:
    folder = Path(tempfile.mkdtemp(prefix="glide-hyp-"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def _floats(value: Any) -> Iterator[float]:
    if isinstance(value, float):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _floats(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _floats(v)


def _one_line(err: GlideError, path: Path, named: bool) -> None:
    text = str(err)
    assert "\n" not in text, text
    assert text.strip(), "empty message"
    if named:  # the message names the file read
        assert path.name in text, text


def _expect_valid_or_error(read: Callable[[], Any], path: Path, named: bool = True) -> Any:
    try:
        value = read()
    except GlideError as err:
        _one_line(err, path, named)
        return None
    return value


# ------------------------------------------------------------------ fixation CSV

FIX_LINES = FIX.read_text().splitlines()


@SETTINGS
@given(
    cells=st.lists(
        st.tuples(st.integers(0, len(FIX_LINES) - 1), st.integers(0, 3), NUMBER_TEXT),
        min_size=1,
        max_size=6,
    ),
    keep=st.integers(1, len(FIX_LINES)),
)
def test_fixation_csv(work: Path, cells: list[tuple[int, int, str]], keep: int) -> None:
    from perception.fixations.program import read_fixations
    from perception.geometry.table import CircleTable

    lines = [ln.split(",") for ln in FIX_LINES[:keep]]
    for row, col, text in cells:
        if row < len(lines) and col < len(lines[row]):
            lines[row][col] = text
    path = work / "fix.csv"
    path.write_text("\n".join(",".join(c) for c in lines) + "\n")
    program = _expect_valid_or_error(lambda: read_fixations(path, CircleTable(0.6)), path)
    if program is not None:
        assert len(program) > 0
        assert all(math.isfinite(v) for v in program.t_s.tolist())
        assert all(math.isfinite(v) for v in program.table_xy_m.ravel().tolist())
        assert (program.t_s[1:] > program.t_s[:-1]).all()


# ------------------------------------------------------------------ JSON models


def _json_paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append((*prefix, k))
            out += _json_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:4]):
            out.append((*prefix, i))
            out += _json_paths(v, (*prefix, i))
    return out


def _mutated(doc: Any, data: st.DataObject) -> str:
    paths = _json_paths(doc)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = doc
        try:
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = data.draw(JSON_VALUE)
        except (KeyError, IndexError, TypeError):
            continue
    return json.dumps(doc, allow_nan=True)


def _grounded_doc() -> dict[str, Any]:
    from glide_plan.jobs.ground_demo import ground
    from glide_plan.task.loading import load_task
    from perception.geometry.table import CircleTable

    if not _GROUNDED:
        task = load_task(TOWER / "domain.pddl", TOWER / "problems" / "tower-5.pddl")
        result = ground(task, FIX, CircleTable(0.6))
        _GROUNDED.append(json.loads(result.model.model_dump_json()))
    return json.loads(json.dumps(_GROUNDED[0]))


_GROUNDED: list[dict[str, Any]] = []


def _read_params(path: Path) -> Any:
    from grounding.model.params import ModelParams
    from perception.io.json_toml import read_json_model

    return read_json_model(path, ModelParams, "parameter file")


def _read_truth(path: Path) -> Any:
    from grounding.demos.demo_folder import read_truth

    return read_truth(path)


def _read_scene(path: Path) -> Any:
    from grounding.demos.demo_folder import read_scene

    return read_scene(path)


def _read_grounded(path: Path) -> Any:
    from grounding.report.grounded_plan import read_grounded

    return read_grounded(path)


JSON_KINDS: dict[str, tuple[Callable[[], Any], Callable[[Path], Any]]] = {
    "params": (
        lambda: {"lambda_m_m": 0.0081, "lambda_s_m": 0.0629, "min_item_s": 0.3},
        _read_params,
    ),
    "truth": (lambda: json.loads(TRUTH.read_text()), _read_truth),
    "scene": (lambda: json.loads(SCENE.read_text()), _read_scene),
    "grounded": (_grounded_doc, _read_grounded),
}


@pytest.mark.parametrize("kind", sorted(JSON_KINDS))
@SETTINGS
@given(data=st.data())
def test_json_model(work: Path, kind: str, data: st.DataObject) -> None:
    make, read = JSON_KINDS[kind]
    path = work / f"{kind}.json"
    path.write_text(_mutated(make(), data))
    model = _expect_valid_or_error(lambda: read(path), path)
    if model is not None:
        bad = [v for v in _floats(model.model_dump()) if not math.isfinite(v)]
        assert not bad, f"{kind}: accepted non-finite {bad[:3]}"


@SETTINGS
@given(raw=st.text(max_size=200))
def test_json_text(work: Path, raw: str) -> None:
    path = work / "params.json"
    path.write_text(raw)
    _expect_valid_or_error(lambda: _read_params(path), path)


# ------------------------------------------------------------------ TOML

TOML_VALUE = st.one_of(
    st.sampled_from(['"c"', '"t"', '"a"', '"?c"', '"??c"', '"object"', '"location"', '""']),
    st.sampled_from(["nan", "inf", "-1", "0", "1e-320", "true", "[]", "{}", '"abc"', "0.065"]),
    st.text(alphabet="abc?-_ ", max_size=6).map(lambda s: json.dumps(s)),
)
ROLE_KEYS = st.sampled_from(["object", "location", "looks-at", "label", "moves", "Object"])
ACTIONS = st.sampled_from(["pick", "place", "stack", "put-back", "Pick", "fly"])


def _action_params() -> dict[str, list[str]]:
    return {
        "pick": ["c", "t"],
        "place": ["c", "a"],
        "stack": ["c", "b", "a"],
        "put-back": ["c", "t"],
    }


@SETTINGS
@given(
    tables=st.lists(
        st.tuples(ACTIONS, st.lists(st.tuples(ROLE_KEYS, TOML_VALUE), max_size=6)),
        min_size=1,
        max_size=5,
    )
)
def test_roles_toml(work: Path, tables: list[tuple[str, list[tuple[str, str]]]]) -> None:
    from glide_plan.pddl.roles import read_roles

    parts = []
    for action, pairs in tables:
        body = "\n".join(f"{k} = {v}" for k, v in dict(pairs).items())
        parts.append(f"[{action}]\n{body}\n")
    path = work / "roles.toml"
    path.write_text("\n".join(parts))
    roles = _expect_valid_or_error(lambda: read_roles(path, _action_params()), path)
    if roles is not None:
        for name, entry in roles.actions.items():
            params = _action_params()[name]
            assert entry.object in params and entry.location in params
            assert entry.object != entry.location


@SETTINGS
@given(
    pairs=st.lists(
        st.tuples(st.sampled_from(["default-size-m", "sizes", "default-size"]), TOML_VALUE),
        max_size=3,
    ),
    sizes=st.lists(st.tuples(st.sampled_from(["blue-1", "red-1"]), TOML_VALUE), max_size=2),
)
def test_geometry_toml(
    work: Path, pairs: list[tuple[str, str]], sizes: list[tuple[str, str]]
) -> None:
    from glide_plan.task.object_geometry import read_geometry

    text = "\n".join(f"{k} = {v}" for k, v in dict(pairs).items() if k != "sizes")
    if sizes:
        text += "\n[sizes]\n" + "\n".join(f'"{k}" = {v}' for k, v in dict(sizes).items())
    path = work / "geometry.toml"
    path.write_text(text + "\n")
    found = _expect_valid_or_error(lambda: read_geometry(path), path)
    if found is not None:
        values = [found.default_size_m, *found.sizes_m.values()]
        assert all(isinstance(v, float) and math.isfinite(v) and v >= 1e-4 for v in values)


# ------------------------------------------------------------------ PDDL

PDDL_TOKENS = st.sampled_from(
    [
        "(",
        ")",
        "()",
        "(and",
        "(or",
        "(not",
        "(forall",
        "?c",
        "?t",
        "-",
        "cube",
        "object",
        "(either",
        ":types",
        "(hand-empty)",
        "(= ?c ?t)",
        "blue-1",
        "table",
        ";",
    ]
)


@pytest.mark.parametrize("which", ["domain", "problem"])
@settings(
    max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_pddl_tokens(work: Path, which: str, data: st.DataObject) -> None:
    import re

    from glide_plan.task.loading import load_task

    src = TOWER / ("domain.pddl" if which == "domain" else "problems/tower-3.pddl")
    tokens = re.sub(r";[^\n]*", "", src.read_text()).replace("(", " ( ").replace(")", " ) ").split()
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(tokens) - 1))
        op = data.draw(st.sampled_from(["delete", "insert", "duplicate"]))
        if op == "delete":
            del tokens[i]
        elif op == "insert":
            tokens.insert(i, data.draw(PDDL_TOKENS))
        else:
            tokens[i:i] = tokens[i : i + data.draw(st.integers(1, 8))]
    domain, problem = work / "domain.pddl", work / "problem.pddl"
    shutil.copy(TOWER / "domain.pddl", domain)
    shutil.copy(TOWER / "problems" / "tower-3.pddl", problem)
    shutil.copy(TOWER / "roles.toml", work / "roles.toml")
    target = domain if which == "domain" else problem
    target.write_text("\n".join(tokens) + "\n")
    loaded = _expect_valid_or_error(  # the error may name the other file or the roles
        lambda: load_task(domain, problem, max_states=20_000), target, named=False
    )
    if loaded is not None:
        assert loaded.graph.count() >= 1


# ------------------------------------------------------------------ second-wave readers

REC = ROOT / "tests" / "data" / "recordings"
MARKERS_TEXT = (
    'family = "tag36h11"\nsize_m = 0.06\n[tags]\n0 = [0.0, 0.0, 0.0]\n1 = [0.4, 0.0, 90.0]\n'
)
NUMBER_SLOTS = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def _renumber(text: str, picks: list[tuple[int, str]]) -> str:
    """``text`` with some of its numbers replaced by generated number texts."""
    spans = [m.span() for m in NUMBER_SLOTS.finditer(text)]
    chosen = {spans[i % len(spans)]: new for i, new in picks} if spans else {}
    out, last = [], 0
    for (a, b), new in sorted(chosen.items()):
        out += [text[last:a], new]
        last = b
    return "".join(out) + text[last:]


def _all_finite(values: Any) -> bool:
    arr = np.asarray(values, dtype=float)
    return bool(np.isfinite(arr).all())


PICKS = st.lists(st.tuples(st.integers(0, 50), NUMBER_TEXT), min_size=1, max_size=4)


@SETTINGS
@given(picks=PICKS, cut=st.integers(0, len(MARKERS_TEXT)), cut_it=st.booleans())
def test_markers_file(work: Path, picks: list[tuple[int, str]], cut: int, cut_it: bool) -> None:
    from perception.gaze3d.markers import read_markers

    text = _renumber(MARKERS_TEXT, picks)
    path = work / "markers.toml"
    path.write_text(text[:cut] if cut_it else text)
    layout = _expect_valid_or_error(lambda: read_markers(path), path)
    if layout is not None:
        assert layout.size_m > 0 and math.isfinite(layout.size_m)
        assert _all_finite(layout.corners_table_m)
        assert len(set(layout.ids.tolist())) == len(layout.ids) > 0


POSES_TEXT = "".join(f"{0.1 * k:.1f} {0.01 * k:.2f} 0 0.5 0 0 0 1\n" for k in range(6))


@SETTINGS
@given(picks=PICKS, drop=st.lists(st.integers(0, 5), max_size=3), euroc=st.booleans())
def test_slam_trajectory(
    work: Path, picks: list[tuple[int, str]], drop: list[int], euroc: bool
) -> None:
    from perception.gaze3d.slam_poses import read_pose_file

    rows = POSES_TEXT.splitlines()
    rows = [r for i, r in enumerate(rows) if i not in set(drop)] or rows[:1]
    if euroc:  # t_ns, p, q as w x y z
        head = "#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z"
        body = []
        for r in rows:
            t, x, y, z, qx, qy, qz, qw = r.split()
            body.append(",".join([str(int(float(t) * 1e9)), x, y, z, qw, qx, qy, qz]))
        text, path = head + "\n" + "\n".join(body) + "\n", work / "poses.csv"
    else:
        text, path = "\n".join(rows) + "\n", work / "poses.txt"
    path.write_text(_renumber(text, picks))
    traj = _expect_valid_or_error(lambda: read_pose_file(path), path)
    if traj is not None:
        assert _all_finite(traj.t_s) and (np.diff(traj.t_s) > 0).all()


PLACES_TEXT = "[building-area]\nxy_m = [0.1, -0.05]\nsigma_m = 0.03\n[table]\nxy_m = [0, 0]\n"
PLACES_TEXT += "cov_m2 = [[0.01, 0.0], [0.0, 0.02]]\n"


@SETTINGS
@given(picks=PICKS)
def test_places_file(work: Path, picks: list[tuple[int, str]]) -> None:
    from grounding.priors.known_places import read_places

    path = work / "places.toml"
    path.write_text(_renumber(PLACES_TEXT, picks))
    places = _expect_valid_or_error(lambda: read_places(path), path)
    if places is not None:
        for place in places.places.values():
            assert _all_finite(place.xy_m) and abs(max(place.xy_m, key=abs)) <= 1000
            cov = place.covariance_m2()
            assert _all_finite(cov) and np.linalg.det(cov) > 0


@SETTINGS
@given(
    entries=st.dictionaries(
        st.text(min_size=0, max_size=12), st.one_of(st.text(max_size=12), st.integers()), max_size=4
    ),
    table=st.sampled_from(["colour", "color", "colours", ""]),
)
def test_attributes_file(work: Path, entries: dict[str, Any], table: str) -> None:
    from glide_plan.learning.learnt_file import read_declared_colours

    lines = [f"[{table}]"] if table else []
    lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in entries.items()]
    path = work / "attributes.toml"
    path.write_text("\n".join(lines) + "\n")
    colours = _expect_valid_or_error(lambda: read_declared_colours(path), path)
    if colours is not None:
        assert all(
            isinstance(k, str) and isinstance(v, str) and k and v for k, v in colours.items()
        )


CAMERA_JSON = (REC / "invisible-cloud" / "scene_camera.json").read_text()


@SETTINGS
@given(picks=PICKS)
def test_neon_scene_camera(work: Path, picks: list[tuple[int, str]]) -> None:
    from perception.geometry.camera import read_neon_scene_camera

    path = work / "scene_camera.json"
    path.write_text(_renumber(CAMERA_JSON, picks))
    model = _expect_valid_or_error(lambda: read_neon_scene_camera(path), path)
    if model is not None:
        assert _all_finite(model.camera_matrix)


@pytest.fixture(scope="module")
def camera_toml() -> str:
    from perception.appearance.static_camera import camera_file_text
    from perception.geometry.camera import PinholeCamera

    pose = np.eye(4)
    pose[:3, 3] = (0.0, -0.8, 1.2)
    return camera_file_text(PinholeCamera(640, 480, 500.0, 500.0, 320.0, 240.0, pose))


@SETTINGS
@given(picks=PICKS)
def test_static_camera_file(work: Path, camera_toml: str, picks: list[tuple[int, str]]) -> None:
    from perception.appearance.static_camera import read_camera_file

    path = work / "camera.toml"
    path.write_text(_renumber(camera_toml, picks))
    cam = _expect_valid_or_error(lambda: read_camera_file(path), path)
    if cam is not None:
        c = cam.camera
        assert c.width_px > 0 and c.height_px > 0 and c.fx_px > 0 and c.fy_px > 0
        assert _all_finite(c.world_from_camera) and _all_finite(cam.dist_coeffs)


@SETTINGS
@given(data=st.binary(max_size=300), keep=st.integers(0, 400))
def test_pupil_intrinsics_msgpack(work: Path, data: bytes, keep: int) -> None:
    from perception.geometry.camera import read_pupil_intrinsics

    real = (REC / "pupil-player" / "world.intrinsics").read_bytes()
    path = work / "world.intrinsics"
    path.write_bytes(real[:keep] + data if keep < len(real) else data)
    model = _expect_valid_or_error(lambda: read_pupil_intrinsics(path), path)
    if model is not None:
        assert _all_finite(model.camera_matrix)


PRO_LAB_LINES = (
    (REC / "tobii-pro-lab" / "Data Export.tsv").read_text(encoding="utf-8").splitlines()[:60]
)
CELL_TEXT = st.one_of(NUMBER_TEXT, st.sampled_from(["Valid", "Invalid", "Fixation", "Eye Tracker"]))


@SETTINGS
@given(
    cells=st.lists(
        st.tuples(st.integers(0, 59), st.integers(0, 26), CELL_TEXT), min_size=1, max_size=6
    ),
    keep=st.integers(1, 60),
)
def test_tobii_pro_lab_tsv(work: Path, cells: list[tuple[int, int, str]], keep: int) -> None:
    from perception.recordings.tobii_pro_lab import read_pro_lab_tsv

    lines = [ln.split("\t") for ln in PRO_LAB_LINES[:keep]]
    for row, col, text in cells:
        if row < len(lines) and col < len(lines[row]):
            lines[row][col] = text
    path = work / "export.tsv"
    path.write_text("\n".join("\t".join(c) for c in lines) + "\n", encoding="utf-8")
    rec = _expect_valid_or_error(lambda: read_pro_lab_tsv(path), path)
    if rec is not None:
        assert len(rec) > 0 and _all_finite(rec.t_s) and (np.diff(rec.t_s) > 0).all()
        assert rec.rays is not None and _all_finite(rec.rays)
        np.testing.assert_allclose(np.linalg.norm(rec.rays, axis=1), 1.0)
        if rec.vendor_fixations is not None:
            assert (rec.vendor_fixations.end_t_s >= rec.vendor_fixations.start_t_s).all()


PRO_LAB_GLASSES_LINES = (
    (REC / "tobii-pro-lab-glasses" / "Data Export.tsv")
    .read_text(encoding="utf-8")
    .splitlines()[:80]
)
GLASSES_CELL_TEXT = st.one_of(
    NUMBER_TEXT, st.sampled_from(["Valid", "Invalid", "Eye Tracker", "Gyroscope", "", "1920"])
)


@SETTINGS
@given(
    cells=st.lists(
        st.tuples(st.integers(0, 79), st.integers(0, 33), GLASSES_CELL_TEXT),
        min_size=1,
        max_size=6,
    ),
    keep=st.integers(1, 80),
)
def test_tobii_pro_lab_glasses_tsv(
    work: Path, cells: list[tuple[int, int, str]], keep: int
) -> None:
    from perception.recordings.tobii_pro_lab import glasses_sources, read_pro_lab_glasses_tsv

    lines = [ln.split("\t") for ln in PRO_LAB_GLASSES_LINES[:keep]]
    for row, col, text in cells:
        if row < len(lines) and col < len(lines[row]):
            lines[row][col] = text
    path = work / "export.tsv"
    path.write_text("\n".join("\t".join(c) for c in lines) + "\n", encoding="utf-8")
    rec = _expect_valid_or_error(lambda: read_pro_lab_glasses_tsv(glasses_sources(path)), path)
    if rec is not None:
        assert len(rec) > 0 and _all_finite(rec.t_s) and (np.diff(rec.t_s) > 0).all()
        assert rec.rays is not None and _all_finite(rec.rays) and rec.gaze_px is not None
        np.testing.assert_allclose(np.linalg.norm(rec.rays, axis=1), 1.0)
        assert _all_finite(rec.gaze_px)
